// The virtual RealSense: projection, stalk pixels, occlusion ground truth, noise, determinism, wind.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

using namespace unveil::sim;

namespace {

// Just the stalk: a vertical 8 mm x 60 mm cylinder centred on the world origin.
VineScene stalk_only() {
  VineScene s;
  s.stalk.p0_world = Eigen::Vector3d(0, 0, 0.03);
  s.stalk.p1_world = Eigen::Vector3d(0, 0, -0.03);
  s.stalk.radius = 0.004;
  s.cluster.berries = 0;
  s.cluster.top_world = s.stalk.p1_world;
  s.wind.amplitude = 0;
  s.approach_start.eye_world = Eigen::Vector3d(0, -0.5, 0);
  return s;
}

// A flat elliptic leaf (no lobes, no stem) in the plane y = y_world, facing -y, its top edge at
// z_top, centred on x = 0.
Leaf flat_leaf(double y_world, double z_top, double length, double width) {
  Leaf l;
  l.base_world = Eigen::Vector3d(0, y_world, z_top + 0.05);
  l.stem_world = Eigen::Vector3d(0, 0, -0.05);
  l.axis_world = Eigen::Vector3d(0, 0, -1);
  l.normal_world = Eigen::Vector3d(0, -1, 0);
  l.length = length;
  l.width = width;
  l.curvature = 0;
  l.lobe = 0;
  l.stem_radius = 0;
  return l;
}

RenderParams exact() {
  RenderParams rp;
  rp.noise_c = 0;
  rp.intrinsics.depth_unit = 0;
  return rp;
}

// Front view: camera 0.5 m in front (-y) of the stalk, looking +y; image x = world x, y = world -z.
Eigen::Isometry3d front(double x = 0.0) {
  return look_at(Eigen::Vector3d(x, -0.5, 0), Eigen::Vector3d(x, 0, 0));
}

bool same_point(const unveil::Point& a, const unveil::Point& b) {
  return std::memcmp(&a.x, &b.x, 3 * sizeof(float)) == 0 && a.rgba == b.rgba && a.label == b.label;
}

}  // namespace

TEST_CASE("render: a pixel back-projected and projected again lands on itself") {
  const Intrinsics K;
  for (double u : {0.0, 17.0, 640.0, 1279.0})
    for (double v : {0.0, 359.0, 719.0})
      for (double z : {0.1, 0.73, 3.0}) {
        const Eigen::Vector2d uv = K.project(K.back_project(u, v, z));
        CHECK(uv.x() == Approx(u).margin(1e-9));
        CHECK(uv.y() == Approx(v).margin(1e-9));
      }
  // Every valid point of a rendered frame (noise and depth quantization on) projects to its own pixel.
  const VineScene s = default_scene();
  VirtualRealSense cam(s);
  const Frame& f = cam.render(s.T_world_cam_start());
  REQUIRE(f.cloud.width == 1280);
  REQUIRE(f.cloud.height == 720);
  CHECK_FALSE(f.cloud.is_dense);
  long valid = 0, worst_bad = 0;
  for (int v = 0; v < 720; ++v)
    for (int u = 0; u < 1280; ++u) {
      const auto& p = f.cloud.points[static_cast<std::size_t>(v) * 1280 + u];
      if (p.z == 0.0f) continue;
      ++valid;
      const Eigen::Vector2d uv = K.project(Eigen::Vector3d(p.x, p.y, p.z));
      if (std::abs(uv.x() - u) > 1e-3 || std::abs(uv.y() - v) > 1e-3) ++worst_bad;
    }
  CHECK(valid > 10000);
  CHECK(worst_bad == 0);
}

