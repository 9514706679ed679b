// The two-rate loop of Section VI: v_c1 at 2 ms from FK, v_c2 at camera rate with latency
// (sample-and-hold), low-pass pole -2.5, stepper. Closed loop with v_c1 alone reaches and centres.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "unveil/robot/two_rate_loop.hpp"

using unveil::JointVector;
using unveil::LoopStep;
using unveil::Twist;
using unveil::TwoRateLoop;
using unveil::TwoRateLoopParams;
using unveil::Ur5e;

namespace {
JointVector jv(double a, double b, double c, double d, double e, double f) {
  return (JointVector() << a, b, c, d, e, f).finished();
}
Twist tw(double a, double b, double c, double d, double e, double f) {
  return (Twist() << a, b, c, d, e, f).finished();
}
// Angle between the camera's optical axis and the direction to p (camera frame), objective 2.
double view_angle(const Eigen::Vector3d& p_cam) { return std::acos(std::min(1.0, p_cam.z() / p_cam.norm())); }

const JointVector kWork = jv(0.3, -1.9, 1.8, -1.5, -1.57, 0.2);
}  // namespace

TEST_CASE("robot loop: v_c1 alone reaches the ROI and centres it from several starts", "[robot]") {
  const Ur5e arm;  // default D435 mount
  const TwoRateLoopParams params;  // k_p = k_o = 5, r = 0.4 m, pole -2.5, 2 ms (Section VI)
  const double r = params.control.roi_radius;
  const Eigen::Vector3d p_base_roi(-0.55, 0.25, 0.05);
  const JointVector starts[] = {
      jv(0.3, -1.9, 1.8, -1.5, -1.57, 0.2),    jv(0.0, -1.57, 1.57, -1.57, -1.57, 0.0),
      jv(-0.6, -2.2, 2.0, -1.2, -1.57, 0.5),   jv(0.9, -1.3, 1.2, -1.9, -1.3, -0.4),
      jv(0.3, -1.2, 0.9, -1.0, -1.8, 0.0),
  };
  const JointVector lo = params.stepper.q_min.array() + params.stepper.limit_margin;
  const JointVector hi = params.stepper.q_max.array() - params.stepper.limit_margin;
  for (const JointVector& q0 : starts) {
    INFO("start q = " << q0.transpose());
    const Eigen::Vector3d p0 = arm.fk_cam(q0).inverse() * p_base_roi;
    REQUIRE(p0.norm() > r + 0.1);        // starts outside the ROI ...
    REQUIRE(view_angle(p0) > 0.3);       // ... and off-centre
    TwoRateLoop loop(arm, params, q0, p_base_roi);
    for (int k = 0; k < 6000; ++k) {  // 12 s at 2 ms; no v_c2 is ever submitted
      const LoopStep s = loop.step();
      REQUIRE(!s.result.invalid);
      for (int i = 0; i < 6; ++i) {
        REQUIRE(loop.q()(i) >= lo(i));
        REQUIRE(loop.q()(i) <= hi(i));
      }
      REQUIRE(s.result.qdot.cwiseAbs().maxCoeff() <= params.stepper.max_joint_speed(0) * (1 + 1e-12));
    }
    // Independent of the loop's internals: FK of the final joints, the ROI centre in the camera frame.
    const Eigen::Vector3d p = arm.fk_cam(loop.q()).inverse() * p_base_roi;
    CHECK(p.norm() <= r + 1e-3);          // objective 1: in the ROI
    CHECK(view_angle(p) < 1e-4);          // objective 2: centred
    CHECK(p.z() > 0.0);                   // in front of the camera
  }
}

TEST_CASE("robot loop: the sum is low-pass filtered with the pole -2.5", "[robot]") {
  const Ur5e arm;
  const TwoRateLoopParams params;
  // ROI centre 0.2 m straight ahead: inside the ROI and centred, so v_c1 = 0 (eq. (3)) and a
  // forward v_c2 keeps it so; u_c = v_c2 and the filter's step response is v (1 - exp(a t)).
  const Eigen::Vector3d p_base_roi = arm.fk_cam(kWork) * Eigen::Vector3d(0, 0, 0.2);
  TwoRateLoop loop(arm, params, kWork, p_base_roi);
  const Twist v = tw(0, 0, 0.01, 0, 0, 0);
  double next_capture = 0.0;
  LoopStep s;
  double v_c1_max = 0.0;  // FK drift (second-order Euler error) makes v_c1 tiny but not zero
  for (int k = 1; k <= 500; ++k) {  // 1 s
    const double t = k * params.robot_period;
    while (next_capture <= t) {  // a camera at 15 fps with zero latency, always the same v_c2
      loop.submit_v_c2(v, next_capture, next_capture);
      next_capture += 1.0 / 15.0;
    }
    s = loop.step(t);
    v_c1_max = std::max(v_c1_max, s.v_c1.norm());
    REQUIRE(v_c1_max < 1e-2 * v.norm());
    REQUIRE(!s.result.v_c2_stale);
    if (k == 1 || k == 200 || k == 500) {
      // A unit-DC-gain first-order filter moves its output by at most sup|input change|, so the
      // v_c1 residue bounds the deviation from the pure step response.
      INFO("t = " << t);
      CHECK((s.u_c_filtered - v * (1.0 - std::exp(-2.5 * t))).norm() <= v_c1_max + 1e-15);
    }
  }
}

