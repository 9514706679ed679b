// The `paper` preset of Section V and the visibility model (lib/include/unveil/render/paper_scene.hpp).
#include <catch2/catch.hpp>

#include "unveil/render/paper_scene.hpp"

using namespace unveil;

TEST_CASE("sim: paper preset scenes are what Section V describes", "[sim]") {
  const PaperPreset preset;
  REQUIRE(preset.validate().empty());
  Eigen::Matrix3d R0;
  R0 << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  for (std::uint64_t i = 0; i < 300; ++i) {
    const Scene s = generate_paper_scene(preset, 7, i);
    REQUIRE(s.index == i);
    REQUIRE(s.p_world_obstacles.size() == 5);
    for (const auto& o : s.p_world_obstacles) {  // uniform in the 0.5 m cube centred at [1.8 0 0.6]
      REQUIRE(o.x() >= 1.55); REQUIRE(o.x() <= 2.05);
      REQUIRE(o.y() >= -0.25); REQUIRE(o.y() <= 0.25);
      REQUIRE(o.z() >= 0.35); REQUIRE(o.z() <= 0.85);
    }
    REQUIRE(s.p_world_ooi.size() == 100);
    REQUIRE((s.p_world_ooi.front() - Eigen::Vector3d(3, -0.1, 0.6)).norm() < 1e-15);
    REQUIRE((s.p_world_ooi.back() - Eigen::Vector3d(3, 0.1, 1.4)).norm() < 1e-15);
    REQUIRE((s.p_world_roi - Eigen::Vector3d(3, 0, 1)).norm() < 1e-15);
    REQUIRE(s.roi_radius == 3.262);
    REQUIRE((s.T_world_cam0.R - R0).norm() == 0.0);
    REQUIRE(s.T_world_cam0.p.norm() == 0.0);
    // the camera starts inside the ROI: |p_r - p_c| = sqrt(10) = 3.1623 < 3.262
    REQUIRE((s.p_world_roi - s.T_world_cam0.p).norm() < s.roi_radius);
  }
  // The obstacles fill the cube (not a corner of it): the sample means are near its centre.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::uint64_t i = 0; i < 2000; ++i)
    for (const auto& o : generate_paper_scene(preset, 7, i).p_world_obstacles) mean += o / 10000.0;
  REQUIRE((mean - Eigen::Vector3d(1.8, 0.0, 0.6)).norm() < 0.01);
}

TEST_CASE("sim: a scene depends only on (seed, index)", "[sim]") {
  const PaperPreset preset;
  const Scene a = generate_paper_scene(preset, 3, 42), b = generate_paper_scene(preset, 3, 42);
  const Scene c = generate_paper_scene(preset, 3, 43), d = generate_paper_scene(preset, 4, 42);
  for (int j = 0; j < 5; ++j) {
    REQUIRE(a.p_world_obstacles[j] == b.p_world_obstacles[j]);
    REQUIRE(a.p_world_obstacles[j] != c.p_world_obstacles[j]);
    REQUIRE(a.p_world_obstacles[j] != d.p_world_obstacles[j]);
  }
  REQUIRE(scene_seed(3, 42) != scene_seed(42, 3));
}

namespace {
Scene one_sphere_scene(const Eigen::Vector3d& centre) {
  Scene s;
  s.p_world_obstacles = {centre};
  s.visibility_radius = 0.1;
  s.tan_half_fov_x = std::tan(34.5 * M_PI / 180);
  s.tan_half_fov_y = std::tan(21.0 * M_PI / 180);
  return s;  // T_world_cam0 = identity: the camera looks along world +z
}
}  // namespace

TEST_CASE("sim: visibility of a point behind and beside a sphere", "[sim]") {
  const Pose cam;  // identity
  const Eigen::Vector3d p(0, 0, 3);
  REQUIRE_FALSE(point_visible(cam, p, one_sphere_scene({0, 0, 1.5})));       // right behind it
  REQUIRE_FALSE(point_visible(cam, p, one_sphere_scene({0.099, 0, 1.5})));   // ray grazes inside
  REQUIRE(point_visible(cam, p, one_sphere_scene({0.101, 0, 1.5})));         // ray passes just outside
  REQUIRE(point_visible(cam, p, one_sphere_scene({0.3, 0.2, 1.5})));         // well beside it
  REQUIRE(point_visible(cam, p, one_sphere_scene({0, 0, 3.5})));             // sphere behind the point
  REQUIRE(point_visible(cam, p, one_sphere_scene({0, 0, -0.5})));            // sphere behind the camera
  REQUIRE_FALSE(point_visible(cam, p, one_sphere_scene({0, 0, 3.05})));      // the point inside the sphere
  // The field of view: 69 x 42 deg, camera x horizontal, y vertical.
  const Scene empty = one_sphere_scene({10, 10, -10});
  REQUIRE(point_visible(cam, {std::tan(34.0 * M_PI / 180), 0, 1}, empty));
  REQUIRE_FALSE(point_visible(cam, {std::tan(35.0 * M_PI / 180), 0, 1}, empty));
  REQUIRE(point_visible(cam, {0, std::tan(20.5 * M_PI / 180), 1}, empty));
  REQUIRE_FALSE(point_visible(cam, {0, std::tan(21.5 * M_PI / 180), 1}, empty));
  REQUIRE_FALSE(point_visible(cam, {0, 0, -1}, empty));  // behind the camera
  // Moving the camera sideways unveils the point hidden by the centred sphere.
  Pose moved;
  moved.p = Eigen::Vector3d(0.5, 0, 0);
  REQUIRE(point_visible(moved, p, one_sphere_scene({0, 0, 1.5})));
}

TEST_CASE("sim: initial visibility of the paper preset and its calibration", "[sim]") {
  PaperPreset preset;
  double sum = 0.0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    const Scene s = generate_paper_scene(preset, 1, i);
    sum += visible_fraction(s.T_world_cam0, s);
  }
  const double mean = sum / 2000;  // the calibrated radius gives the paper's 48.09 % (+- 3 %)
  REQUIRE(mean > 0.45);
  REQUIRE(mean < 0.51);
  // With no obstacles only the FOV limits it: the top of the OOI (z > 3 tan 21 deg) is out of view.
  preset.obstacles = 0;
  const Scene s = generate_paper_scene(preset, 1, 0);
  REQUIRE(visible_fraction(s.T_world_cam0, s) == Approx(0.69).margin(0.011));
  // Bisection finds the radius for a target (a small, quick run).
  PaperPreset p2;
  const Calibration c = calibrate_visibility_radius(p2, 1, 300, 0.4);
  REQUIRE(c.initial_visible_mean == Approx(0.4).margin(0.01));
  REQUIRE(c.visibility_radius > p2.visibility_radius);  // hiding more needs bigger spheres
}