TEST_CASE("render: the stalk's pixels are where the intrinsics put them") {
  const VineScene s = stalk_only();
  VirtualRealSense cam(s, exact());
  const Intrinsics K;
  for (double x : {0.0, 0.05}) {
    const Frame& f = cam.render(front(x));
    // The stalk's axis at world x = 0 is at camera x = -x, depth 0.5: column cx - fx x / 0.5.
    const double u_axis = K.cx - K.fx * x / 0.5;
    auto kind_at = [&](double u, double v) {
      return f.kind[static_cast<std::size_t>(std::lround(v)) * 1280 + static_cast<std::size_t>(std::lround(u))];
    };
    INFO("camera x " << x << ", stalk column " << u_axis);
    CHECK(kind_at(u_axis, K.cy) == Kind::stalk);
    CHECK(f.depth[static_cast<std::size_t>(K.cy) * 1280 + static_cast<std::size_t>(std::lround(u_axis))] ==
          Approx(0.5 - 0.004).margin(1e-4));
    // Half width r fx / z ~ 7.3 px; half height 0.03 fx / 0.5 ~ 54.6 px.
    CHECK(kind_at(u_axis + 6, K.cy) == Kind::stalk);
    CHECK(kind_at(u_axis - 6, K.cy) == Kind::stalk);
    CHECK(kind_at(u_axis + 9, K.cy) == Kind::none);
    CHECK(kind_at(u_axis - 9, K.cy) == Kind::none);
    CHECK(kind_at(u_axis, K.cy + 52) == Kind::stalk);
    CHECK(kind_at(u_axis, K.cy - 52) == Kind::stalk);
    CHECK(kind_at(u_axis, K.cy + 58) == Kind::none);
    CHECK(kind_at(u_axis, K.cy - 58) == Kind::none);
    // Its pixel count is close to the projected silhouette (2 r fx / z) x (0.06 fy / z).
    long n = 0;
    for (Kind k : f.kind) n += k == Kind::stalk;
    CHECK(n == Approx(2 * 0.004 * 910 / 0.498 * 0.06 * 910 / 0.5).epsilon(0.08));
    CHECK(f.truth.stalk_pixels_visible == n);
    CHECK(f.truth.stalk_pixels_unoccluded == n);
    CHECK(f.truth.visible_fraction == 1.0);
    // Labels: exactly the stalk pixels.
    long labelled = 0;
    for (const auto& p : f.cloud.points) labelled += p.label == 1;
    CHECK(labelled == n);
  }
  // A rotated, off-axis pose: the stalk's nearest surface point projects onto a stalk pixel.
  const Eigen::Vector3d eye(0.21, -0.37, 0.12);
  const Eigen::Isometry3d T = look_at(eye, Eigen::Vector3d(0.05, 0.02, -0.03));
  const Frame& f = cam.render(T);
  Eigen::Vector3d toward = eye;
  toward.z() = 0;
  const Eigen::Vector3d p_world = 0.004 * toward.normalized();  // stalk surface at z = 0 facing the eye
  const Eigen::Vector2d uv = K.project(T.inverse() * p_world);
  REQUIRE(uv.x() > 0);
  REQUIRE(uv.x() < 1279);
  CHECK(f.kind[static_cast<std::size_t>(std::lround(uv.y())) * 1280 + static_cast<std::size_t>(std::lround(uv.x()))] == Kind::stalk);
}

TEST_CASE("render: a leaf on the line of sight hides exactly the stalk pixels behind it") {
  VineScene s = stalk_only();
  VineScene leaf_alone = s;
  // A leaf 0.3 m in front of the stalk whose top edge crosses the line of sight to the stalk's middle.
  leaf_alone.leaves = {flat_leaf(-0.2, 0.0, 0.12, 0.1)};
  leaf_alone.stalk.p0_world = Eigen::Vector3d(5, 5, 5);  // the stalk out of view
  leaf_alone.stalk.p1_world = Eigen::Vector3d(5, 5, 5.06);
  s.leaves = leaf_alone.leaves;
  const RenderParams rp = exact();
  const Frame stalk = render_frame(stalk_only(), front(), rp);
  const Frame leaf = render_frame(leaf_alone, front(), rp);
  const Frame both = render_frame(s, front(), rp);
  long hidden = 0, expected_visible = 0, mismatches = 0;
  for (std::size_t i = 0; i < both.kind.size(); ++i) {
    const bool is_stalk = stalk.kind[i] == Kind::stalk;
    const bool is_leaf = leaf.kind[i] != Kind::none;
    if (is_stalk && is_leaf) ++hidden;
    if (is_stalk && !is_leaf) ++expected_visible;
    const Kind want = is_leaf ? Kind::leaf : (is_stalk ? Kind::stalk : Kind::none);
    if (both.kind[i] != want) ++mismatches;
  }
  CHECK(mismatches == 0);
  CHECK(hidden > 100);
  CHECK(expected_visible > 100);
  CHECK(both.truth.stalk_pixels_visible == expected_visible);
  CHECK(both.truth.stalk_pixels_unoccluded == stalk.truth.stalk_pixels_unoccluded);
  CHECK(both.truth.visible_fraction ==
        Approx(static_cast<double>(expected_visible) / static_cast<double>(expected_visible + hidden)));
  CHECK(both.truth.visible_fraction > 0.2);
  CHECK(both.truth.visible_fraction < 0.8);

  SECTION("visible fraction 1 with no occluder, 0 when the stalk is wholly hidden") {
    CHECK(stalk.truth.visible_fraction == 1.0);
    VineScene hidden_scene = stalk_only();
    hidden_scene.leaves = {flat_leaf(-0.2, 0.05, 0.2, 0.2)};
    const Frame h = render_frame(hidden_scene, front(), rp);
    CHECK(h.truth.stalk_pixels_unoccluded == stalk.truth.stalk_pixels_unoccluded);
    CHECK(h.truth.stalk_pixels_visible == 0);
    CHECK(h.truth.visible_fraction == 0.0);
    // Out of view altogether: nothing to see, fraction reported as 0.
    const Frame away = render_frame(stalk_only(), look_at(Eigen::Vector3d(0, -0.5, 0), Eigen::Vector3d(0, -1, 0)), rp);
    CHECK(away.truth.stalk_pixels_unoccluded == 0);
    CHECK(away.truth.visible_fraction == 0.0);
  }
}

