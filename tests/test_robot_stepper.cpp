// Stepper: first-order motion of the camera, bounded q_dot at singularities, uniform speed
// scaling, position limits and the second solve of the other joints at one (limit_resolve),
// non-finite input and stale v_c2.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

#include "unveil/robot/stepper.hpp"

using unveil::JointVector;
using unveil::StepResult;
using unveil::StepStatus;
using unveil::Stepper;
using unveil::StepperParams;
using unveil::Twist;
using unveil::Ur5e;

namespace {
using unveil::kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

JointVector jv(double a, double b, double c, double d, double e, double f) {
  return (JointVector() << a, b, c, d, e, f).finished();
}
Twist tw(double a, double b, double c, double d, double e, double f) {
  return (Twist() << a, b, c, d, e, f).finished();
}
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}
double sigma_min(const Ur5e& arm, const JointVector& q) {
  return Eigen::JacobiSVD<unveil::Jacobian6>(arm.jacobian_cam(q)).singularValues()(5);
}
Twist random_unit_twist(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Twist u;
  for (int i = 0; i < 6; ++i) u(i) = n(rng);
  return u.normalized();
}
// A well-conditioned working pose: camera in front of the robot, looking forward and down.
const JointVector kWork = jv(0.3, -1.9, 1.8, -1.5, -1.57, 0.2);

StepperParams unlimited_speed() {
  StepperParams p;
  p.max_joint_speed.setConstant(1e9);
  return p;
}

/// 20 random walks of 1500 steps of 10 ms with random twists of size 2 from random joint states:
/// every step inside [q_min + margin, q_max - margin] and within the speed limits. Returns the
/// number of steps that stopped a joint at a limit.
int random_walks_at_limit(const Stepper& stepper, unsigned seed) {
  const StepperParams& p = stepper.params();
  const JointVector lo = p.q_min.array() + p.limit_margin, hi = p.q_max.array() - p.limit_margin;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int limited = 0;
  for (int walk = 0; walk < 20; ++walk) {
    JointVector q;
    for (int i = 0; i < 6; ++i) q(i) = lo(i) + (hi(i) - lo(i)) * u01(rng);
    const Twist u = random_unit_twist(rng) * 2.0;
    for (int k = 0; k < 1500; ++k) {
      const StepResult r = stepper.step(q, u, 0.01);
      REQUIRE(r.status != StepStatus::invalid);
      for (int i = 0; i < 6; ++i) {
        REQUIRE(r.q(i) <= hi(i));
        REQUIRE(r.q(i) >= lo(i));
        REQUIRE(std::abs(r.qdot(i)) <= p.max_joint_speed(i) * (1 + 1e-12));
      }
      limited += r.at_limit ? 1 : 0;
      q = r.q;
    }
  }
  return limited;
}
}  // namespace

TEST_CASE("robot stepper: params validate names the field and the value", "[robot]") {
  CHECK(StepperParams().validate().empty());
  StepperParams p;
  p.limit_margin = -0.5;
  CHECK_THAT(p.validate(), Catch::Contains("limit_margin") && Catch::Contains("-0.5"));
  p = StepperParams();
  p.max_joint_speed(3) = 0.0;
  CHECK_THAT(p.validate(), Catch::Contains("max_joint_speed[3]") && Catch::Contains("= 0"));
  p = StepperParams();
  p.singular_threshold = kNaN;
  CHECK_THAT(p.validate(), Catch::Contains("singular_threshold") && Catch::Contains("nan"));
  p = StepperParams();
  p.q_max(2) = p.q_min(2);
  CHECK_THAT(p.validate(), Catch::Contains("q_max[2]"));
  // A stepper built on bad params refuses every step and holds.
  const Stepper bad(Ur5e(), p);
  const StepResult r = bad.step(kWork, tw(0.01, 0, 0, 0, 0, 0), 0.002);
  CHECK(r.status == StepStatus::invalid);
  CHECK(r.q == kWork);
}

