#include "unveil/robot/two_rate_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "unveil/control/params.hpp"
#include "unveil/control/persistent.hpp"
#include "unveil/control/roi.hpp"

namespace unveil {

const char* to_string(LowPassInput f) { return f == LowPassInput::u_c ? "u_c" : "v_c2"; }

std::string TwoRateLoopParams::validate() const {
  if (!std::isfinite(robot_period) || robot_period <= 0.0)
    return invalid_field("robot_period", robot_period, "finite and positive");
  if (!std::isfinite(low_pass_pole) || low_pass_pole >= 0.0)
    return invalid_field("low_pass_pole", low_pass_pole, "finite and negative");
  if (low_pass_input != LowPassInput::u_c && low_pass_input != LowPassInput::v_c2)
    return field_message("low_pass_input", std::to_string(static_cast<int>(low_pass_input)), "must be u_c or v_c2");
  if (!std::isfinite(standoff_depth) || standoff_depth < 0.0 || standoff_depth >= control.roi_radius)
    return invalid_field("standoff_depth", standoff_depth, "in [0, roi_radius)");
  if (!std::isfinite(limit_avoid_gain) || limit_avoid_gain < 0.0)
    return invalid_field("limit_avoid_gain", limit_avoid_gain, "finite and >= 0");
  if (!std::isfinite(limit_avoid_dead_zone) || limit_avoid_dead_zone < 0.0)
    return invalid_field("limit_avoid_dead_zone", limit_avoid_dead_zone, "finite and >= 0");
  if (!std::isfinite(limit_avoid_park_near) || limit_avoid_park_near < 0.0)
    return invalid_field("limit_avoid_park_near", limit_avoid_park_near, "finite and >= 0");
  if (!std::isfinite(upright_gain) || upright_gain < 0.0) return invalid_field("upright_gain", upright_gain, "finite and >= 0");
  if (!std::isfinite(standoff_gain) || standoff_gain <= 0.0)
    return invalid_field("standoff_gain", standoff_gain, "finite and positive");
  if (!std::isfinite(hold_servo_gain) || hold_servo_gain <= 0.0)
    return invalid_field("hold_servo_gain", hold_servo_gain, "finite and positive");
  if (!std::isfinite(hold_servo_speed) || hold_servo_speed <= 0.0)
    return invalid_field("hold_servo_speed", hold_servo_speed, "finite and positive");
  if (!std::isfinite(hold_servo_ramp) || hold_servo_ramp < 0.0)
    return invalid_field("hold_servo_ramp", hold_servo_ramp, "finite and >= 0");
  std::string e = control.validate();
  if (!e.empty()) return "control." + e;
  e = stepper.validate();
  if (!e.empty()) return "stepper." + e;
  return {};
}

namespace {
const TwoRateLoopParams& checked(const TwoRateLoopParams& p) {
  const std::string e = p.validate();
  if (!e.empty()) throw std::invalid_argument("TwoRateLoopParams: " + e);
  return p;
}
}  // namespace

TwoRateLoop::TwoRateLoop(const Ur5e& model, const TwoRateLoopParams& params, const JointVector& q0,
                         const Eigen::Vector3d& p_base_roi, double t0)
    : params_(checked(params)),
      stepper_(model, params.stepper),
      filter_(params.low_pass_pole),
      held_capture_time_(-std::numeric_limits<double>::infinity()),
      q_(q0),
      p_base_roi_(p_base_roi),
      t_(t0),
      t0_(t0) {}

bool TwoRateLoop::submit_v_c2(const Twist& v_c2, double capture_time, double arrival_time,
                              const std::optional<Eigen::Vector3d>& p_base_hold) {
  if (!std::isfinite(capture_time) || !std::isfinite(arrival_time) || arrival_time < capture_time) return false;
  if (p_base_hold && !p_base_hold->allFinite()) return false;
  // Keep the queue ordered by arrival (computations may finish out of order).
  auto it = pending_.end();
  while (it != pending_.begin() && std::prev(it)->arrival_time > arrival_time) --it;
  pending_.insert(it, Pending{v_c2, capture_time, arrival_time, p_base_hold});
  return true;
}

double TwoRateLoop::limit_avoid_roll() const {
  // dq/dw_z: the joint motion of a unit roll about the optical axis, J x = e_6 (damped least squares).
  const Jacobian6 J = stepper_.model().jacobian_cam(q_);
  Twist e6 = Twist::Zero();
  e6(5) = 1.0;
  const JointVector x = J.transpose() * (J * J.transpose() + 1e-4 * Jacobian6::Identity()).ldlt().solve(e6);
  const StepperParams& sp = params_.stepper;
  // H = sum_i max(0, |q_i - mid_i| - (half_i - band))^2 / band^2: zero (and the roll left alone,
  // so that the camera can settle) unless a joint is within `band` of a limit.
  constexpr double band = 1.0;  // [rad]
  double g = 0.0;  // dH/dw_z
  for (int i = 0; i < 6; ++i) {
    const double mid = 0.5 * (sp.q_max(i) + sp.q_min(i)), half = 0.5 * (sp.q_max(i) - sp.q_min(i));
    const double off = q_(i) - mid, excess = std::abs(off) - (half - band);
    if (excess > 0.0) g += 2.0 * excess / (band * band) * (off > 0.0 ? 1.0 : -1.0) * x(i);
  }
  const double w = -params_.limit_avoid_gain * g;
  if (std::abs(w) < params_.limit_avoid_dead_zone) return 0.0;
  const double applied = params_.limit_avoid_soft ? w - std::copysign(params_.limit_avoid_dead_zone, w) : w;
  return std::max(-1.0, std::min(1.0, applied));
}

double TwoRateLoop::limit_avoid_share(const Eigen::Vector3d& p_base_cam) const {
  const double near = params_.limit_avoid_park_near;
  if (!(near > 0.0) || !hold_position_) return 1.0;
  return std::clamp((*hold_position_ - p_base_cam).norm() / near - 1.0, 0.0, 1.0);
}

Eigen::Vector3d TwoRateLoop::hold_servo(const Eigen::Isometry3d& T_base_cam, const Eigen::Vector3d& p_cam_roi, double t) const {
  Eigen::Vector3d v = params_.hold_servo_gain * (T_base_cam.linear().transpose() * (*hold_position_ - T_base_cam.translation()));
  if (params_.standoff_depth > 0.0) v = tangential(v, p_cam_roi);
  const double ramp = params_.hold_servo_ramp > 0.0 ? std::clamp((t - hold_since_) / params_.hold_servo_ramp, 0.0, 1.0) : 1.0;
  const double cap = ramp * params_.hold_servo_speed, n = v.norm();
  return n > cap ? Eigen::Vector3d(v * (cap / n)) : v;
}

LoopStep TwoRateLoop::step(double t) {
  LoopStep out;
  out.t = t;
  const double dt = t - t_;

  // Sample-and-hold of v_c2 (Section VI): every sample that has arrived by t, newest capture wins.
  while (!pending_.empty() && pending_.front().arrival_time <= t) {
    const Pending& s = pending_.front();
    if (s.capture_time > held_capture_time_) {
      hold_.set(s.v_c2, s.capture_time);
      held_capture_time_ = s.capture_time;
      // A new position (the hold chose again) restarts the servo's ramp; the same one keeps it.
      if (s.p_base_hold && (!hold_position_ || *s.p_base_hold != *hold_position_)) {
        hold_position_ = s.p_base_hold;
        hold_since_ = s.arrival_time;
      }
    }
    pending_.pop_front();
  }
  // Age counts from the capture; with no sample yet, from the start of the loop.
  out.v_c2_age = hold_.has_sample() ? hold_.age(t) : t - t0_;

  // v_c1 from the current pose, eq. (3): p_r = 0R_c' (0p_r - 0p_c), the ROI centre in the camera frame.
  out.T_base_cam = stepper_.model().fk_cam(q_);
  out.p_cam_roi = out.T_base_cam.inverse() * p_base_roi_;
  out.v_c1 = roi_velocity(out.p_cam_roi, params_.control);
  if (params_.standoff_depth > 0.0)  // the stand-off addition beside eq. (3); off for the paper's law
    out.v_c1 += standoff_velocity(out.p_cam_roi, params_.control.roi_radius, params_.standoff_depth, params_.standoff_gain);
  if (params_.upright_gain > 0.0)  // the upright roll addition beside eq. (3); off for the paper's law
    out.v_c1(5) += params_.upright_gain * upright_roll_error(out.T_base_cam.linear());
  if (params_.limit_avoid_gain > 0.0) {
    const double share = limit_avoid_share(out.T_base_cam.translation());
    if (share > 0.0) out.v_c1(5) += share * limit_avoid_roll();
  }
  if (hold_position_) out.v_c1.head<3>() += hold_servo(out.T_base_cam, out.p_cam_roi, t);

  const bool stale = stepper_.v_c2_is_stale(out.v_c2_age);
  out.v_c2 = stale ? Twist::Zero() : hold_.value();
  out.u_c = out.v_c1 + out.v_c2;  // eq. (1)

  if (!std::isfinite(dt) || dt <= 0.0) {
    out.result = stepper_.step(q_, sent_, dt);  // invalid: holds
    out.result.v_c2_stale = stale;
    out.u_c_filtered = sent_;
    return out;
  }

  if (stale && params_.stepper.stale_policy == StalePolicy::stop) {
    filter_.reset();  // the arm stops; it restarts from rest when a fresh v_c2 arrives
    sent_.setZero();
    out.u_c_filtered = sent_;
    out.result = stepper_.step(q_, out.v_c1, out.v_c2, out.v_c2_age, dt);
  } else if (!out.u_c.allFinite()) {
    // Reject without poisoning the filter state: the arm holds this cycle.
    out.result = stepper_.step(q_, out.u_c, dt);
    out.result.v_c2_stale = stale;
    out.u_c_filtered = sent_;
  } else {
    // Low-pass, pole a (Section VI): the whole u_c, or only v_c2 before it joins v_c1, eq. (1).
    if (params_.low_pass_input == LowPassInput::u_c) sent_ = filter_.step(out.u_c, dt);
    else sent_ = out.v_c1 + filter_.step(out.v_c2, dt);
    out.u_c_filtered = sent_;
    out.result = stepper_.step(q_, sent_, dt);
    out.result.v_c2_stale = stale;
  }
  if (!out.result.invalid) q_ = out.result.q;
  t_ = t;
  return out;
}

TwoRateLoopParams vine_loop_params() {
  TwoRateLoopParams p;
  p.control = vine_control_params();
  p.low_pass_input = LowPassInput::v_c2;
  return p;
}

}  // namespace unveil
