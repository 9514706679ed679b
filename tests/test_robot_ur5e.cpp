// UR5e model: FK against poses worked out by hand from the DH table, the camera Jacobian
// against central finite differences of FK, and |det J| against the closed-form UR determinant.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "unveil/robot/ur5e.hpp"

using unveil::JointVector;
using unveil::Ur5e;

namespace {

JointVector jv(double a, double b, double c, double d, double e, double f) {
  return (JointVector() << a, b, c, d, e, f).finished();
}

Eigen::Matrix4d pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 1>() = p;
  return m;
}

// Rotation vector of R (log map), for the finite differences.
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

JointVector random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-kPi, kPi);
  JointVector q;
  for (int i = 0; i < 6; ++i) q(i) = u(rng);
  return q;
}

// Numerical body Jacobian of T_base_cam: column i = (T(q - h e_i)^-1 T(q + h e_i)) / 2h, read as
// [R'(p+ - p-); log(R-' R+)] / 2h, which is the body twist to second order.
unveil::Jacobian6 numeric_body_jacobian(const Ur5e& arm, const JointVector& q, double h) {
  unveil::Jacobian6 J;
  const Eigen::Matrix3d R = arm.fk_cam(q).linear();
  for (int i = 0; i < 6; ++i) {
    JointVector qp = q, qm = q;
    qp(i) += h;
    qm(i) -= h;
    const Eigen::Isometry3d Tp = arm.fk_cam(qp), Tm = arm.fk_cam(qm);
    J.block<3, 1>(0, i) = R.transpose() * (Tp.translation() - Tm.translation()) / (2 * h);
    J.block<3, 1>(3, i) = R.transpose() * (Tm.linear() * log_so3(Tm.linear().transpose() * Tp.linear())) / (2 * h);
  }
  return J;
}
}  // namespace

TEST_CASE("robot ur5e: flange FK at q = 0 matches the DH table worked by hand", "[robot]") {
  // q = 0: frame 1 at (0,0,d1) with x1 = x0, z1 = -y0 (alpha1 = pi/2); frames 2, 3 slide along x1
  // by a2 and a3; frame 4 moves d4 along z3 = -y0 and flips (alpha4 = pi/2): z4 = -z0; frame 5
  // moves d5 along z4 (down), alpha5 = -pi/2 gives z5 = -y0; frame 6 moves d6 along z5.
  // p = (a2 + a3, -(d4 + d6), d1 - d5) = (-0.8172, -0.2329, 0.0628); R = Rx(pi/2).
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Matrix4d expect = pose(R, Eigen::Vector3d(-0.8172, -0.2329, 0.0628));
  const Ur5e arm(Eigen::Isometry3d::Identity());
  CHECK(arm.fk_flange(JointVector::Zero()).matrix().isApprox(expect, 1e-12));
  // With the identity mount the camera frame is the flange frame.
  CHECK(arm.fk_cam(JointVector::Zero()).matrix().isApprox(expect, 1e-12));
}

TEST_CASE("robot ur5e: flange FK at other configurations worked by hand", "[robot]") {
  const Ur5e arm(Eigen::Isometry3d::Identity());
  SECTION("q1 = pi/2 turns the q = 0 pose about the base z axis") {
    // Rz(90) (x, y, z) = (-y, x, z); R = Rz(90) Rx(90).
    Eigen::Matrix3d R;
    R << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    const Eigen::Matrix4d expect = pose(R, Eigen::Vector3d(0.2329, -0.8172, 0.0628));
    CHECK(arm.fk_flange(jv(kPi / 2, 0, 0, 0, 0, 0)).matrix().isApprox(expect, 1e-12));
  }
  SECTION("q2 = -pi/2: upper arm and forearm straight up") {
    // x2 = x3 = -z0 so a2, a3 add height: elbow frames at z = d1 - a2 - a3 = 0.9797. z3 = -y0,
    // so d4 goes along -y0; z4 = -x0, so d5 goes along -x0; z5 = -y0, so d6 along -y0.
    // p = (-d5, -(d4 + d6), 0.9797); columns x6 = -z0, y6 = x0, z6 = -y0.
    Eigen::Matrix3d R;
    R << 0, 1, 0, 0, 0, -1, -1, 0, 0;
    const Eigen::Matrix4d expect = pose(R, Eigen::Vector3d(-0.0997, -0.2329, 0.9797));
    CHECK(arm.fk_flange(jv(0, -kPi / 2, 0, 0, 0, 0)).matrix().isApprox(expect, 1e-12));
  }
  SECTION("q = (0, -pi/2, 0, -pi/2, 0, 0): the upright pose with the wrist up") {
    // As above up to frame 3; q4 = -pi/2 makes z4 = +z0, so d5 adds height; z5 = z6 = -y0.
    // p = (0, -(d4 + d6), 0.9797 + d5); columns x6 = -x0, y6 = -z0, z6 = -y0.
    Eigen::Matrix3d R;
    R << -1, 0, 0, 0, 0, -1, 0, -1, 0;
    const Eigen::Matrix4d expect = pose(R, Eigen::Vector3d(0.0, -0.2329, 1.0794));
    CHECK(arm.fk_flange(jv(0, -kPi / 2, 0, -kPi / 2, 0, 0)).matrix().isApprox(expect, 1e-12));
  }
  SECTION("q6 spins the flange about its own z axis and leaves its origin in place") {
    const Eigen::Isometry3d T0 = arm.fk_flange(jv(0.3, -1.0, 1.2, -0.5, 0.7, 0.0));
    const Eigen::Isometry3d T1 = arm.fk_flange(jv(0.3, -1.0, 1.2, -0.5, 0.7, 1.1));
    CHECK((T0.translation() - T1.translation()).norm() < 1e-12);
    const Eigen::Matrix3d rel = T0.linear().transpose() * T1.linear();
    CHECK(rel.isApprox(Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix(), 1e-12));
  }
}

