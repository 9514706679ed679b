/// @file
/// The UR5e kinematic stepper: q_dot = J^+(q) u_c (Section III and VI of the paper), with the
/// safety a real arm needs around it (MoveIt Servo and ur_rtde are the references for behaviour):
/// damped least squares near singularities, one speed-scaling factor for all joints, position
/// limits with a margin (optionally the other joints solved again for what a stopped one no
/// longer gives: StepperParams::limit_resolve), rejection of non-finite input, and dropping a
/// stale v_c2.
/// No exceptions on this path: every call returns a StepResult with a status.
#pragma once
#include <cstdint>
#include <string>

#include "unveil/control/types.hpp"
#include "unveil/robot/ur5e.hpp"

namespace unveil {

/// What to do when v_c2 (the camera-rate term of eq. (1)) is older than the timeout.
enum class StalePolicy {
  continue_on_v_c1,  ///< drop v_c2 (use 0) and keep moving on v_c1 alone
  stop,              ///< hold the arm still until a fresh v_c2 arrives
};

/// The limits, damping and v_c2 timeout of the Stepper (UR5e values by default).
struct StepperParams {
  /// Joint speed limit of every joint [rad/s]; UR5e: 180 deg/s on each joint.
  JointVector max_joint_speed = JointVector::Constant(kPi);
  /// Hard position limits [rad]: UR5e +-360 deg, the elbow +-180 deg in practice.
  ///@{
  JointVector q_min = (JointVector() << -2, -2, -1, -2, -2, -2).finished() * kPi;
  JointVector q_max = (JointVector() << 2, 2, 1, 2, 2, 2).finished() * kPi;
  ///@}
  /// Motion stops this far inside each hard limit [rad] (about 1.1 deg).
  double limit_margin = 0.02;
  /// Damped least squares: below this smallest singular value of J_cam the arm counts as near a
  /// singularity and the damping grows, lambda^2 = damping_max^2 (1 - (sigma_min/threshold)^2).
  double singular_threshold = 0.04;
  /// Damping lambda reached at an exact singularity (sigma_min = 0).
  double damping_max = 0.04;
  /// v_c2 older than this is stale [s]: 3 camera periods at 15 fps (67 ms, Section VI).
  double v_c2_timeout = 0.2;
  /// What happens when v_c2 is stale.
  StalePolicy stale_policy = StalePolicy::continue_on_v_c1;
  /// With joints stopped at a position limit, solve the other joints again for the twist the
  /// stopped ones no longer give (false: the stopped joints' share of u_c is lost, and the
  /// camera moves along whatever the other joints' unchanged velocities give).
  bool limit_resolve = false;
  /// Weight of the roll about the optical axis (the twist's last row) in that solve, in [0, 1]:
  /// with one joint stopped, five cannot give all six components, and the roll, which eq. (3)
  /// leaves free, is the one given up first.
  double limit_resolve_roll_weight = 0.1;
  /// In that solve a translation of this length per second weighs as much as a rotation of 1
  /// rad/s [m]: 0.1 m holds the camera's distance from a ROI 0.4 m away, where the same turn
  /// moves the view 4 times as far as its translation would.
  double limit_resolve_length = 0.1;

  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// The outcome of a step, most important flag first (see StepResult::status).
enum class StepStatus { ok, scaled, near_singularity, at_limit, invalid };
/// "ok", "scaled", "near_singularity", "at_limit", "invalid".
const char* to_string(StepStatus s);

/// What one step did, and why.
struct StepResult {
  /// The most important of the flags below: invalid > at_limit > near_singularity > scaled > ok.
  StepStatus status = StepStatus::ok;
  JointVector q = JointVector::Zero();     ///< joint state after the step (the input q when held)
  JointVector qdot = JointVector::Zero();  ///< joint velocity applied over the step [rad/s]
  double scale = 1.0;                      ///< speed-scaling factor applied to the whole q_dot, in (0, 1]
  bool invalid = false;           ///< non-finite or out-of-range input, or bad params: held still
  bool near_singularity = false;  ///< sigma_min(J_cam) < singular_threshold: damping active
  bool scaled = false;            ///< scale < 1
  bool at_limit = false;          ///< some joints stopped at their position limit (see limited_joints)
  bool v_c2_stale = false;        ///< v_c2 was older than the timeout and dropped
  bool stopped = false;           ///< held still because of StalePolicy::stop
  std::uint8_t limited_joints = 0;  ///< bit i set: joint i was stopped at a limit
  double sigma_min = 0.0;         ///< smallest singular value of J_cam at q
  double damping = 0.0;           ///< lambda used
  const char* reason = "";        ///< for invalid: which input was rejected (static text)
};

/// The kinematic stepper q_dot = J^+(q) u_c with the safety of the file comment.
class Stepper {
 public:
  /// Does not validate: an invalid params set makes every step() return invalid (see validate()).
  explicit Stepper(Ur5e model = Ur5e(), StepperParams params = {});

  /// The arm.
  const Ur5e& model() const { return model_; }
  /// The limits and damping.
  const StepperParams& params() const { return params_; }

  /// One step: q_dot = J_cam^+(q) u_c with damped least squares, scaled to the speed limits,
  /// stopped at the position limits, integrated as q + q_dot dt. u_c is the camera body twist
  /// [v; w] (camera frame), eq. (1).
  StepResult step(const JointVector& q, const Twist& u_c, double dt) const;

  /// The same with u_c = v_c1 + v_c2 (eq. (1)), where v_c2 is dropped when v_c2_age exceeds
  /// params.v_c2_timeout (then v_c1 alone, or a hold, as params.stale_policy says).
  StepResult step(const JointVector& q, const Twist& v_c1, const Twist& v_c2, double v_c2_age, double dt) const;

  /// True when a v_c2 of this age must be dropped (age > timeout, or not finite).
  bool v_c2_is_stale(double v_c2_age) const;

  /// The damped least-squares joint velocity for u_c at q, before any limit, and its
  /// singularity diagnostics (sigma_min, damping, near_singularity).
  JointVector dls_qdot(const JointVector& q, const Twist& u_c, StepResult* diag = nullptr) const;

 private:
  /// limit_resolve: qdot of the joints not in `limited` solved again for u less the stopped
  /// joints' part, scaled to the speed limits and stopped at the position limits (a joint newly
  /// stopped joins `limited`, and the others are solved again).
  void resolve_at_limits(const JointVector& q, const Twist& u, double lambda2, double dt, JointVector& qdot,
                         std::uint8_t& limited) const;

  Ur5e model_;
  StepperParams params_;
  std::string params_error_;
};

/// Numerical inverse kinematics of the camera frame (damped Newton on the body error, several
/// seeds): joints q with fk_cam(q) = T_base_cam_goal, inside the stepper's position limits with
/// their margin, preferring the best-conditioned solution. Throws Error when no seed converges
/// to 1e-9 m / 1e-9 rad.
JointVector solve_camera_ik(const Ur5e& arm, const Eigen::Isometry3d& T_base_cam_goal, const StepperParams& limits);

}  // namespace unveil