TEST_CASE("robot stepper: a small step moves the camera by u dt to first order", "[robot]") {
  const Stepper stepper;
  const Ur5e& arm = stepper.model();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> dq(-0.4, 0.4);
  int tested = 0;
  for (int trial = 0; trial < 200 && tested < 25; ++trial) {
    JointVector q = kWork;
    for (int i = 0; i < 6; ++i) q(i) += dq(rng);
    if (sigma_min(arm, q) < 0.1) continue;  // away from singularities only
    ++tested;
    Twist u = random_unit_twist(rng);
    u.head<3>() *= 0.05;  // 5 cm/s
    u.tail<3>() *= 0.2;   // 0.2 rad/s
    const double dt = 1e-3;
    const StepResult r = stepper.step(q, u, dt);
    REQUIRE(r.status == StepStatus::ok);
    CHECK(r.scale == 1.0);
    CHECK((r.q - (q + r.qdot * dt)).norm() < 1e-15);
    // Camera displacement in the camera frame: [R'(p1 - p0); log(R0' R1)] vs u dt.
    const Eigen::Isometry3d T0 = arm.fk_cam(q), T1 = arm.fk_cam(r.q);
    Twist moved;
    moved.head<3>() = T0.linear().transpose() * (T1.translation() - T0.translation());
    moved.tail<3>() = log_so3(T0.linear().transpose() * T1.linear());
    INFO("q = " << q.transpose() << " u = " << u.transpose());
    CHECK((moved - u * dt).norm() < 1e-3 * (u * dt).norm());
  }
  CHECK(tested >= 20);
}

TEST_CASE("robot stepper: q_dot stays bounded at wrist, elbow and shoulder singularities", "[robot]") {
  const StepperParams params = unlimited_speed();  // look at the raw damped least squares
  const Stepper stepper(Ur5e(), params);
  const Ur5e& arm = stepper.model();
  // Shoulder: a2 c2 + a3 c23 + d5 s234 = 0 (see the determinant test): q2 = -pi/2, q3 = 0.2 gives
  // c2 = 0, c23 = sin(0.2), so s234 = -a3 sin(0.2) / d5.
  const double q234 = std::asin(0.3922 * std::sin(0.2) / 0.0997);
  const JointVector shoulder = jv(0.4, -kPi / 2, 0.2, q234 + kPi / 2 - 0.2, 1.0, 0.3);
  struct Case { const char* name; JointVector q; };
  const Case cases[] = {
      {"wrist q5 = 0", jv(0.3, -1.9, 1.8, -1.5, 0.0, 0.2)},
      {"wrist q5 = 1e-5", jv(0.3, -1.9, 1.8, -1.5, 1e-5, 0.2)},
      {"wrist q5 = pi", jv(0.3, -1.9, 1.8, -1.5, kPi, 0.2)},
      {"elbow q3 = 0 (arm stretched)", jv(0.3, -1.0, 0.0, -1.5, -1.57, 0.2)},
      {"elbow q3 = 1e-4", jv(0.3, -1.0, 1e-4, -1.5, -1.57, 0.2)},
      {"shoulder", shoulder},
  };
  std::mt19937 rng(3);
  for (const Case& c : cases) {
    INFO(c.name);
    REQUIRE(sigma_min(arm, c.q) < 1e-3);  // it is singular (independent check through the SVD)
    // The worst twist is the left singular vector of the smallest singular value.
    const Eigen::JacobiSVD<unveil::Jacobian6> svd(arm.jacobian_cam(c.q), Eigen::ComputeFullU);
    for (int k = 0; k < 20; ++k) {
      const Twist u = k == 0 ? Twist(svd.matrixU().col(5)) : random_unit_twist(rng);
      const StepResult r = stepper.step(c.q, u, 0.002);
      CHECK(r.status == StepStatus::near_singularity);
      CHECK(r.near_singularity);
      CHECK(r.sigma_min < params.singular_threshold);
      // With damping_max = singular_threshold = eps, every gain sigma / (sigma^2 + lambda^2) <= 1/eps.
      CHECK(r.qdot.norm() <= 1.0 / params.singular_threshold * (1 + 1e-9));
      CHECK(r.qdot.allFinite());
    }
  }
  // Away from singularities there is no damping: J q_dot = u exactly (to rounding).
  const StepResult r = stepper.step(kWork, tw(0.02, -0.01, 0.03, 0.1, 0.0, -0.05), 0.002);
  CHECK(r.status == StepStatus::ok);
  CHECK(r.damping == 0.0);
  CHECK((arm.jacobian_cam(kWork) * r.qdot - tw(0.02, -0.01, 0.03, 0.1, 0.0, -0.05)).norm() < 1e-12);
}