TEST_CASE("robot ur5e: the camera sits on the mount transform", "[robot]") {
  SECTION("default D435 mount at q = 0: 6.5 cm along flange -y, 3 cm along flange z") {
    // At q = 0 the flange axes are x = x0, y = z0, z = -y0 (see above), so the camera is at
    // (-0.8172, -0.2329 - 0.03, 0.0628 - 0.065) with the flange's orientation.
    const Ur5e arm;
    const Eigen::Isometry3d T = arm.fk_cam(JointVector::Zero());
    CHECK((T.translation() - Eigen::Vector3d(-0.8172, -0.2629, -0.0022)).norm() < 1e-12);
    CHECK(T.linear().isApprox(arm.fk_flange(JointVector::Zero()).linear(), 1e-12));
  }
  SECTION("a rotation vector mount") {
    const Eigen::Isometry3d M = unveil::mount_from_xyz_rotvec(0.01, 0.02, 0.03, 0, 0, kPi / 2);
    Eigen::Matrix3d Rz;
    Rz << 0, -1, 0, 1, 0, 0, 0, 0, 1;
    CHECK(M.linear().isApprox(Rz, 1e-12));
    CHECK((M.translation() - Eigen::Vector3d(0.01, 0.02, 0.03)).norm() == 0.0);
    const Ur5e arm(M);
    const JointVector q = jv(0.2, -1.3, 1.1, -0.4, 1.2, 0.3);
    CHECK((arm.fk_cam(q) * Eigen::Vector3d::Zero() - arm.fk_flange(q) * Eigen::Vector3d(0.01, 0.02, 0.03)).norm() <
          1e-12);
  }
}

TEST_CASE("robot ur5e: camera body Jacobian matches central finite differences of FK", "[robot]") {
  std::mt19937 rng(20240605);
  std::uniform_real_distribution<double> um(-0.3, 0.3);
  for (int trial = 0; trial < 30; ++trial) {
    // Half the trials with the default mount, half with a random mount (offset and rotation).
    const Ur5e arm = trial % 2 == 0 ? Ur5e()
                                    : Ur5e(unveil::mount_from_xyz_rotvec(um(rng), um(rng), um(rng), 5 * um(rng),
                                                                         5 * um(rng), 5 * um(rng)));
    const JointVector q = random_q(rng);
    const unveil::Jacobian6 J = arm.jacobian_cam(q);
    const unveil::Jacobian6 Jn = numeric_body_jacobian(arm, q, 1e-6);
    INFO("trial " << trial << " q = " << q.transpose());
    CHECK((J - Jn).cwiseAbs().maxCoeff() < 1e-7);
    // The spatial Jacobian is the same map expressed in the base frame.
    const Eigen::Matrix3d R = arm.fk_cam(q).linear();
    const unveil::Jacobian6 Jb = arm.jacobian_base(q);
    CHECK((R * J.topRows<3>() - Jb.topRows<3>()).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((R * J.bottomRows<3>() - Jb.bottomRows<3>()).cwiseAbs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("robot ur5e: |det J| equals the closed form s3 s5 a2 a3 (a2 c2 + a3 c23 + d5 s234)", "[robot]") {
  // The UR determinant (e.g. Hawkins, "Analytic inverse kinematics for the Universal Robots
  // UR-5/UR-10 arms", 2013): singular at the elbow (s3 = 0), wrist (s5 = 0) and shoulder
  // (a2 c2 + a3 c23 + d5 s234 = 0). The reference point and the frame change leave |det| alone.
  const double a2 = -0.425, a3 = -0.3922, d5 = 0.0997;
  std::mt19937 rng(7);
  const Ur5e arm;
  for (int trial = 0; trial < 30; ++trial) {
    const JointVector q = random_q(rng);
    const double expect = std::abs(std::sin(q(2)) * std::sin(q(4)) * a2 * a3 *
                                   (a2 * std::cos(q(1)) + a3 * std::cos(q(1) + q(2)) + d5 * std::sin(q(1) + q(2) + q(3))));
    INFO("q = " << q.transpose());
    CHECK(std::abs(arm.jacobian_cam(q).determinant()) == Approx(expect).margin(1e-12));
  }
}
