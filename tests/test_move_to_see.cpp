// The 3D Move To See rule (control/move_to_see.hpp) against a least-squares plane fit, and on the
// vine renderer: a canned arrangement where one side of the camera sees the stalk past a cane.
#include <catch2/catch.hpp>
#include <Eigen/Dense>
#include <random>

#include "unveil/control/move_to_see.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/sim/vine_loop.hpp"

using namespace unveil;
using namespace unveil::sim;

TEST_CASE("move-to-see: the direction is the least-squares gradient of the counts on the 3x3 grid", "[mts]") {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> count(0, 40);
  const Eigen::Vector3d ex = Eigen::Vector3d(1, 2, 0.5).normalized();
  const Eigen::Vector3d ey = ex.unitOrthogonal();
  for (int trial = 0; trial < 200; ++trial) {
    std::array<std::size_t, 9> c{};
    for (auto& v : c) v = static_cast<std::size_t>(count(rng));
    // Oracle: fit J = c0 + gx a + gy b to the nine samples by least squares (spacing 1).
    Eigen::Matrix<double, 9, 3> A;
    Eigen::Matrix<double, 9, 1> J;
    bool better = false;
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b) {
        const std::size_t k = mts_index(a, b);
        A.row(static_cast<Eigen::Index>(k)) << 1.0, a, b;
        J(static_cast<Eigen::Index>(k)) = static_cast<double>(c[k]);
        better = better || c[k] > c[mts_index(0, 0)];
      }
    const Eigen::Vector3d fit = A.colPivHouseholderQr().solve(J);
    const Eigen::Vector3d d = move_to_see_direction(c, ex, ey, 0.02);
    if (!better) {
      CHECK(d.norm() == 0.0);  // a local maximum: no motion
      continue;
    }
    REQUIRE(d.norm() == Approx(1.0));
    const Eigen::Vector3d g = fit(1) * ex + fit(2) * ey;
    if (g.norm() > 1e-9) CHECK((d - g.normalized()).norm() < 1e-9);
  }
  // Differences that cancel: the best neighbour's direction.
  std::array<std::size_t, 9> sym{};
  sym[mts_index(0, 0)] = 5;
  sym[mts_index(1, 1)] = 9;
  sym[mts_index(-1, -1)] = 9;
  const Eigen::Vector3d d = move_to_see_direction(sym, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.02);
  CHECK((d - Eigen::Vector3d(-1, -1, 0).normalized()).norm() < 1e-12);
}

namespace {
// A stalk 0.35 m in front of the camera and a cane between them, 0.1 m from the camera, covering
// the stalk from the camera's view and ending `edge` m to its +x side (sign flips the side).
VineScene cane_in_front(double sign) {
  VineScene s = default_scene();  // its colours: a red stalk, brown canes
  const Rgb cane_colour = s.canes.at(0).color;
  s.stalk.p0_world = Eigen::Vector3d(0, 0, 1.25);
  s.stalk.p1_world = Eigen::Vector3d(0, 0, 1.15);
  s.stalk.radius = 0.003;
  s.cluster.top_world = Eigen::Vector3d(0, 0.3, 2.5);  // far out of view
  s.cluster.berries = 5;
  s.leaves.clear();
  s.wires.clear();
  s.canes.clear();
  Rod cane;
  cane.radius = 0.024;
  cane.color = cane_colour;
  cane.p0_world = Eigen::Vector3d(sign * -0.02, -0.25, 1.4);
  cane.p1_world = Eigen::Vector3d(sign * -0.02, -0.25, 1.0);
  s.canes.push_back(cane);
  s.wind.amplitude = 0.0;
  return s;
}
}  // namespace

TEST_CASE("move-to-see: on a canned arrangement the gradient points toward the view past the cane", "[mts][vine]") {
  for (double sign : {1.0, -1.0}) {
    const VineScene scene = cane_in_front(sign);
    REQUIRE(scene.validate().empty());
    RenderParams rp;
    rp.noise_c = 0.0;
    VirtualRealSense cam(scene, rp);
    const Eigen::Isometry3d T = look_at(Eigen::Vector3d(0, -0.35, 1.2), Eigen::Vector3d(0, 0, 1.2));
    const GroundTruth truth = cam.render(T).truth;
    const MoveToSeeView v = vine_move_to_see(cam, T, 0.012, 5, 0.5);
    INFO("stalk pixels " << truth.stalk_pixels_visible << " of " << truth.stalk_pixels_unoccluded);
    INFO("sign " << sign << ": counts centre " << v.counts[mts_index(0, 0)] << ", +x " << v.counts[mts_index(1, 0)]
                 << ", -x " << v.counts[mts_index(-1, 0)]);
    // The cane hides the stalk from the centre; the column of cameras on the cane's open side sees it.
    const std::size_t open = v.counts[mts_index(sign > 0 ? 1 : -1, 0)];
    const std::size_t shut = v.counts[mts_index(sign > 0 ? -1 : 1, 0)];
    CHECK(open > v.counts[mts_index(0, 0)]);
    CHECK(shut <= v.counts[mts_index(0, 0)]);
    // The camera x axis is world +x here (look_at keeps the image down along world -z).
    REQUIRE((T.linear().col(0) - Eigen::Vector3d::UnitX()).norm() < 1e-9);
    CHECK(sign * v.direction.x() > 0.9);
    // The centre's own count, given, gives the same step.
    const MoveToSeeView w = vine_move_to_see(cam, T, 0.012, 5, 0.5, static_cast<long>(v.counts[mts_index(0, 0)]));
    CHECK((w.direction - v.direction).norm() == 0.0);
  }
}

TEST_CASE("move-to-see: the vine loop's controller name round-trips", "[mts][vine]") {
  CHECK(parse_vine_controller("move-to-see") == VineController::move_to_see);
  CHECK(std::string(to_string(VineController::move_to_see)) == "move-to-see");
  VineLoopConfig cfg;
  cfg.mts_spacing = 0.0;
  CHECK(cfg.validate().find("mts_spacing") != std::string::npos);
}
