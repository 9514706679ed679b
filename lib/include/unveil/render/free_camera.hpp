/// @file
/// The free-flying camera of the paper's appendix: a kinematic system whose position and
/// orientation are driven directly by the camera body twist v_c = [v; w] (Section III:
/// v = 0R_c' 0p_c_dot, S(w) = 0R_c' 0R_c_dot), with no robot in between.
///
/// Frames: T_world_cam maps camera-frame coordinates to world coordinates,
/// p_world = R_world_cam p_cam + p_world_cam.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "unveil/control/types.hpp"

namespace unveil {

/// A rigid pose (R, p) in SE(3).
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< R_world_cam
  Eigen::Vector3d p = Eigen::Vector3d::Zero();      ///< p_world_cam
  /// A point given in the camera frame, in world coordinates.
  Eigen::Vector3d to_world(const Eigen::Vector3d& p_cam) const { return R * p_cam + p; }
  /// A point given in world coordinates, in the camera frame.
  Eigen::Vector3d to_cam(const Eigen::Vector3d& p_world) const { return R.transpose() * (p_world - p); }
};

/// exp of S(w) for a rotation vector w (Rodrigues), accurate near w = 0.
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w);

/// The SE(3) exponential of the body twist xi = [v; w] (already multiplied by the time):
/// the relative pose T_a_b reached from frame a by holding the body twist for unit time,
/// R = exp(S(w)), p = V(w) v with V = I + (1 - cos t)/t^2 S(w) + (t - sin t)/t^3 S(w)^2, t = |w|.
Pose se3_exp(const Twist& xi);

/// The free-flying camera: pose state integrated exactly for a body twist held over a step.
class FreeCamera {
 public:
  FreeCamera() = default;
  /// Starts at the pose T_world_cam.
  explicit FreeCamera(const Pose& T_world_cam) : T_world_cam_(T_world_cam) {}

  /// Holds the body twist v_c (camera frame) for dt >= 0: T_world_cam <- T_world_cam exp(v_c dt).
  /// Exact on SE(3) (a held body twist moves the camera along a screw), so splitting a step
  /// into smaller steps with the same twist gives the same pose up to rounding.
  void step(const Twist& v_c, double dt);

  /// The current pose T_world_cam.
  const Pose& pose() const { return T_world_cam_; }
  /// Moves the camera to T_world_cam.
  void set_pose(const Pose& T_world_cam) { T_world_cam_ = T_world_cam; }

 private:
  Pose T_world_cam_;
};

}  // namespace unveil