TEST_CASE("robot stepper: speed scaling keeps the direction and respects the limit", "[robot]") {
  std::mt19937 rng(5);
  for (double limit_deg : {180.0, 30.0}) {
    StepperParams p;
    p.max_joint_speed.setConstant(limit_deg * kPi / 180.0);
    const Stepper stepper(Ur5e(), p);
    const Ur5e& arm = stepper.model();
    for (int k = 0; k < 20; ++k) {
      Twist u = random_unit_twist(rng) * 10.0;  // far too fast for the arm
      const StepResult r = stepper.step(kWork, u, 0.002);
      const JointVector raw = stepper.dls_qdot(kWork, u);
      INFO("limit " << limit_deg << " deg/s, u = " << u.transpose());
      REQUIRE(r.status == StepStatus::scaled);
      CHECK(r.scale < 1.0);
      CHECK(r.scale > 0.0);
      // Never above the limit, and one joint exactly at it.
      CHECK(r.qdot.cwiseAbs().maxCoeff() <= p.max_joint_speed(0) * (1 + 1e-12));
      CHECK(r.qdot.cwiseAbs().maxCoeff() == Approx(p.max_joint_speed(0)).epsilon(1e-12));
      // One factor for all joints: q_dot is parallel to the unscaled q_dot ...
      CHECK((r.qdot - r.scale * raw).norm() < 1e-12 * raw.norm());
      CHECK(r.scale == Approx(p.max_joint_speed(0) / raw.cwiseAbs().maxCoeff()).epsilon(1e-12));
      // ... so the camera still moves along u: J q_dot = scale u.
      CHECK((arm.jacobian_cam(kWork) * r.qdot - r.scale * u).norm() < 1e-9);
    }
  }
}

TEST_CASE("robot stepper: position limits are never crossed", "[robot]") {
  const StepperParams p;
  const Stepper stepper(Ur5e(), p);
  const JointVector hi = p.q_max.array() - p.limit_margin;

  SECTION("driving the base joint into its limit stops it exactly at the margin") {
    JointVector q = kWork;
    q(0) = 2 * kPi - 0.1;
    bool hit = false;
    for (int k = 0; k < 500; ++k) {
      // The camera twist a pure +q1 motion produces.
      const StepResult r = stepper.step(q, stepper.model().jacobian_cam(q) * jv(1.0, 0, 0, 0, 0, 0), 0.002);
      REQUIRE(r.status != StepStatus::invalid);
      REQUIRE(r.q(0) <= hi(0));
      if (r.at_limit) {
        hit = true;
        CHECK(r.status == StepStatus::at_limit);
        CHECK(r.limited_joints == (1u << 0));
      } else {
        CHECK(r.qdot(0) == Approx(1.0).epsilon(1e-9));
      }
      q = r.q;
    }
    CHECK(hit);
    CHECK(q(0) == hi(0));  // parked on the bound, not past it
  }
  SECTION("random walks with large twists stay inside [q_min + margin, q_max - margin]") {
    CHECK(random_walks_at_limit(stepper, 17) > 0);  // the walks did reach limits
  }
  SECTION("inside the margin band only motion back inside is allowed") {
    JointVector q = kWork;
    q(0) = 2 * kPi - 0.01;  // q1 between hi and q_max
    const Twist out = stepper.model().jacobian_cam(q) * jv(0.5, 0, 0, 0, 0, 0);
    const StepResult r1 = stepper.step(q, out, 0.002);
    CHECK(r1.status == StepStatus::at_limit);
    CHECK(r1.qdot(0) == 0.0);
    CHECK(r1.q(0) == q(0));
    const StepResult r2 = stepper.step(q, -out, 0.002);
    CHECK(r2.qdot(0) < 0.0);
    CHECK(!r2.at_limit);
  }
}

