#include "unveil/render/stress.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "unveil/control/bounds.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/robot/stepper.hpp"

namespace unveil {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

using Rng = StressRng;

double uni(Rng& g, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(g); }
double log_uni(Rng& g, double lo, double hi) { return std::exp(uni(g, std::log(lo), std::log(hi))); }
bool chance(Rng& g, double p) { return uni(g, 0.0, 1.0) < p; }
int pick(Rng& g, int n) { return static_cast<int>(std::uniform_int_distribution<int>(0, n - 1)(g)); }

Eigen::Vector3d unit(Rng& g) {
  std::normal_distribution<double> nd;
  for (;;) {
    Eigen::Vector3d v(nd(g), nd(g), nd(g));
    const double n = v.norm();
    if (n > 1e-6) return v / n;
  }
}

/// A unit vector orthogonal to d (unit).
Eigen::Vector3d orthogonal(Rng& g, const Eigen::Vector3d& d) {
  for (;;) {
    Eigen::Vector3d v = unit(g);
    v -= v.dot(d) * d;
    const double n = v.norm();
    if (n > 1e-3) return v / n;
  }
}

Eigen::Vector3d invalid_point(Rng& g) {
  Eigen::Vector3d p = unit(g);
  switch (pick(g, 4)) {
    case 0: return Eigen::Vector3d::Zero();  // librealsense's invalid depth
    case 1: p(pick(g, 3)) = kNaN; return p;
    case 2: p(pick(g, 3)) = kInf; return p;
    default: p(pick(g, 3)) = -kInf; return p;
  }
}

ControlParams random_params(Rng& g) {
  ControlParams p;  // the paper's values
  if (chance(g, 0.5)) return p;
  p.d_0 = log_uni(g, 1e-4, 1.0);
  p.d_c = log_uni(g, 1e-6, 0.1);
  p.r_hat_min = p.d_0 * log_uni(g, 1e-9, 0.9);
  p.lever_min = log_uni(g, 1e-6, 0.1);
  p.k = log_uni(g, 1e-3, 10.0);
  p.k_p = log_uni(g, 1e-2, 50.0);
  p.k_o = log_uni(g, 1e-2, 50.0);
  p.roi_radius = log_uni(g, 1e-3, 10.0);
  return p;
}

}  // namespace

