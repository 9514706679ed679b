#include "unveil/control/barrier.hpp"

#include <algorithm>
#include <cmath>

namespace unveil {

double ray_projection_distance(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o) {
  return p_i.dot(p_o) / safe_norm3(p_i);
}

Eigen::Vector3d nearest_ray_point(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o) {
  const double len = safe_norm3(p_i);
  const double s = p_i.dot(p_o) / len;                // eq. (5): p_i' p_o / |p_i|
  if (s <= 0.0) return Eigen::Vector3d::Zero();       // behind the camera: p_hat = 0
  if (s >= len) return p_i;                           // beyond p_i: p_hat = p_i
  return (s / len) * p_i;                             // p_i p_i' p_o / (p_i' p_i)
}

double barrier_potential(double r_hat, double d_0) {
  if (r_hat >= d_0) return 0.0;
  const double g = d_0 * d_0 / barrier_denominator(r_hat, d_0);
  const double l = std::log(g);
  return 0.5 * l * l;  // eq. (6)
}

double repulsive_speed(double r_hat, double d_0) {
  if (r_hat >= d_0) return 0.0;
  const double den = barrier_denominator(r_hat, d_0);
  // eq. (7) times the magnitude (d_0 - r_hat) of e in eq. (8)
  return 2.0 / den * std::log(d_0 * d_0 / den) * (d_0 - r_hat);
}

namespace {
// Unit vector orthogonal to the unit ray direction d: the camera x axis projected off d (the y
// axis when d is within ~25 deg of x). Used only when an obstacle lies exactly on the ray.
Eigen::Vector3d fallback_normal(const Eigen::Vector3d& d) {
  const Eigen::Vector3d a = std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (a - a.dot(d) * d).normalized();
}
}  // namespace

PairTerms pair_terms(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o, const ControlParams& params) {
  PairTerms t;
  if (!is_valid_point(p_i) || !is_valid_point(p_o)) return t;
  const double len = safe_norm3(p_i);
  const Eigen::Vector3d d = p_i / len;
  const double s = d.dot(p_o);
  t.p_hat = nearest_ray_point(p_i, p_o);                  // eq. (5)
  const Eigen::Vector3d diff = t.p_hat - p_o;
  const double dist = safe_norm3(diff);
  t.r_hat = dist - params.d_c;                            // r_hat = |p_hat - p_o| - d_c
  if (t.r_hat >= params.d_0) return t;                    // outside the influence: u = 0, eq. (7)
  const double r = std::max(t.r_hat, params.r_hat_min);   // clamp (see ControlParams::r_hat_min)
  t.r_hat_clamped = t.r_hat < params.r_hat_min;
  Eigen::Vector3d e_dir;
  if (dist > 0.0) {
    e_dir = diff / dist;                                  // direction of e, eq. (8)
  } else {
    e_dir = fallback_normal(d);                           // obstacle exactly on the ray
  }
  t.u = repulsive_speed(r, params.d_0) * e_dir;           // eq. (7)-(8)
  if (!(s > 0.0 && s < len)) return t;                    // eq. (9): w_ij = 0 outside (0, |p_i|)
  // eq. (9): w_ij = S(p_hat - p_i) u / |p_hat - p_i|^2, where p_hat - p_i = -(|p_i| - s) d.
  // With the lever arm L = |p_i| - s clamped to lever_min, w_ij = S(-d) u / max(L, lever_min).
  const double lever = len - s;
  t.lever_clamped = lever < params.lever_min;
  t.w = (-d).cross(t.u) / std::max(lever, params.lever_min);
  t.contributes = true;
  return t;
}

}  // namespace unveil
