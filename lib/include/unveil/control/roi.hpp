/// @file
/// ROI reaching and centring, eq. (2)-(4).
#pragma once
#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil {

/// The quantities of eq. (2)-(4) for one ROI centre p_r given in the camera frame.
struct RoiTerms {
  double f = 0.0;                              ///< f(p_r) = p_r'p_r - r^2, eq. (2)
  double theta = 0.0;                          ///< angle between p_r and the z axis [rad], eq. (4)
  Eigen::Vector3d k_axis = Eigen::Vector3d::Zero();  ///< unit rotation axis k, eq. (4) (0 if theta = 0)
};

/// Eq. (2) and (4). Degenerate geometry, each with a defined result:
/// - p_r = 0 (camera at the ROI centre): theta = 0, k = 0 (no direction to centre on).
/// - p_r on the +z axis: theta = 0, k = 0 (already centred; the axis of (4) is 0/0).
/// - p_r on the -z axis: theta = pi and k = +x (every axis orthogonal to z is a minimum rotation;
///   x is chosen so the result is deterministic).
/// theta is computed as atan2(|z x p_r|, z'p_r), which equals acos(z'p_r/|p_r|) of (4) and keeps
/// full precision near 0 and pi. Non-finite p_r gives all zeros.
RoiTerms roi_terms(const Eigen::Vector3d& p_r, double roi_radius);

/// v_c1 = [k_p max(0, f(p_r)) p_r; k_o theta k], eq. (3). Zero for a non-finite p_r.
Twist roi_velocity(const Eigen::Vector3d& p_r, const ControlParams& params);

}  // namespace unveil