TEST_CASE("robot loop: with the filter on v_c2 only, v_c1 goes to the stepper unfiltered", "[robot]") {
  const Ur5e arm;
  TwoRateLoopParams params;
  params.low_pass_input = unveil::LowPassInput::v_c2;
  CHECK(params.validate().empty());
  // ROI centre 1 m ahead and off-axis: v_c1 is large from the first cycle (eq. (3)); a constant v_c2
  // arrives at 15 fps. Sent = v_c1 + LPF(v_c2): the v_c2 part follows the step response.
  const Eigen::Vector3d p_base_roi = arm.fk_cam(kWork) * Eigen::Vector3d(0.1, 0, 1.0);
  TwoRateLoop loop(arm, params, kWork, p_base_roi);
  const Twist v = tw(0.01, 0, 0, 0, 0.02, 0);
  double next_capture = 0.0;
  for (int k = 1; k <= 300; ++k) {
    const double t = k * params.robot_period;
    while (next_capture <= t) {
      loop.submit_v_c2(v, next_capture, next_capture);
      next_capture += 1.0 / 15.0;
    }
    const LoopStep s = loop.step(t);
    REQUIRE(!s.result.v_c2_stale);
    const Twist filtered_v_c2 = v * (1.0 - std::exp(-2.5 * t));
    INFO("t = " << t);
    REQUIRE((s.u_c_filtered - (s.v_c1 + filtered_v_c2)).norm() <= 1e-12);
    REQUIRE((loop.filter_output() - filtered_v_c2).norm() <= 1e-12);
    if (k == 1) CHECK(s.v_c1.head<3>().norm() > 1.0);  // no lag on v_c1: sent in full at once
  }
  // The same set-up filtering u_c lags v_c1 by the filter: the first cycle sends 1 - exp(-2.5 dt) of it.
  TwoRateLoopParams pu;
  TwoRateLoop lu(arm, pu, kWork, p_base_roi);
  const LoopStep s1 = lu.step(pu.robot_period);
  CHECK((s1.u_c_filtered - s1.u_c * (1.0 - std::exp(-2.5 * pu.robot_period))).norm() <= 1e-12);
  CHECK(std::string(unveil::to_string(unveil::LowPassInput::v_c2)) == "v_c2");
}

TEST_CASE("robot loop: v_c2 is held from its arrival, with latency and out-of-order samples", "[robot]") {
  const Ur5e arm;
  TwoRateLoopParams params;
  params.stepper.v_c2_timeout = 0.2;
  const Eigen::Vector3d p_base_roi = arm.fk_cam(kWork) * Eigen::Vector3d(0, 0, 0.2);
  TwoRateLoop loop(arm, params, kWork, p_base_roi);
  const Twist a = tw(0.001, 0, 0, 0, 0, 0), b = tw(0, 0.001, 0, 0, 0, 0), c = tw(0, 0, 0.001, 0, 0, 0);
  CHECK(!loop.submit_v_c2(a, 0.1, 0.05));  // arrives before it was captured
  CHECK(!loop.submit_v_c2(a, std::numeric_limits<double>::quiet_NaN(), 0.05));
  REQUIRE(loop.submit_v_c2(a, 0.100, 0.201));  // newest capture, slow computation
  REQUIRE(loop.submit_v_c2(b, 0.050, 0.151));  // older capture, arrives first
  REQUIRE(loop.submit_v_c2(c, 0.020, 0.251));  // oldest capture, arrives last: ignored
  for (int k = 1; k <= 200; ++k) {
    const double t = k * 0.002;
    const LoopStep s = loop.step(t);
    INFO("t = " << t);
    if (t < 0.151) {
      CHECK(s.v_c2 == Twist::Zero());  // nothing has arrived: v_c2 = 0 (Section IV)
      CHECK(!s.result.v_c2_stale);     // and the loop started less than a timeout ago
    } else if (t < 0.201) {
      CHECK(s.v_c2 == b);
      CHECK(s.v_c2_age == Approx(t - 0.05));
    } else if (t < 0.299) {
      CHECK(s.v_c2 == a);  // c (captured earlier than a) never replaces it
      CHECK(s.v_c2_age == Approx(t - 0.1));
      CHECK(!s.result.v_c2_stale);
    } else if (t > 0.3001) {
      CHECK(s.v_c2 == Twist::Zero());  // a's capture is more than 0.2 s old: dropped
      CHECK(s.result.v_c2_stale);
      CHECK(!s.result.stopped);
    }
  }
}

