/// @file
/// The per-pair terms of the active-perception signal, eq. (5)-(9), for one OOI point p_i and one
/// obstacle point p_o, both in the camera frame. The sum over pairs, eq. (10)-(11), is in unveil.hpp.
#pragma once
#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil {

/// s = p_i' p_o / |p_i|: where the obstacle projects along the ray, as a distance from the camera.
double ray_projection_distance(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o);

/// p_hat, eq. (5): the point of the segment camera -> p_i nearest to p_o (0, the projection, or p_i).
Eigen::Vector3d nearest_ray_point(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o);

/// d_0^2 - (d_0 - r)^2 of eq. (6)-(7), written r (2 d_0 - r): no cancellation at tiny r (the
/// difference of squares lost every digit below r ~ 1e-16 d_0 and gave NaN).
inline double barrier_denominator(double r, double d_0) { return r * (2.0 * d_0 - r); }

/// V(r_hat), eq. (6): 0.5 ln^2(d_0^2 / (d_0^2 - (d_0 - r_hat)^2)) for r_hat < d_0, else 0.
/// Taken as written; +inf at r_hat = 0 and NaN below. Callers clamp r_hat (see ControlParams).
double barrier_potential(double r_hat, double d_0);

/// The scalar of eq. (7)-(8): |u| = 2 (d_0 - r_hat) / (d_0^2 - (d_0 - r_hat)^2) * ln(...) for
/// r_hat < d_0, else 0. Same domain caveat as barrier_potential.
double repulsive_speed(double r_hat, double d_0);

/// The result of eq. (5)-(9) for one pair.
struct PairTerms {
  Eigen::Vector3d p_hat = Eigen::Vector3d::Zero();  ///< eq. (5)
  double r_hat = 0.0;                 ///< |p_hat - p_o| - d_c, unclamped
  Eigen::Vector3d u = Eigen::Vector3d::Zero();      ///< eq. (7)-(8), r_hat clamped to r_hat_min
  Eigen::Vector3d w = Eigen::Vector3d::Zero();      ///< w_ij, eq. (9), lever arm clamped to lever_min
  bool contributes = false;           ///< projection inside (0, |p_i|) and r_hat < d_0
  bool r_hat_clamped = false;         ///< r_hat < r_hat_min, barrier evaluated at r_hat_min
  bool lever_clamped = false;         ///< |p_hat - p_i| < lever_min in eq. (9)
};

/// Eq. (5)-(9) for one pair. Degenerate geometry, each with a defined, finite result:
/// - p_i invalid (non-finite or exactly 0): nothing contributes (it is not an OOI point).
/// - p_o exactly on the ray (|p_hat - p_o| = 0): e of (8) has no direction; the push is taken
///   along the unit vector orthogonal to the ray nearest to the camera x axis (y axis if the ray
///   is within ~25 deg of x), so the push is deterministic and still orthogonal to the ray.
/// - r_hat <= r_hat_min: the barrier is evaluated at r_hat_min.
/// - |p_hat - p_i| < lever_min: eq. (9) uses lever_min as the lever arm.
PairTerms pair_terms(const Eigen::Vector3d& p_i, const Eigen::Vector3d& p_o, const ControlParams& params);

}  // namespace unveil