StressCase random_stress_case(Rng& g) {
  StressCase c;
  c.params = random_params(g);
  const ControlParams& p = c.params;
  const int sk = pick(g, 10);
  c.scale_kind = sk < 6 ? 0 : sk - 5;
  const double scales[5] = {1.0, 1e-9, 300.0, log_uni(g, 1e-9, 1e3), 1e6};
  const double scale = scales[c.scale_kind];

  // Counts: empty sets, single points, small clouds.
  const int kn = pick(g, 10), km = pick(g, 10);
  const int n = kn == 0 ? 0 : kn < 4 ? 1 : 2 + pick(g, 23);
  const int m = km == 0 ? 0 : km < 3 ? 1 : 2 + pick(g, 39);

  // OOI points: mostly in front of the camera, some anywhere; degenerate ones mixed in.
  for (int i = 0; i < n; ++i) {
    const int kind = pick(g, 20);
    Eigen::Vector3d q;
    if (kind == 0) {
      q = invalid_point(g);
    } else if (kind == 1 && !c.ooi.empty()) {
      q = c.ooi[static_cast<std::size_t>(pick(g, static_cast<int>(c.ooi.size())))];  // coincident
    } else if (kind == 2) {
      q = Eigen::Vector3d(0, 0, log_uni(g, 0.05, 3.0) * scale);  // on the optical axis
    } else if (kind == 3) {
      q = unit(g) * log_uni(g, 0.05, 3.0) * scale;  // anywhere, behind the camera too
    } else if (kind == 4) {
      q = unit(g) * (chance(g, 0.5) ? 1e-9 : 1e-310);  // tiny or denormal (rejected), whatever the scale
    } else {
      Eigen::Vector3d d(uni(g, -0.7, 0.7), uni(g, -0.4, 0.4), 1.0);
      q = d.normalized() * log_uni(g, 0.05, 3.0) * scale;
    }
    c.ooi.push_back(q);
  }
  std::vector<Eigen::Vector3d> valid_ooi;
  for (const auto& q : c.ooi)
    if (is_valid_point(q)) valid_ooi.push_back(q);

  // Obstacles: mostly placed against a ray at the distances where eq. (5)-(9) change regime.
  for (int j = 0; j < m; ++j) {
    const int kind = pick(g, 20);
    Eigen::Vector3d o;
    if (kind == 0) {
      o = invalid_point(g);
    } else if (kind == 1 && !c.obstacles.empty()) {
      o = c.obstacles[static_cast<std::size_t>(pick(g, static_cast<int>(c.obstacles.size())))];  // coincident
    } else if (kind == 2 && !valid_ooi.empty()) {
      o = valid_ooi[static_cast<std::size_t>(pick(g, static_cast<int>(valid_ooi.size())))];  // on an OOI point
    } else if (kind < 6 || valid_ooi.empty()) {
      o = unit(g) * log_uni(g, 0.05, 3.0) * scale;
    } else {
      const Eigen::Vector3d& q = valid_ooi[static_cast<std::size_t>(pick(g, static_cast<int>(valid_ooi.size())))];
      const double len = safe_norm3(q);
      const Eigen::Vector3d d = q / len;
      double t;  // where along the ray, as a fraction of |p_i|
      switch (pick(g, 6)) {
        case 0: t = 1.0 - log_uni(g, 1e-15, 1e-1); break;  // just in front of p_i: lever clamp
        case 1: t = 1.0 - std::min(1.0, p.lever_min / len * uni(g, 0.0, 2.0)); break;
        case 2: t = log_uni(g, 1e-12, 1e-1); break;         // just in front of the camera
        case 3: t = pick(g, 2) ? 1.0 : 0.0; break;          // at p_i or at the camera
        case 4: t = uni(g, -0.2, 1.2); break;               // beyond either end too
        default: t = uni(g, 0.0, 1.0); break;
      }
      double off;  // distance from the ray [m]
      switch (pick(g, 6)) {
        case 0: off = 0.0; break;                                         // exactly on the ray
        case 1: off = uni(g, 0.0, p.d_c); break;                          // r_hat < 0
        case 2: off = p.d_c + p.r_hat_min * uni(g, 0.0, 2.0); break;      // around the r_hat clamp
        case 3: off = p.d_c + p.d_0 * uni(g, 0.9, 1.1); break;            // at the influence edge
        case 4: off = log_uni(g, 1e-12, 1.0) * (p.d_c + p.d_0); break;
        default: off = p.d_c + uni(g, 0.0, p.d_0); break;
      }
      o = (t * len) * d + off * orthogonal(g, d);
    }
    c.obstacles.push_back(o);
  }

  // ROI centre: at the camera, on the optical axis (either way), far, non-finite, or ordinary.
  switch (pick(g, 20)) {
    case 0: case 1: c.p_r.setZero(); break;
    case 2: c.p_r = Eigen::Vector3d(0, 0, uni(g, 0.1, 2.0)); break;
    case 3: c.p_r = Eigen::Vector3d(0, 0, -uni(g, 0.1, 2.0)); break;
    case 4: c.p_r = unit(g) * 1e6; break;
    case 5: c.p_r = invalid_point(g); break;
    case 6: c.p_r = unit(g) * p.roi_radius; break;  // on the ROI sphere: f = 0
    default: c.p_r = unit(g) * log_uni(g, 1e-9, 10.0); break;
  }
  return c;
}


namespace {

double ratio(double x, double bound) { return bound > 0.0 ? x / bound : (x > 0.0 ? kInf : 0.0); }

void check_output(const StressCase& c, const ControlOutput& out, const UnveilResult& v2, const char* method, long index,
                  StressLawStats& st) {
  ++st.evaluations;
  const CloudExtent e = cloud_extent(c.ooi, c.obstacles);
  const double rd = safe_norm3(c.p_r);
  const TwistBound b = twist_bound(c.params, e.n, e.m, e.max_ooi_range_m, c.p_r.allFinite() ? rd : 0.0);
  const TwistBound bp = twist_bound(c.params, e.n, e.m, e.max_ooi_range_m, c.p_r.allFinite() ? rd : 0.0,
                                    static_cast<long>(v2.pairs));
  const bool finite = out.u_c.allFinite() && out.v_c1.allFinite() && out.v_c2.allFinite();
  const double a2 = safe_norm3(out.v_c2.tail<3>()), l2 = safe_norm3(out.v_c2.head<3>());
  const double au = safe_norm3(out.u_c.tail<3>()), lu = safe_norm3(out.u_c.head<3>());
  const double r[6] = {ratio(a2, b.v_c2_angular), ratio(l2, b.v_c2_linear), ratio(au, b.u_c_angular),
                       ratio(lu, b.u_c_linear), ratio(a2, bp.v_c2_angular), ratio(l2, bp.v_c2_linear)};
  st.v_c2_angular = std::max(st.v_c2_angular, r[0]);
  st.v_c2_linear = std::max(st.v_c2_linear, r[1]);
  st.u_c_angular = std::max(st.u_c_angular, r[2]);
  st.u_c_linear = std::max(st.u_c_linear, r[3]);
  st.v_c2_angular_pairs = std::max(st.v_c2_angular_pairs, r[4]);
  st.v_c2_linear_pairs = std::max(st.v_c2_linear_pairs, r[5]);
  // n, m as is_valid_point() counts them, and R within its a priori limit (bounds.hpp, step 4).
  bool bad = !finite || v2.n != e.n || v2.m != e.m || !(e.max_ooi_range_m <= kMaxPointRange);
  for (double x : r) bad = bad || !(x <= b.slack);
  if (!finite) ++st.non_finite;
  if (bad) {
    ++st.violations;
    if (st.first_violation.empty()) {
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "cloud %ld (%s): n %zu m %zu pairs %zu finite %d ratios %.6g %.6g %.6g %.6g %.6g %.6g slack %.17g",
                    index, method, e.n, e.m, v2.pairs, finite ? 1 : 0, r[0], r[1], r[2], r[3], r[4], r[5], b.slack);
      st.first_violation = buf;
    }
  }
}