TEST_CASE("render: depth noise sigma = c z^2, seeded") {
  // A flat 0.4 m leaf facing the camera at exactly 1 m (the stalk hidden behind it).
  VineScene s = stalk_only();
  s.stalk.p0_world = Eigen::Vector3d(0, 0.6, 0.03);
  s.stalk.p1_world = Eigen::Vector3d(0, 0.6, -0.03);
  s.leaves = {flat_leaf(0.5, 0.2, 0.4, 0.4)};
  const Eigen::Isometry3d T = look_at(Eigen::Vector3d(0, -0.5, 0), Eigen::Vector3d(0, 0.5, 0));
  RenderParams rp;
  rp.intrinsics = Intrinsics{455, 455, 320, 180, 640, 360};
  auto spread = [&](double c, double unit) {
    rp.noise_c = c;
    rp.intrinsics.depth_unit = unit;
    const Frame f = render_frame(s, T, rp);
    double sum = 0, sum2 = 0;
    long n = 0;
    for (std::size_t i = 0; i < f.kind.size(); ++i) {
      if (f.kind[i] != Kind::leaf) continue;
      REQUIRE(f.depth[i] == Approx(1.0).margin(1e-5));
      const double e = f.cloud.points[i].z - 1.0;
      sum += e;
      sum2 += e * e;
      ++n;
    }
    REQUIRE(n > 10000);
    const double mean = sum / static_cast<double>(n);
    CHECK(std::abs(mean) <= 4 * c / std::sqrt(static_cast<double>(n)) + unit);
    return std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
  };
  CHECK(spread(0.01, 0.0) == Approx(0.01).epsilon(0.10));
  CHECK(spread(0.005, 0.0) == Approx(0.005).epsilon(0.10));
  CHECK(spread(0.0025, 0.001) == Approx(0.0025).epsilon(0.10));  // the default c, quantized to 1 mm
  CHECK(spread(0.0, 0.0) == 0.0);

  SECTION("c = 0: two renders identical; same seed identical; other seed differs") {
    const VineScene d = default_scene();
    RenderParams q;
    q.intrinsics = Intrinsics{455, 455, 320, 180, 640, 360};
    q.noise_c = 0;
    const Frame a = render_frame(d, d.T_world_cam_start(), q);
    q.seed = 99;
    const Frame b = render_frame(d, d.T_world_cam_start(), q);
    q.noise_c = 0.0025;
    q.seed = 5;
    const Frame c1 = render_frame(d, d.T_world_cam_start(), q);
    const Frame c2 = render_frame(d, d.T_world_cam_start(), q);
    q.seed = 6;
    const Frame c3 = render_frame(d, d.T_world_cam_start(), q);
    long ab = 0, cc = 0, c13 = 0;
    for (std::size_t i = 0; i < a.cloud.size(); ++i) {
      ab += !same_point(a.cloud[i], b.cloud[i]);
      cc += !same_point(c1.cloud[i], c2.cloud[i]);
      c13 += !same_point(c1.cloud[i], c3.cloud[i]);
    }
    CHECK(ab == 0);
    CHECK(cc == 0);
    CHECK(c13 > 1000);
  }
}

