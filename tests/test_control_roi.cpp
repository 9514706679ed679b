// v_c1, eq. (2)-(4), and Proposition 1.
#include <catch2/catch.hpp>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "oracle.hpp"
#include "unveil/control/roi.hpp"

using unveil::ControlParams;
using unveil::Twist;

TEST_CASE("v_c1 of eq. (3) for a ROI centre worked out by hand", "[control][roi]") {
  ControlParams p;  // k_p = k_o = 5, r = 0.4
  // p_r = (0.3, 0, 0.4): |p_r|^2 = 0.25, f = 0.25 - 0.16 = 0.09; theta = atan(0.3/0.4); k = +y.
  const Twist v = unveil::roi_velocity(Eigen::Vector3d(0.3, 0.0, 0.4), p);
  CHECK(v(0) == Approx(5 * 0.09 * 0.3).epsilon(1e-14));
  CHECK(v(1) == 0.0);
  CHECK(v(2) == Approx(5 * 0.09 * 0.4).epsilon(1e-14));
  CHECK(v(3) == 0.0);
  CHECK(v(4) == Approx(5 * 0.6435011087932844).epsilon(1e-14));
  CHECK(v(5) == 0.0);
  const auto t = unveil::roi_terms(Eigen::Vector3d(0.3, 0.0, 0.4), 0.4);
  CHECK(t.f == Approx(0.09).epsilon(1e-14));
  CHECK(t.theta == Approx(std::acos(0.8)).epsilon(1e-14));
}

TEST_CASE("v_c1 translation is zero inside the ROI, rotation zero when centred", "[control][roi]") {
  ControlParams p;
  const Twist inside = unveil::roi_velocity(Eigen::Vector3d(0.1, -0.1, 0.2), p);
  CHECK(inside.head<3>().isZero(0));
  CHECK(inside.tail<3>().norm() > 0);
  const Twist centred = unveil::roi_velocity(Eigen::Vector3d(0.0, 0.0, 2.0), p);
  CHECK(centred.tail<3>().isZero(0));
  CHECK(centred(2) == Approx(5 * (4.0 - 0.16) * 2.0));
}

TEST_CASE("v_c1 agrees with the matrix-form oracle on random ROI centres", "[control][roi]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0), g(0.1, 20.0), rr(0.05, 2.0);
  for (int trial = 0; trial < 2000; ++trial) {
    ControlParams p;
    p.k_p = g(rng);
    p.k_o = g(rng);
    p.roi_radius = rr(rng);
    const Eigen::Vector3d p_r(u(rng), u(rng), u(rng));
    const Twist a = unveil::roi_velocity(p_r, p), b = oracle::v_c1(p_r, p);
    CHECK((a - b).norm() <= 1e-12 * std::max(1.0, b.norm()));
  }
}

TEST_CASE("v_c1 is defined and finite for degenerate ROI centres", "[control][roi][degenerate]") {
  ControlParams p;
  const Twist at_origin = unveil::roi_velocity(Eigen::Vector3d::Zero(), p);
  CHECK(at_origin.isZero(0));  // camera at the centre: inside the ROI and nothing to centre on
  const Twist ahead = unveil::roi_velocity(Eigen::Vector3d(0, 0, 0.2), p);
  CHECK(ahead.isZero(0));
  const Twist behind = unveil::roi_velocity(Eigen::Vector3d(0, 0, -1.0), p);
  REQUIRE(behind.allFinite());
  CHECK(behind.tail<3>().norm() == Approx(5 * M_PI));  // theta = pi about the documented x axis
  CHECK(behind(3) == Approx(5 * M_PI));
  const Twist nan = unveil::roi_velocity(Eigen::Vector3d(NAN, 0, 1), p);
  CHECK(nan.isZero(0));
  const Twist tiny = unveil::roi_velocity(Eigen::Vector3d(1e-300, 0, 1e-300), p);
  CHECK(tiny.allFinite());
  CHECK(tiny(4) == Approx(5 * M_PI / 4));
}

namespace {
// The world-frame quantities of the appendix for a camera at (p_c, R_c) and ROI centre p_r.
double lyapunov_w(const Eigen::Vector3d& p_r_world, const Eigen::Vector3d& p_c, const Eigen::Matrix3d& R_c, double r) {
  const Eigen::Vector3d e = p_r_world - p_c;
  const double f = e.squaredNorm() - r * r;
  const double theta = std::acos(std::clamp((R_c.col(2)).dot(e) / e.norm(), -1.0, 1.0));
  return 0.25 * std::pow(std::max(0.0, f), 2) + 0.5 * theta * theta;  // eq. (20)
}
}  // namespace

TEST_CASE("Proposition 1: u_c = v_c1 converges to f <= 0 and theta -> 0, W never increases", "[control][roi][prop1]") {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0), dist(0.5, 2.0);
  ControlParams p;
  const double dt = 1e-3;
  for (int start = 0; start < 40; ++start) {
    const Eigen::Vector3d p_r_world(0.5, -0.2, 1.0);
    // camera somewhere 0.5-2 m from the centre, orientation random but with theta < 170 deg
    Eigen::Vector3d dir(u(rng), u(rng), u(rng));
    dir.normalize();
    Eigen::Vector3d p_c = p_r_world + dist(rng) * dir;
    Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
    Eigen::Matrix3d R_c = q.normalized().toRotationMatrix();
    double W = lyapunov_w(p_r_world, p_c, R_c, p.roi_radius);
    bool monotone = true;
    for (int step = 0; step < 10000; ++step) {  // 10 s
      const Eigen::Vector3d p_r_cam = R_c.transpose() * (p_r_world - p_c);
      const Twist v = unveil::roi_velocity(p_r_cam, p);
      // free-flying camera: body twist, exact rotation over the step
      p_c += R_c * v.head<3>() * dt;
      const Eigen::Vector3d w = v.tail<3>() * dt;
      if (w.norm() > 0) R_c = R_c * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
      const double W_next = lyapunov_w(p_r_world, p_c, R_c, p.roi_radius);
      if (W_next > W + 1e-12) monotone = false;
      W = W_next;
    }
    const Eigen::Vector3d e = p_r_world - p_c;
    CHECK(monotone);
    CHECK(e.squaredNorm() - p.roi_radius * p.roi_radius <= 1e-5);
    CHECK(std::acos(std::min(1.0, R_c.col(2).dot(e) / e.norm())) < 1e-6);
  }
}
