/// @file
/// The two rates of Section VI as one loop object. Every robot cycle (2 ms):
///   v_c1 = eq. (3) from the current FK, for the ROI centre given in the base (world) frame;
///   v_c2 = the latest sample that has *arrived* (sample-and-hold), dropped when stale;
///   u_c  = v_c1 + v_c2, eq. (1), low-pass filtered (pole a = -2.5 on the robot, Section VI):
///          either the whole sum (LowPassInput::u_c) or only the held v_c2 before it is added
///          (LowPassInput::v_c2; the paper motivates the filter by v_c2's discontinuity, Section IV-B);
///   q   <- Stepper::step(q, u_c filtered, dt).
/// v_c2 comes at the camera rate (15 fps, ~67 ms) with a latency: submit_v_c2() records it with the
/// time its frame was captured and the time its computation finishes; it is used from that arrival
/// time on, and its age (for the stale timeout) counts from the capture time.
/// Nothing here throws once constructed; the closed-loop simulation drives it with step(t).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <deque>
#include <optional>
#include <string>

#include "unveil/control/filters.hpp"
#include "unveil/control/params.hpp"
#include "unveil/robot/stepper.hpp"

namespace unveil {

/// Which signal the first-order low-pass filter smooths. The paper says "a pole of a = -2.5 for the
/// low pass filtering of the signal" (Section VI) and motivates the filter by the discontinuity of
/// v_c2 in time (Section IV-B); v_c1 of eq. (3) is continuous.
enum class LowPassInput {
  u_c,   ///< the whole sum: sent = LPF(v_c1 + v_c2)
  v_c2,  ///< only the camera-rate term: sent = v_c1 + LPF(v_c2)
};
/// "u_c" or "v_c2".
const char* to_string(LowPassInput f);

/// The rates, filter, gains and optional additions of the two-rate loop.
struct TwoRateLoopParams {
  double robot_period = 0.002;   ///< robot control cycle [s], Section VI
  double low_pass_pole = -2.5;   ///< pole a of the low-pass filter [1/s], Section VI
  LowPassInput low_pass_input = LowPassInput::u_c;  ///< what the filter smooths
  ControlParams control;         ///< k_p, k_o, ROI radius of eq. (2)-(4) (the rest is unused here)
  StepperParams stepper;         ///< limits, damping, v_c2 timeout and stale policy
  /// Stand-off beside eq. (3) (not in the paper; control/persistent.hpp): v_c1 also pushes the
  /// camera back out when it is deeper than r - standoff_depth in the ROI. 0: off (the paper).
  double standoff_depth = 0.0;
  double standoff_gain = 2.0;   ///< [1/s] of that push
  /// Upright roll (not in the paper; control/persistent.hpp): eq. (3) sets only two rotations of
  /// the camera (k is orthogonal to z), so the roll about the optical axis is free, and on a
  /// 6-joint arm it drifts the wrist into its limits and singularity as the camera circles the
  /// ROI. With a gain > 0, w_z = upright_gain * (the angle from the camera's y axis to base -z in
  /// the image plane) keeps the image upright. 0: off (the paper).
  double upright_gain = 0.0;
  /// Joint-limit avoidance through the same free roll (not in the paper): w_z = -gain * dH/dw_z
  /// with H = sum_i max(0, |q_i - mid_i| - (half_range_i - 1 rad))^2 (zero unless a joint is within
  /// 1 rad of a limit), dq/dw_z = J^-1 e_6 (damped), |w_z| <= 1 rad/s.
  /// 0: off (the paper).
  double limit_avoid_gain = 0.0;
  /// A joint-limit roll below this is not applied [rad/s]: the descent of H slows as it nears
  /// its minimum, and a roll of a few hundredths of a rad/s would keep a holding camera turning.
  double limit_avoid_dead_zone = 0.0;
  /// With true, the roll applied is sign(w) (|w| - dead zone), continuous, instead of w itself
  /// once |w| reaches the dead zone: a roll that hovers at the dead zone then fades, where the
  /// hard cut turns the camera at the dead zone's speed in bursts as other motion moves a joint.
  bool limit_avoid_soft = false;
  /// Parking (not in the paper; PersistentParams::limit_avoid_park): with a value > 0 and a hold
  /// position taken (hold_servo_gain below), the joint-limit roll is scaled by clamp(d / near - 1,
  /// 0, 1), d the camera's distance to the hold position: none within `near` [m], all of it beyond
  /// 2 near, continuous in between. A camera parked at its held view does not move its joints
  /// towards a limit, and the roll's descent of H there, at a rate that slows as the roll fades,
  /// would keep the image turning for seconds. 0: off.
  double limit_avoid_park_near = 0.0;
  /// The hold's servo (not in the paper; PersistentParams::hold_servo): once a v_c2 sample that
  /// carries a hold position has arrived, v_c1 also moves the camera towards that position (base
  /// frame) every cycle from the current pose, hold_servo_gain (p_hold - p_cam), tangential to the
  /// ROI sphere when standoff_depth > 0, at most hold_servo_speed, a cap that ramps up from 0 over
  /// hold_servo_ramp after the arrival of each new position. Like eq. (3) it is a function of the
  /// pose and is not filtered; through the low-pass of v_c2 (tau = 0.4 s) a pull of more than about
  /// 1 /s rings.
  double hold_servo_gain = 2.5;   ///< [1/s]
  double hold_servo_speed = 0.3;  ///< [m/s]
  double hold_servo_ramp = 0.5;   ///< [s]

  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// What one robot cycle did.
struct LoopStep {
  double t = 0.0;                                         ///< time at the end of the cycle [s]
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();  ///< camera pose v_c1 was computed at
  Eigen::Vector3d p_cam_roi = Eigen::Vector3d::Zero();    ///< ROI centre p_r in the camera frame
  Twist v_c1 = Twist::Zero();                             ///< eq. (3)
  Twist v_c2 = Twist::Zero();                             ///< held v_c2 actually used (0 if stale)
  Twist u_c = Twist::Zero();                              ///< v_c1 + v_c2, eq. (1), before the filter
  Twist u_c_filtered = Twist::Zero();                     ///< what was sent to the stepper
                                                          ///< (LPF(u_c), or v_c1 + LPF(v_c2))
  double v_c2_age = 0.0;                                  ///< age of the held v_c2 [s] (inf: none yet)
  StepResult result;                                      ///< the stepper's result (q after the cycle)
};

/// The two-rate loop of the file comment: v_c1 every robot cycle, v_c2 as the camera delivers it.
class TwoRateLoop {
 public:
  /// Starts at time t0 with the arm at q0, filter at rest and no v_c2 yet. Until the first v_c2
  /// arrives, v_c2 = 0 (no OOI visible, Section IV); if none arrives within the timeout after t0
  /// that counts as a stale (dropped) camera stream. Throws std::invalid_argument on bad params.
  TwoRateLoop(const Ur5e& model, const TwoRateLoopParams& params, const JointVector& q0,
              const Eigen::Vector3d& p_base_roi, double t0 = 0.0);