TEST_CASE("robot loop: a dropped camera stream is stale after the timeout", "[robot]") {
  const Ur5e arm;
  const Eigen::Vector3d p_base_roi(-0.55, 0.25, 0.05);  // far away: v_c1 is not zero
  SECTION("continue on v_c1") {
    TwoRateLoopParams params;
    TwoRateLoop loop(arm, params, kWork, p_base_roi);
    loop.submit_v_c2(tw(0, 0, 0, 0.05, 0, 0), 0.0, 0.03);
    for (int k = 1; k <= 250; ++k) {
      const LoopStep s = loop.step();
      if (std::abs(s.t - params.stepper.v_c2_timeout) < 1e-9) continue;  // the boundary itself
      const bool expect_stale = s.t > params.stepper.v_c2_timeout;
      CHECK(s.result.v_c2_stale == expect_stale);
      if (expect_stale) {
        CHECK(s.v_c2 == Twist::Zero());
        CHECK(s.u_c == s.v_c1);
        CHECK(s.result.qdot.norm() > 0.0);  // still moving on v_c1
      }
    }
  }
  SECTION("stop") {
    TwoRateLoopParams params;
    params.stepper.stale_policy = unveil::StalePolicy::stop;
    params.stepper.v_c2_timeout = 0.1;
    TwoRateLoop loop(arm, params, kWork, p_base_roi);
    // No v_c2 at all: within the timeout from the start the arm moves on v_c1, then it stops.
    JointVector q_stop;
    for (int k = 1; k <= 100; ++k) {
      const LoopStep s = loop.step();
      if (s.t <= 0.1 - 1e-9) {
        CHECK(!s.result.stopped);
        CHECK(s.result.qdot.norm() > 0.0);
      } else if (s.t > 0.1 + 1e-9) {
        CHECK(s.result.stopped);
        CHECK(s.result.v_c2_stale);
        CHECK(s.result.qdot == JointVector::Zero());
        CHECK(loop.u_c_filtered() == Twist::Zero());
      }
    }
    q_stop = loop.q();
    for (int k = 0; k < 10; ++k) loop.step();
    CHECK(loop.q() == q_stop);
    // A fresh v_c2 restarts the arm.
    loop.submit_v_c2(Twist::Zero(), loop.time(), loop.time());
    const LoopStep s = loop.step();
    CHECK(!s.result.stopped);
    CHECK(s.result.qdot.norm() > 0.0);
  }
}

TEST_CASE("robot loop: non-finite v_c2 and a bad time hold the arm", "[robot]") {
  const Ur5e arm;
  const TwoRateLoopParams params;
  const Eigen::Vector3d p_base_roi(-0.55, 0.25, 0.05);
  TwoRateLoop loop(arm, params, kWork, p_base_roi);
  for (int k = 0; k < 10; ++k) loop.step();
  const JointVector q_before = loop.q();
  const Twist u_before = loop.u_c_filtered();
  loop.submit_v_c2(tw(std::numeric_limits<double>::quiet_NaN(), 0, 0, 0, 0, 0), loop.time(), loop.time());
  for (int k = 0; k < 5; ++k) {
    const LoopStep s = loop.step();
    CHECK(s.result.status == unveil::StepStatus::invalid);
    CHECK(s.result.qdot == JointVector::Zero());
  }
  CHECK(loop.q() == q_before);
  CHECK(loop.u_c_filtered() == u_before);  // the filter state is not poisoned
  // Time that does not advance: invalid, nothing moves, the clock stays.
  const double t = loop.time();
  const LoopStep same = loop.step(t);
  CHECK(same.result.invalid);
  CHECK(loop.time() == t);
  CHECK(loop.step(std::numeric_limits<double>::quiet_NaN()).result.invalid);
  CHECK(loop.q() == q_before);
  // A finite v_c2 makes it move again.
  loop.submit_v_c2(Twist::Zero(), loop.time(), loop.time());
  const LoopStep s = loop.step();
  CHECK(!s.result.invalid);
  CHECK(s.result.qdot.norm() > 0.0);
  CHECK(loop.q().allFinite());
}