void run_law(const StressCase& c, long index, long pruned_every, long kdtree_every, StressLawStats& st, long& kdtree_skipped) {
  const UnveilResult brute = unveil_velocity_brute(c.ooi, c.obstacles, c.params);
  const ControlOutput out = combine_control(c.p_r, brute, c.params);
  check_output(c, out, brute, "brute", index, st);
  const CloudExtent e = cloud_extent(c.ooi, c.obstacles);
  const TwistBound b = twist_bound(c.params, e.n, e.m, e.max_ooi_range_m, 0.0);
  for (PruneMethod method : all_prune_methods()) {
    if (method != PruneMethod::kdtree && (pruned_every == 0 || index % pruned_every != 0)) continue;
    if (method == PruneMethod::kdtree) {
      // The kdtree method covers each ray with |p_i| / (d_c + d_0) radius searches: millions for
      // a ray of 1e6 m. It is the slowest method per cloud, so it runs on every kdtree_every-th
      // cloud, and not on rays needing more than 1000 searches (left to the other methods).
      const double balls = e.max_ooi_range_m / (c.params.d_c + c.params.d_0);
      if (kdtree_every == 0 || index % kdtree_every != 0 || balls > 1000) { ++kdtree_skipped; continue; }
    }
    const UnveilResult v2 = unveil_velocity_pruned(c.ooi, c.obstacles, c.params, method, 1);
    check_output(c, combine_control(c.p_r, v2, c.params), v2, to_string(method).c_str(), index, st);
    if (v2.pairs != brute.pairs) ++st.pair_mismatches;
    if (v2.v_c2.allFinite() && brute.v_c2.allFinite() && b.v_c2_linear + b.v_c2_angular > 0.0) {
      const double d = (v2.v_c2 - brute.v_c2).cwiseAbs().maxCoeff() / std::max(b.v_c2_linear, b.v_c2_angular);
      if (d > st.max_rel_diff) {
        st.max_rel_diff = d;
        char buf[300];
        std::snprintf(buf, sizeof buf, "cloud %ld (%s): n %zu m %zu pairs %zu scale kind %d", index,
                      to_string(method).c_str(), e.n, e.m, v2.pairs, c.scale_kind);
        st.max_diff_where = buf;
      }
    }
  }
}

// ---- stepper ----


/// a2 c2 + a3 c23 + d5 s234 = 0 (UR5e shoulder singularity: the wrist centre on the base axis
/// plane): q4 for given q2, q3 when a solution exists.
bool shoulder_q4(double q2, double q3, double& q4) {
  const auto& dh = ur5e_dh();
  const double a2 = dh[1].a, a3 = dh[2].a, d5 = dh[4].d;
  const double s = -(a2 * std::cos(q2) + a3 * std::cos(q2 + q3)) / d5;
  if (std::abs(s) > 1.0) return false;
  q4 = std::asin(s) - q2 - q3;
  q4 = std::remainder(q4, 2.0 * kPi);
  return true;
}

JointVector singular_config(Rng& g, int& kind) {
  JointVector q;
  for (int i = 0; i < 6; ++i) q(i) = uni(g, -kPi, kPi);
  for (;;) {
    kind = pick(g, 4);
    if (kind == 0) { q(4) = pick(g, 2) ? 0.0 : (pick(g, 2) ? kPi : -kPi); return q; }  // wrist: s5 = 0
    if (kind == 1) { q(2) = pick(g, 3) == 0 ? (pick(g, 2) ? kPi : -kPi) : 0.0; return q; }  // elbow: s3 = 0
    double q4;
    if (kind == 2) {  // shoulder
      for (int tries = 0; tries < 100; ++tries) {
        if (shoulder_q4(q(1), q(2), q4)) { q(3) = q4; return q; }
        q(1) = uni(g, -kPi, kPi);
        q(2) = uni(g, -kPi, kPi);
      }
      continue;
    }
    q(4) = 0.0;  // wrist and elbow at once
    q(2) = 0.0;
    return q;
  }
}