TEST_CASE("robot stepper: non-finite input is rejected and the arm holds still", "[robot]") {
  const Stepper stepper;
  const Twist u = tw(0.01, 0, 0, 0, 0, 0);
  auto check_hold = [&](const StepResult& r, const JointVector& q) {
    CHECK(r.status == StepStatus::invalid);
    CHECK(r.invalid);
    CHECK(r.qdot == JointVector::Zero());
    for (int i = 0; i < 6; ++i) CHECK((r.q(i) == q(i) || (std::isnan(r.q(i)) && std::isnan(q(i)))));
    CHECK(std::string(r.reason).size() > 0);
  };
  check_hold(stepper.step(kWork, tw(kNaN, 0, 0, 0, 0, 0), 0.002), kWork);
  check_hold(stepper.step(kWork, tw(0, 0, 0, 0, std::numeric_limits<double>::infinity(), 0), 0.002), kWork);
  JointVector qbad = kWork;
  qbad(4) = kNaN;
  check_hold(stepper.step(qbad, u, 0.002), qbad);
  check_hold(stepper.step(kWork, u, kNaN), kWork);
  check_hold(stepper.step(kWork, u, 0.0), kWork);
  check_hold(stepper.step(kWork, u, -0.002), kWork);
  JointVector qout = kWork;
  qout(0) = 7.0;  // beyond +-2 pi
  check_hold(stepper.step(qout, u, 0.002), qout);
}

TEST_CASE("robot stepper: a stale v_c2 is dropped after the timeout", "[robot]") {
  const Twist v_c1 = tw(0.01, 0.0, 0.02, 0.0, 0.05, 0.0);
  const Twist v_c2 = tw(0.0, 0.03, 0.0, 0.1, 0.0, 0.0);
  SECTION("continue on v_c1") {
    const Stepper stepper;
    const double T = stepper.params().v_c2_timeout;
    const StepResult fresh = stepper.step(kWork, v_c1, v_c2, 0.5 * T, 0.002);
    CHECK(!fresh.v_c2_stale);
    CHECK((fresh.qdot - stepper.dls_qdot(kWork, v_c1 + v_c2)).norm() < 1e-15);  // eq. (1)
    const StepResult at = stepper.step(kWork, v_c1, v_c2, T, 0.002);
    CHECK(!at.v_c2_stale);
    const StepResult stale = stepper.step(kWork, v_c1, v_c2, T * 1.0001, 0.002);
    CHECK(stale.v_c2_stale);
    CHECK(!stale.stopped);
    CHECK((stale.qdot - stepper.dls_qdot(kWork, v_c1)).norm() < 1e-15);
    CHECK(stale.qdot.norm() > 0.0);
    // A stale v_c2 does not matter even when it is garbage; a NaN age counts as stale.
    const StepResult nan_age = stepper.step(kWork, v_c1, tw(kNaN, 0, 0, 0, 0, 0), kNaN, 0.002);
    CHECK(nan_age.v_c2_stale);
    CHECK(nan_age.status == StepStatus::ok);
    // A fresh non-finite v_c2 is rejected.
    CHECK(stepper.step(kWork, v_c1, tw(kNaN, 0, 0, 0, 0, 0), 0.0, 0.002).status == StepStatus::invalid);
  }
  SECTION("stop") {
    StepperParams p;
    p.stale_policy = unveil::StalePolicy::stop;
    p.v_c2_timeout = 0.1;
    const Stepper stepper(Ur5e(), p);
    const StepResult stale = stepper.step(kWork, v_c1, v_c2, 0.15, 0.002);
    CHECK(stale.v_c2_stale);
    CHECK(stale.stopped);
    CHECK(stale.qdot == JointVector::Zero());
    CHECK(stale.q == kWork);
    const StepResult fresh = stepper.step(kWork, v_c1, v_c2, 0.05, 0.002);
    CHECK(!fresh.stopped);
    CHECK(fresh.qdot.norm() > 0.0);
  }
}