TEST_CASE("robot loop: params validate names the field", "[robot]") {
  TwoRateLoopParams p;
  CHECK(p.validate().empty());
  p.low_pass_pole = 2.5;
  CHECK_THAT(p.validate(), Catch::Contains("low_pass_pole") && Catch::Contains("2.5"));
  p = TwoRateLoopParams();
  p.stepper.v_c2_timeout = -1;
  CHECK_THAT(p.validate(), Catch::Contains("stepper.v_c2_timeout"));
  CHECK_THROWS_AS(TwoRateLoop(Ur5e(), p, kWork, Eigen::Vector3d(0, 0, 0)), std::invalid_argument);
}

TEST_CASE("robot loop: the hold's servo pulls the camera to the hold position from the current pose", "[robot]") {
  const Ur5e arm;
  TwoRateLoopParams params;
  params.low_pass_input = unveil::LowPassInput::v_c2;
  params.hold_servo_gain = 2.5;
  params.hold_servo_speed = 0.3;
  params.hold_servo_ramp = 0.5;
  REQUIRE(params.validate().empty());
  // The ROI centre 0.3 m ahead (inside r = 0.4 m: eq. (3) has no translation, only the centring),
  // the hold position 6 cm to the camera's right, delivered with a v_c2 of zero at t = 0.101 s.
  const Eigen::Isometry3d T0 = arm.fk_cam(kWork);
  const Eigen::Vector3d p_base_roi = T0 * Eigen::Vector3d(0, 0, 0.3);
  const Eigen::Vector3d p_hold = T0 * Eigen::Vector3d(0.06, 0, 0);
  TwoRateLoop loop(arm, params, kWork, p_base_roi);
  REQUIRE(loop.submit_v_c2(Twist::Zero(), 0.05, 0.101, p_hold));
  REQUIRE(!loop.submit_v_c2(Twist::Zero(), 0.05, 0.1, Eigen::Vector3d(std::nan(""), 0, 0)));
  double t = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    t = k * params.robot_period;
    const Eigen::Isometry3d T = loop.T_base_cam();
    const LoopStep s = loop.step(t);
    INFO("t = " << t);
    const Eigen::Vector3d v_lin = s.u_c_filtered.head<3>();
    if (t < 0.101) {
      REQUIRE(!loop.hold_position());
      REQUIRE(v_lin.norm() <= 1e-12);  // centred, inside the ROI: nothing translates
      continue;
    }
    REQUIRE(loop.hold_position());
    // Independently of the loop: gain (p_hold - p) in the camera frame, capped by the ramped speed.
    Eigen::Vector3d want = 2.5 * (T.linear().transpose() * (p_hold - T.translation()));
    const double cap = 0.3 * std::min(1.0, (t - 0.101) / 0.5);
    if (want.norm() > cap) want *= cap / want.norm();
    REQUIRE((s.v_c1.head<3>() - want).norm() <= 1e-9);  // eq. (3) adds no translation here
    REQUIRE(s.u_c_filtered.head<3>().isApprox(s.v_c1.head<3>(), 1e-12));  // unfiltered: v_c2 is 0
    if (k == 1000) loop.submit_v_c2(Twist::Zero(), t, t, p_hold);  // the same position: the ramp goes on
  }
  CHECK((loop.T_base_cam().translation() - p_hold).norm() < 1e-3);
  CHECK((*loop.hold_position() - p_hold).norm() == 0.0);
  // Another position (the hold chose another view) replaces it, and the ramp starts again at its
  // arrival.
  const Eigen::Vector3d p_next = T0 * Eigen::Vector3d(-0.04, 0, 0);
  const double t_next = t + params.robot_period;
  REQUIRE(loop.submit_v_c2(Twist::Zero(), t, t_next, p_next));
  for (int k = 1; k <= 50; ++k) {
    t += params.robot_period;
    const Eigen::Isometry3d T = loop.T_base_cam();
    const LoopStep s = loop.step(t);
    INFO("t = " << t);
    REQUIRE((*loop.hold_position() - p_next).norm() == 0.0);
    Eigen::Vector3d want = 2.5 * (T.linear().transpose() * (p_next - T.translation()));
    const double cap = 0.3 * std::min(1.0, (t - t_next) / 0.5);
    if (want.norm() > cap) want *= cap / want.norm();
    REQUIRE((s.v_c1.head<3>() - want).norm() <= 1e-9);
  }
  CHECK((loop.T_base_cam().translation() - p_hold).norm() > 1e-3);  // on its way to p_next
  TwoRateLoopParams bad;
  bad.hold_servo_speed = 0.0;
  CHECK_THAT(bad.validate(), Catch::Contains("hold_servo_speed"));
}