void run_stepper(long steps, Rng& g, StressStepStats& st) {
  const Stepper stepper;
  const StepperParams& sp = stepper.params();
  for (long s = 0; s < steps; ++s) {
    int kind = 0;
    JointVector q = singular_config(g, kind);
    const bool exact = chance(g, 0.25);
    if (exact) {
      const Eigen::JacobiSVD<Jacobian6> svd(stepper.model().jacobian_cam(q));
      st.max_sigma_exact = std::max(st.max_sigma_exact, svd.singularValues()(5));
    } else {
      for (int i = 0; i < 6; ++i)
        if (chance(g, 0.5)) q(i) += (pick(g, 2) ? 1.0 : -1.0) * log_uni(g, 1e-12, 1e-3);
    }
    for (int i = 0; i < 6; ++i) q(i) = std::clamp(q(i), sp.q_min(i), sp.q_max(i));
    Twist u;
    const double mag = log_uni(g, 1e-9, 1e12);
    if (chance(g, 0.5)) {
      // Along the least-singular input direction: the worst case of the damped inverse.
      const Eigen::JacobiSVD<Jacobian6> svd(stepper.model().jacobian_cam(q), Eigen::ComputeFullU);
      u = svd.matrixU().col(5) * mag;
    } else {
      std::normal_distribution<double> nd;
      for (int i = 0; i < 6; ++i) u(i) = nd(g);
      u *= mag / u.norm();
    }
    const double dt = chance(g, 0.8) ? 0.002 : log_uni(g, 1e-6, 0.1);
    StepResult diag;
    const JointVector raw = stepper.dls_qdot(q, u, &diag);
    const StepResult r = stepper.step(q, u, dt);
    ++st.steps;
    st.min_sigma = std::min(st.min_sigma, diag.sigma_min);
    st.near_singular += diag.near_singularity ? 1 : 0;
    st.scaled += r.scaled ? 1 : 0;
    st.invalid += r.invalid ? 1 : 0;
    const bool finite = r.qdot.allFinite() && r.q.allFinite() && raw.allFinite();
    double ratio_max = 0.0;
    bool pos_ok = true;
    for (int i = 0; i < 6; ++i) {
      ratio_max = std::max(ratio_max, std::abs(r.qdot(i)) / sp.max_joint_speed(i));
      pos_ok = pos_ok && r.q(i) >= sp.q_min(i) && r.q(i) <= sp.q_max(i);
    }
    // Gain bound of the damping law: sigma / (sigma^2 + lambda^2) <= 1 / threshold when
    // damping_max = threshold (the default), so |q_dot| <= |u| / threshold before any scaling.
    const double gain = raw.norm() / (u.norm() / sp.singular_threshold);
    st.max_speed_ratio = std::max(st.max_speed_ratio, ratio_max);
    st.max_gain_ratio = std::max(st.max_gain_ratio, gain);
    const bool speed_ok = ratio_max <= 1.0 + 1e-12;
    const bool gain_ok = gain <= 1.0 + 1e-9;
    if (!finite) ++st.non_finite;
    if (!speed_ok) ++st.speed_violations;
    if (!pos_ok) ++st.position_violations;
    if (!gain_ok) ++st.gain_violations;
    if ((!finite || !speed_ok || !pos_ok || !gain_ok) && st.first_violation.empty()) {
      char buf[300];
      std::snprintf(buf, sizeof buf, "step %ld (kind %d): speed ratio %.17g gain ratio %.17g finite %d q in limits %d",
                    s, kind, ratio_max, gain, finite ? 1 : 0, pos_ok ? 1 : 0);
      st.first_violation = buf;
    }
  }
}

}  // namespace

StressReport run_stress(const StressConfig& config, const StressCaseHook& on_case, const StressProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  Rng g(config.seed);
  StressReport rep;
  for (long i = 0; i < config.clouds; ++i) {
    const StressCase c = random_stress_case(g);
    ++rep.scale_kinds[c.scale_kind];
    rep.single_or_none += (c.ooi.size() == 1 || c.obstacles.size() == 1) ? 1 : 0;
    rep.empty += (c.ooi.empty() || c.obstacles.empty()) ? 1 : 0;
    for (const auto& p : c.ooi) rep.invalid_points += is_valid_point(p) ? 0 : 1;
    for (const auto& p : c.obstacles) rep.invalid_points += is_valid_point(p) ? 0 : 1;
    if (on_case) on_case(i, c);
    run_law(c, i, config.pruned_every, config.kdtree_every, rep.law, rep.kdtree_skipped);
    if (progress) progress(i + 1, elapsed());
  }
  rep.law_wall_s = elapsed();
  run_stepper(config.steps, g, rep.stepper);
  rep.wall_s = elapsed();
  return rep;
}

}  // namespace unveil