TEST_CASE("robot stepper: limit_resolve solves the other joints again for a joint stopped at its limit", "[robot]") {
  StepperParams p;
  p.limit_resolve = true;
  const StepperParams off;  // the same limits, without the second solve
  JointVector q = kWork;
  const double hi3 = p.q_max(3) - p.limit_margin;
  q(3) = hi3;  // wrist 1 parked on its upper bound
  const Stepper on(Ur5e(), p), plain(Ur5e(), off);
  const unveil::Jacobian6 J = on.model().jacobian_cam(q);
  // A twist whose exact joint motion presses wrist 1 into the bound.
  const Twist u = J * jv(0.10, -0.05, 0.08, 0.30, 0.04, -0.06);
  const double dt = 0.002;

  SECTION("the free joints are the weighted least-squares solution for u") {
    StepperParams fast = unlimited_speed();  // the solve itself, before the speed scaling
    fast.limit_resolve = true;
    for (double weight : {0.1, 0.0, 1.0}) {
      INFO("roll weight " << weight);
      fast.limit_resolve_roll_weight = weight;
      const StepResult r = Stepper(Ur5e(), fast).step(q, u, dt);
      REQUIRE(r.status == StepStatus::at_limit);
      CHECK(r.limited_joints == (1u << 3));
      CHECK(r.qdot(3) == 0.0);
      CHECK(r.q(3) == hi3);
      // Oracle: the 6 x 5 weighted problem solved by SVD (kWork is far from a singularity, so the
      // stepper's damping is the 1e-9 floor alone).
      Twist w = Twist::Ones();
      w.head<3>().setConstant(1.0 / fast.limit_resolve_length);  // 0.1 m: a translation weighs 10 times
      w(5) = weight;
      Eigen::Matrix<double, 6, 5> A;
      for (int k = 0, i = 0; i < 6; ++i)
        if (i != 3) A.col(k++) = w.asDiagonal() * J.col(i);
      const Eigen::Matrix<double, 5, 1> x =
          A.jacobiSvd(Eigen::ComputeFullU | Eigen::ComputeFullV).solve(Twist(w.asDiagonal() * u));
      for (int k = 0, i = 0; i < 6; ++i)
        if (i != 3) CHECK(r.qdot(i) == Approx(x(k++)).margin(1e-6));
      if (weight == 0.0) {  // five joints for the five components other than the roll: all given
        const Twist got = J * r.qdot;
        for (int c = 0; c < 5; ++c) CHECK(got(c) == Approx(u(c)).margin(1e-6));
      }
    }
  }
  SECTION("the camera's translation and pointing come closer to u than without it") {
    const Twist got_on = J * on.step(q, u, dt).qdot, got_off = J * plain.step(q, u, dt).qdot;
    // The error in the camera's translation (per limit_resolve_length) and pointing, the roll left out.
    Eigen::Matrix<double, 5, 1> w5 = Eigen::Matrix<double, 5, 1>::Ones();
    w5.head<3>().setConstant(1.0 / p.limit_resolve_length);
    const double err_on = w5.cwiseProduct((got_on - u).head<5>()).norm();
    const double err_off = w5.cwiseProduct((got_off - u).head<5>()).norm();
    CHECK(err_on < 0.5 * err_off);
    CHECK((got_on - u).head<3>().norm() < (got_off - u).head<3>().norm());
    // Off, the other joints keep the velocities of the unconstrained solve.
    const StepResult r_off = plain.step(q, u, dt);
    const JointVector full = plain.dls_qdot(q, u);
    for (int i = 0; i < 6; ++i)
      if (i != 3) CHECK(r_off.qdot(i) == Approx(full(i)).margin(1e-12));
  }
  SECTION("random walks with large twists stay inside the bounds and the speed limits") {
    CHECK(random_walks_at_limit(Stepper(Ur5e(), p), 23) > 0);
  }
  SECTION("the roll weight is validated") {
    p.limit_resolve_roll_weight = 1.5;
    CHECK_THAT(p.validate(), Catch::Contains("limit_resolve_roll_weight") && Catch::Contains("1.5"));
    p.limit_resolve_roll_weight = kNaN;
    CHECK_THAT(p.validate(), Catch::Contains("limit_resolve_roll_weight"));
    p.limit_resolve_roll_weight = 0.1;
    p.limit_resolve_length = 0.0;
    CHECK_THAT(p.validate(), Catch::Contains("limit_resolve_length"));
  }
}
