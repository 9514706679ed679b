#include "unveil/control/bounds.hpp"

#include "unveil/control/barrier.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace unveil {

namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();
}  // namespace

double pair_speed_bound(const ControlParams& p) {
  if (!p.validate().empty()) return std::numeric_limits<double>::quiet_NaN();
  const double r = p.r_hat_min;
  const double den = barrier_denominator(r, p.d_0);                   // D(r_hat_min), step 1
  const double log_term = std::log(p.d_0 / den * p.d_0);      // ln(d_0^2 / D), no overflow of d_0^2
  return 2.0 * (p.d_0 - r) / den * log_term;                  // |u|(r_hat_min), eq. (7)-(8)
}

double pair_rotation_bound(const ControlParams& p) { return pair_speed_bound(p) / p.lever_min; }  // step 2

TwistBound twist_bound(const ControlParams& p, std::size_t n, std::size_t m, double max_ooi_range_m,
                       double roi_distance_m, long pairs) {
  TwistBound b;
  b.u_pair = pair_speed_bound(p);
  b.w_pair = b.u_pair / p.lever_min;
  const double P = pairs >= 0 ? static_cast<double>(pairs) : static_cast<double>(n) * static_cast<double>(m);
  if (P > 0.0) {
    b.v_c2_angular = p.k * P * b.w_pair;                      // step 3
    b.v_c2_linear = p.k * P * max_ooi_range_m * b.w_pair;     // step 4
  }
  b.v_c1_angular = p.k_o * kPi;                                // step 5
  const double rd = roi_distance_m;
  // k_p max(0, |p_r|^2 - r^2) |p_r|, written as a product of differences (no cancellation), plus
  // the rounding of f = p_r'p_r - r^2 as roi_terms() computes it (absolute, ~eps (|p_r|^2 + r^2)):
  // near the ROI sphere that rounding is large relative to f itself.
  const double f_round = 8.0 * kEps * (rd * rd + p.roi_radius * p.roi_radius);
  b.v_c1_linear = p.k_p * std::max(0.0, (rd - p.roi_radius) * (rd + p.roi_radius) + f_round) * rd;
  b.u_c_angular = b.v_c1_angular + b.v_c2_angular;             // step 6
  b.u_c_linear = b.v_c1_linear + b.v_c2_linear;
  // Rounding allowance (see the header): the cancellation of D near r_hat_min, relative to the
  // size of the log factor, and ~eps per summed term.
  const double d_min = barrier_denominator(p.r_hat_min, p.d_0);
  const double log_min = std::log(p.d_0 / d_min * p.d_0);
  const double cancel = (p.d_0 / p.r_hat_min + std::abs(std::log(p.d_0)) + 1.0) * (1.0 + 1.0 / log_min);
  b.slack = 1.0 + kEps * (64.0 + 8.0 * static_cast<double>(n + m) + 32.0 * cancel);
  return b;
}

CloudExtent cloud_extent(const Points& ooi, const Points& obstacles) {
  CloudExtent e;
  for (const auto& p : ooi) {
    if (!is_valid_point(p)) continue;
    ++e.n;
    e.max_ooi_range_m = std::max(e.max_ooi_range_m, safe_norm3(p));
  }
  for (const auto& p : obstacles) e.m += is_valid_point(p) ? 1 : 0;
  return e;
}

}  // namespace unveil