  /// Sets the ROI centre 0p_r in the base frame.
  void set_roi_centre(const Eigen::Vector3d& p_base_roi) { p_base_roi_ = p_base_roi; }

  /// A v_c2 computed from the frame captured at capture_time, available at arrival_time
  /// (>= capture_time). Samples whose arrival is in the future wait; an arrived sample replaces
  /// the held one only if its capture is newer. Returns false (and drops it) when the times are not
  /// finite or arrival_time < capture_time. `p_base_hold`, when set, is the hold's position (base
  /// frame) that the servo of TwoRateLoopParams::hold_servo_gain pulls the camera to once this
  /// sample is taken; a later sample with another position (the hold chose another view) moves it
  /// there and restarts the ramp.
  bool submit_v_c2(const Twist& v_c2, double capture_time, double arrival_time,
                   const std::optional<Eigen::Vector3d>& p_base_hold = std::nullopt);
  /// The hold's position the servo pulls to (unset until a sample carrying one was taken).
  const std::optional<Eigen::Vector3d>& hold_position() const { return hold_position_; }

  /// Advances to time t (dt = t - time()). With dt not finite and positive the arm holds still and
  /// the result says invalid.
  LoopStep step(double t);
  /// Advances by one robot period.
  LoopStep step() { return step(t_ + params_.robot_period); }

  /// The loop's time [s].
  double time() const { return t_; }
  /// The joint angles now [rad].
  const JointVector& q() const { return q_; }
  /// The camera pose now, FK of q().
  Eigen::Isometry3d T_base_cam() const { return stepper_.model().fk_cam(q_); }
  /// The twist last sent to the stepper (LPF(u_c), or v_c1 + LPF(v_c2)).
  const Twist& u_c_filtered() const { return sent_; }
  /// The filter's state: LPF(u_c) or LPF(v_c2), as params().low_pass_input says.
  const Twist& filter_output() const { return filter_.output(); }
  /// The loop's parameters.
  const TwoRateLoopParams& params() const { return params_; }
  /// The stepper it drives.
  const Stepper& stepper() const { return stepper_; }

 private:
  double limit_avoid_roll() const;
  /// The share of the joint-limit roll applied at camera position p_base_cam (1 unless parking).
  double limit_avoid_share(const Eigen::Vector3d& p_base_cam) const;
  struct Pending {
    Twist v_c2;
    double capture_time;
    double arrival_time;
    std::optional<Eigen::Vector3d> p_base_hold;
  };
  Eigen::Vector3d hold_servo(const Eigen::Isometry3d& T_base_cam, const Eigen::Vector3d& p_cam_roi, double t) const;
  TwoRateLoopParams params_;
  Stepper stepper_;
  LowPassFilter filter_;
  Twist sent_ = Twist::Zero();
  SampleHold hold_;
  double held_capture_time_;
  std::deque<Pending> pending_;
  std::optional<Eigen::Vector3d> hold_position_;
  double hold_since_ = 0.0;
  JointVector q_;
  Eigen::Vector3d p_base_roi_;
  double t_;
  double t0_;
};

/// The vine loop's two-rate parameters: 2 ms, pole -2.5 on v_c2 only, vine_control_params().
TwoRateLoopParams vine_loop_params();

}  // namespace unveil
