/// @file
/// A kinematic UR5e: Universal Robots' published DH table, forward kinematics of the flange and
/// of the eye-in-hand camera, and the camera's geometric Jacobian. Eigen only.
///
/// Frames and names (see docs/design.md): T_A_B maps coordinates in frame B to frame A, so
/// p_A = T_A_B * p_B. `base` is the DH base frame of the arm (the world frame {0} of the paper,
/// Section III), `flange` is the DH frame 6 (tool flange), `cam` is the camera optical frame
/// (z forward, x right, y down). Joint order base to wrist 3, radians.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "unveil/control/types.hpp"

namespace unveil {

/// The six joint values of the arm, base to wrist 3 [rad] (or [rad/s]).
using JointVector = Eigen::Matrix<double, 6, 1>;
/// A 6 x 6 Jacobian of the arm.
using Jacobian6 = Eigen::Matrix<double, 6, 6>;

/// One row of a standard (distal) DH table: T_{i-1,i} = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
struct DhRow {
  double a;      ///< link length [m]
  double d;      ///< link offset [m]
  double alpha;  ///< link twist [rad]
};

/// Universal Robots' published UR5e DH parameters (theta offsets are all zero).
/// d1 0.1625, a2 -0.425, a3 -0.3922, d4 0.1333, d5 0.0997, d6 0.0996; alpha pi/2, 0, 0, pi/2, -pi/2, 0.
const std::array<DhRow, 6>& ur5e_dh();

/// Flange-to-camera transform from a translation [m] and a rotation vector (axis * angle) [rad],
/// both in the flange frame: T_flange_cam = [R(rx,ry,rz), (x,y,z); 0, 1].
Eigen::Isometry3d mount_from_xyz_rotvec(double x, double y, double z, double rx, double ry, double rz);

/// The default mount: a RealSense D435 on a bracket beside the flange. The camera optical frame
/// has the flange's orientation (optical z along the flange z axis, so the camera looks along the
/// tool), its origin 6.5 cm off the flange axis (along flange -y) and 3 cm in front of the flange
/// face (bracket plate plus the depth of the D435 housing to its colour optical centre).
/// As a --mount list: 0,-0.065,0.03,0,0,0.
Eigen::Isometry3d default_d435_mount();

/// The six mount numbers of default_d435_mount(): x, y, z [m], rx, ry, rz [rad].
std::array<double, 6> default_d435_mount_xyz_rotvec();

/// The kinematic model: DH forward kinematics and the camera Jacobians, with a fixed camera mount.
class Ur5e {
 public:
  /// T_flange_cam is the fixed flange-to-camera (optical frame) transform.
  explicit Ur5e(const Eigen::Isometry3d& T_flange_cam = default_d435_mount());

  /// The flange-to-camera transform.
  const Eigen::Isometry3d& T_flange_cam() const { return T_flange_cam_; }

  /// The DH frames 0..6 in the base frame: frames[0] = identity, frames[6] = T_base_flange.
  /// Joint i (1-based) turns about the z axis of frames[i-1].
  std::array<Eigen::Isometry3d, 7> joint_frames(const JointVector& q) const;

  /// Forward kinematics of the flange, T_base_flange(q).
  Eigen::Isometry3d fk_flange(const JointVector& q) const;
  /// Forward kinematics of the camera, T_base_cam(q) = T_base_flange(q) T_flange_cam.
  Eigen::Isometry3d fk_cam(const JointVector& q) const;

  /// Geometric Jacobian of the camera frame expressed in the base frame (spatial, referred to the
  /// camera origin): J_base_cam q_dot = [ 0p_dot_c ; 0w_c ], the velocity of the camera origin and
  /// the angular velocity, both in base coordinates.
  Jacobian6 jacobian_base(const JointVector& q) const;

  /// Body Jacobian of the camera frame, J_cam = diag(R', R') J_base_cam with R = 0R_c:
  /// J_cam q_dot = [ 0R_c' 0p_dot_c ; w_c ] with S(w_c) = 0R_c' 0R_dot_c, the camera body twist
  /// [v; w] of Section III in the camera frame. This is the J of q_dot = J^+(q) u_c, since the
  /// controller's u_c (eq. (1)) is a body twist of the camera.
  Jacobian6 jacobian_cam(const JointVector& q) const;

 private:
  Eigen::Isometry3d T_flange_cam_;
};

}  // namespace unveil
