// The free-flying camera against closed forms (lib/include/unveil/render/free_camera.hpp).
#include <catch2/catch.hpp>

#include "unveil/render/free_camera.hpp"

using namespace unveil;

TEST_CASE("sim: free camera rotation under a constant twist matches the closed form", "[sim]") {
  Pose T0;
  T0.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T0.p = Eigen::Vector3d(0.1, -0.2, 0.3);
  const Eigen::Vector3d w(0.3, -1.2, 2.5);
  Twist xi;
  xi << 0, 0, 0, w;
  FreeCamera cam(T0);
  const double dt = 1e-3;
  for (int k = 0; k < 1500; ++k) cam.step(xi, dt);
  const double t = 1.5;
  // R(t) = R0 exp(S(w) t): body angular velocity, rotation about the fixed body axis w / |w|.
  const Eigen::Matrix3d R_exact = T0.R * Eigen::AngleAxisd(w.norm() * t, w.normalized()).toRotationMatrix();
  REQUIRE((cam.pose().R - R_exact).norm() < 1e-12);
  REQUIRE((cam.pose().p - T0.p).norm() < 1e-15);  // no linear velocity: the camera stays put
  REQUIRE((cam.pose().R.transpose() * cam.pose().R - Eigen::Matrix3d::Identity()).norm() < 1e-14);
}

TEST_CASE("sim: free camera screw motions match the closed form", "[sim]") {
  // v along body x, w along body z: a circle of radius v / w in the body x-y plane.
  const double v = 0.8, w = 2.0;
  Twist xi;
  xi << v, 0, 0, 0, 0, w;
  FreeCamera cam;  // identity
  for (int k = 0; k < 700; ++k) cam.step(xi, 1e-3);
  const double t = 0.7;
  const Eigen::Vector3d p_exact(v / w * std::sin(w * t), v / w * (1 - std::cos(w * t)), 0.0);
  REQUIRE((cam.pose().p - p_exact).norm() < 1e-12);
  // v along w: a helix advancing v t along the axis.
  Twist helix;
  helix << 0, 0, 0.5, 0, 0, 3.0;
  FreeCamera h;
  h.step(helix, 2.0);
  REQUIRE((h.pose().p - Eigen::Vector3d(0, 0, 1.0)).norm() < 1e-14);
  // A held twist gives the same pose in one step as in many (the step is exact, not first order).
  Twist g;
  g << 0.3, -0.1, 0.2, 0.9, -0.4, 1.3;
  FreeCamera one, many;
  one.step(g, 0.5);
  for (int k = 0; k < 500; ++k) many.step(g, 1e-3);
  REQUIRE((one.pose().p - many.pose().p).norm() < 1e-12);
  REQUIRE((one.pose().R - many.pose().R).norm() < 1e-12);
  // Small rotations use the series: continuous across the switch at |w dt| = 1e-4.
  const Pose a = se3_exp((Twist() << 1, 0, 0, 0, 0, 0.99999e-4).finished());
  const Pose b = se3_exp((Twist() << 1, 0, 0, 0, 0, 1.00001e-4).finished());
  REQUIRE((a.p - b.p).norm() < 2e-9);  // the inputs differ by 2e-9 rad
  REQUIRE((a.R - b.R).norm() < 1e-8);
}