TEST_CASE("render: wind moves the leaves and nothing else") {
  const VineScene s = default_scene();
  RenderParams rp;
  rp.intrinsics = Intrinsics{455, 455, 320, 180, 640, 360};
  VirtualRealSense cam(s, rp);
  const Eigen::Isometry3d T = look_at(s.roi_center_world() + Eigen::Vector3d(0.05, -0.45, 0.02), s.roi_center_world());
  cam.params().time_s = 0.4;
  const Frame a = cam.render(T);  // a copy
  const Frame a2 = cam.render(T);
  cam.params().time_s = 1.9;
  const Frame b = cam.render(T);
  long same_time_diff = 0, leaf_changes = 0, other_changes = 0, compared = 0;
  auto is_leaf = [](Kind k) { return k == Kind::leaf || k == Kind::leaf_stem; };
  for (std::size_t i = 0; i < a.cloud.size(); ++i) {
    same_time_diff += !same_point(a.cloud[i], a2.cloud[i]);
    if (is_leaf(a.kind[i]) || is_leaf(b.kind[i])) {
      leaf_changes += !same_point(a.cloud[i], b.cloud[i]);
      continue;
    }
    ++compared;
    other_changes += !same_point(a.cloud[i], b.cloud[i]) || a.kind[i] != b.kind[i];
  }
  CHECK(same_time_diff == 0);
  CHECK(compared > 10000);
  CHECK(other_changes == 0);
  CHECK(leaf_changes > 500);
  // The stalk itself does not move: with every other object removed it covers the same pixels.
  CHECK(a.truth.stalk_pixels_unoccluded == b.truth.stalk_pixels_unoccluded);
}

TEST_CASE("render: invalid pixels are (0,0,0) or NaN, out-of-range depth is invalid") {
  const VineScene s = stalk_only();
  RenderParams rp = exact();
  rp.intrinsics.max_depth = 0.4;  // the stalk at 0.5 m is beyond the range
  Frame f = render_frame(s, front(), rp);
  long stalk_kind = 0;
  for (std::size_t i = 0; i < f.kind.size(); ++i) {
    const auto& p = f.cloud.points[i];
    REQUIRE(p.x == 0.0f);
    REQUIRE(p.y == 0.0f);
    REQUIRE(p.z == 0.0f);
    REQUIRE(p.label == 0u);
    stalk_kind += f.kind[i] == Kind::stalk;
  }
  CHECK(stalk_kind == 0);  // surfaces beyond max_depth are not rendered at all
  CHECK(f.truth.stalk_pixels_unoccluded == 0);
  rp.intrinsics.max_depth = 3.0;
  rp.intrinsics.min_depth = 0.6;  // too near: still hides what is behind it, but reads as invalid
  f = render_frame(s, front(), rp);
  stalk_kind = 0;
  for (std::size_t i = 0; i < f.kind.size(); ++i) {
    REQUIRE(f.cloud.points[i].z == 0.0f);
    stalk_kind += f.kind[i] == Kind::stalk;
  }
  CHECK(stalk_kind > 100);
  CHECK(f.truth.stalk_pixels_unoccluded == 0);
  rp.intrinsics.min_depth = 0.1;
  rp.invalid = InvalidMode::nan;
  f = render_frame(s, front(), rp);
  long nan = 0, valid = 0;
  for (const auto& p : f.cloud.points) {
    if (std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z)) ++nan;
    else if (std::isfinite(p.z) && p.z > 0.4f) ++valid;
  }
  CHECK(valid == f.truth.stalk_pixels_visible);
  CHECK(nan + valid == static_cast<long>(f.cloud.size()));
}

TEST_CASE("render: parameters are validated with the field's name") {
  RenderParams rp;
  rp.intrinsics.fx = -1;
  CHECK(rp.validate() == "intrinsics.fx = -1: must be > 0");
  rp = RenderParams{};
  rp.intrinsics.max_depth = 0.05;
  CHECK_THAT(rp.validate(), Catch::StartsWith("intrinsics.max_depth = 0.05"));
  rp = RenderParams{};
  rp.noise_c = -0.1;
  CHECK_THAT(rp.validate(), Catch::StartsWith("noise_c = -0.1"));
  CHECK_THROWS_WITH(render_frame(default_scene(), Eigen::Isometry3d::Identity(), rp), Catch::Contains("noise_c"));
}
