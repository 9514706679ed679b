// draw_frame_view (render/frame_view.hpp) on canned clouds: the pixels of an organized cloud carry
// their points' colours, OOI points the highlight, obstacles on a ray the push tint (r_hat against
// the closed-form distance to the ray), an unorganized cloud's points land where the intrinsics
// project them with the nearest winning, and the arrow points where v_c2's translation does.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

#include "unveil/control/barrier.hpp"
#include "unveil/core/error.hpp"
#include "unveil/render/frame_view.hpp"

using namespace unveil;

namespace {

Point make_point(const Eigen::Vector3d& p, Rgb c, std::uint32_t label) {
  Point q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  q.r = c[0];
  q.g = c[1];
  q.b = c[2];
  q.a = 255;
  q.label = label;
  return q;
}

// The double a float coordinate holds (what split_by_label gives and the view projects).
Eigen::Vector3d stored(const Point& p) { return Eigen::Vector3d(p.x, p.y, p.z); }

Rgb plane_colour(int u, int v) {
  return Rgb{static_cast<std::uint8_t>(40 + 3 * u), static_cast<std::uint8_t>(30 + 5 * v), 100};
}

sim::Intrinsics small_camera(int w, int h, double f) {
  sim::Intrinsics K;
  K.fx = K.fy = f;
  K.cx = 0.5 * w;
  K.cy = 0.5 * h;
  K.width = w;
  K.height = h;
  return K;
}

// n points in front of the camera, in a box around the optical axis.
Points test_points(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> xy(-0.3, 0.3), z(0.2, 1.5);
  Points p;
  for (int k = 0; k < n; ++k) p.emplace_back(xy(rng), xy(rng), z(rng));
  return p;
}

// An unorganized cloud of one dark obstacle point on the ray of pixel (u, v), 1 m away.
Cloud one_point(const sim::Intrinsics& K, int u, int v) {
  Cloud c;
  c.points.push_back(make_point(K.back_project(u, v, 1.0), {5, 5, 5}, 0));
  c.width = 1;
  c.height = 1;
  return c;
}

// An organized W x H frame: a plane at z = 2 (obstacles), an OOI patch at z = 1 on the rays of
// pixels u in [30, 34), v in [8, 12), one invalid pixel (NaN) at (5, 30).
Cloud organized_frame(const sim::Intrinsics& K) {
  Cloud c;
  c.width = static_cast<std::uint32_t>(K.width);
  c.height = static_cast<std::uint32_t>(K.height);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const bool ooi = u >= 30 && u < 34 && v >= 8 && v < 12;
      c.points.push_back(make_point(K.back_project(u, v, ooi ? 1.0 : 2.0), plane_colour(u, v), ooi ? 1 : 0));
    }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Point& bad = c.points[static_cast<std::size_t>(30 * K.width + 5)];
  bad.x = bad.y = bad.z = nan;
  return c;
}

bool is_ooi_pixel(int x, int v, int every) {
  const int u = x / every;
  return u >= 30 && u < 34 && v >= 8 && v < 12;
}

// Each pixel of the organized frame drawn with stride `every`, against what it must show.
void check_organized(int every) {
  const sim::Intrinsics K = small_camera(48, 36, 40.0);
  const Cloud frame = organized_frame(K);
  const LabeledPoints pts = split_by_label(frame);
  FrameViewParams params;
  params.intrinsics = K;
  params.every = every;
  params.legend = false;
  const FrameImage img = draw_frame_view(frame, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params);
  REQUIRE(img.width == 48 * every);
  REQUIRE(img.height == 36);
  CHECK(img.every == every);
  CHECK(img.pushing == 0);  // the plane is behind the OOI points
  long checked = 0;
  for (int v = 0; v < img.height; ++v)
    for (int x = 0; x < img.width; ++x) {
      if (std::abs(x - img.width / 2) <= 4 && std::abs(v - img.height / 2) <= 4) continue;  // the v_c2 dot
      bool ring = false;
      for (int dv = -1; dv <= 1; ++dv)
        for (int dx = -1; dx <= 1; ++dx) ring = ring || is_ooi_pixel(x + dx, v + dv, every);
      INFO("pixel " << x << "," << v);
      if (is_ooi_pixel(x, v, every)) CHECK(img.at(x, v) == kOoiColour);
      else if (ring) CHECK(img.at(x, v) == kOutlineColour);
      else if (x / every == 5 && v == 30) CHECK(img.at(x, v) == (Rgb{0, 0, 0}));
      else CHECK(img.at(x, v) == plane_colour(x / every, v));
      ++checked;
    }
  CHECK(checked > 40 * 30 * every);
}

}  // namespace

TEST_CASE("frame view: an organized cloud is drawn pixel for pixel, OOI highlighted", "[frame_view]") {
  check_organized(1);
  check_organized(3);  // a column-undersampled cloud: each point covers 3 pixels of its row
}

TEST_CASE("frame view: a valid point the controller did not classify keeps its colour", "[frame_view]") {
  const sim::Intrinsics K = small_camera(48, 36, 40.0);
  const Cloud frame = organized_frame(K);
  LabeledPoints pts = split_by_label(frame);
  REQUIRE(pts.ooi.size() == 16);
  CHECK(stored(frame.points[8 * 48 + 30]) == pts.ooi.front());
  FrameViewParams params;
  params.intrinsics = K;
  params.legend = false;
  const Points none;  // the OOI points dropped (as the segment stage drops those beyond its range)
  const FrameImage img = draw_frame_view(frame, none, pts.obstacles, ControlOutput{}, std::nullopt, params);
  for (int v = 7; v <= 12; ++v)
    for (int u = 29; u <= 34; ++u) CHECK(img.at(u, v) == plane_colour(u, v));
  // One obstacle left out of the list among the others: the rest still match their pixels.
  pts.obstacles.erase(pts.obstacles.begin() + 100);
  const FrameImage img2 = draw_frame_view(frame, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params);
  CHECK(img2.at(100 % 48, 100 / 48) == plane_colour(100 % 48, 100 / 48));
  CHECK(img2.at(31, 9) == kOoiColour);
  CHECK(img2.at(29, 9) == kOutlineColour);
}

TEST_CASE("frame view: obstacles on a ray are tinted by r_hat, far ones are not", "[frame_view]") {
  const sim::Intrinsics K = small_camera(80, 60, 100.0);
  ControlParams control;
  const Eigen::Vector3d p_i = K.back_project(60, 45, 1.0);
  const Eigen::Vector3d e = p_i.cross(Eigen::Vector3d::UnitX()).normalized();  // orthogonal to the ray
  Cloud c;  // unorganized
  c.points.push_back(make_point(p_i, {9, 9, 9}, 1));
  c.points.push_back(make_point(0.1 * p_i + 0.009 * e, {10, 20, 30}, 0));  // 9 mm from the ray, in front
  c.points.push_back(make_point(K.back_project(15, 12, 1.5), {50, 60, 70}, 0));  // nowhere near it
  c.points.push_back(make_point(1.2 * p_i + 0.002 * e, {80, 90, 99}, 0));        // behind the OOI point
  c.width = static_cast<std::uint32_t>(c.points.size());
  c.height = 1;
  const LabeledPoints pts = split_by_label(c);
  const std::vector<double> r_min = obstacle_min_r_hat(pts.ooi, pts.obstacles, control);
  REQUIRE(r_min.size() == 3);
  // Closed form: the obstacle's distance to the ray camera -> p_i, minus d_c.
  const Eigen::Vector3d o = pts.obstacles[0], d = pts.ooi[0].normalized();
  const double r_closed = (o - o.dot(d) * d).norm() - control.d_c;
  CHECK(r_closed == Approx(0.008).margin(1e-7));
  CHECK(r_min[0] == Approx(r_closed).epsilon(1e-9));
  CHECK(std::isinf(r_min[1]));
  CHECK(std::isinf(r_min[2]));

  FrameViewParams params;
  params.intrinsics = K;
  params.every = 1;
  params.legend = false;
  const FrameImage img = draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params);
  CHECK(img.pushing == 1);
  const Eigen::Vector2d uv = K.project(o);
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  REQUIRE(std::hypot(u - 60, v - 45) > 3.0);  // away from the OOI point and its outline
  CHECK(img.at(u, v) == push_colour(1.0 - r_closed / control.d_0));
  CHECK(img.at(u, v) != (Rgb{10, 20, 30}));
  CHECK(img.at(15, 12) == (Rgb{50, 60, 70}));
  CHECK(img.at(60, 45) == kOoiColour);  // nearer than the point behind it on the same pixel
  CHECK(push_colour(1.0) == (Rgb{255, 0, 0}));
  CHECK(push_colour(0.0) == (Rgb{255, 230, 0}));
}

TEST_CASE("frame view: an unorganized cloud lands where the intrinsics project it, nearest wins", "[frame_view]") {
  const sim::Intrinsics K = small_camera(80, 60, 70.0);
  Cloud c;
  c.points.push_back(make_point(K.back_project(12, 50, 1.3), {1, 2, 3}, 0));
  c.points.push_back(make_point(K.back_project(70, 8, 1.2), {200, 0, 0}, 0));  // far, then near on one pixel
  c.points.push_back(make_point(K.back_project(70, 8, 0.7), {0, 200, 0}, 0));
  c.points.push_back(make_point(K.back_project(65, 40, 0.6), {0, 0, 200}, 0));  // near, then far
  c.points.push_back(make_point(K.back_project(65, 40, 0.9), {200, 200, 0}, 0));
  c.points.push_back(make_point(Eigen::Vector3d(0.1, 0.1, -1.0), {255, 255, 255}, 0));  // behind the camera
  c.width = static_cast<std::uint32_t>(c.points.size());
  c.height = 1;
  const LabeledPoints pts = split_by_label(c);
  FrameViewParams params;
  params.intrinsics = K;
  params.legend = false;
  for (const int every : {1, 3}) {
    params.every = every;
    const FrameImage img = draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params);
    REQUIRE(img.width == 80);
    REQUIRE(img.height == 60);
    for (int dv = -(every / 2); dv <= every / 2; ++dv)
      for (int du = -(every / 2); du <= every / 2; ++du) {
        CHECK(img.at(12 + du, 50 + dv) == (Rgb{1, 2, 3}));
        CHECK(img.at(70 + du, 8 + dv) == (Rgb{0, 200, 0}));
        CHECK(img.at(65 + du, 40 + dv) == (Rgb{0, 0, 200}));
      }
    const int out = every / 2 + 1;  // just outside the footprint
    CHECK(img.at(12 + out, 50) == (Rgb{0, 0, 0}));
    CHECK(img.at(12, 50 - out) == (Rgb{0, 0, 0}));
  }
  params.every = 0;
  CHECK(draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params).every == 5);
}

TEST_CASE("frame view: the arrow follows the sign of v_c2's translation, length by magnitude", "[frame_view]") {
  const sim::Intrinsics K = small_camera(200, 200, 100.0);
  const Cloud c = one_point(K, 10, 190);
  const LabeledPoints pts = split_by_label(c);
  FrameViewParams params;
  params.intrinsics = K;
  params.every = 1;
  params.legend = false;
  const double speed = 0.999;  // log10(1 + speed / 1 mm/s) = 3: a third of 0.45 * 200 px
  const double len = arrow_length(speed, 200, 200);
  CHECK(len == Approx(30.0).epsilon(1e-9));
  const struct { double vx, vy; int dx, dy; } cases[] = {{speed, 0, 1, 0}, {-speed, 0, -1, 0}, {0, speed, 0, 1}, {0, -speed, 0, -1}};
  for (const auto& k : cases) {
    ControlOutput out;
    out.v_c2 << k.vx, k.vy, 0.7, 0.1, -0.2, 0.3;  // v_z and the rotation do not move the arrow
    const FrameImage img = draw_frame_view(c, pts.ooi, pts.obstacles, out, std::nullopt, params);
    INFO("arrow towards " << k.dx << "," << k.dy);
    for (int s = 3; s <= 25; ++s) {
      CHECK(img.at(100 + s * k.dx, 100 + s * k.dy) == kArrowColour);
      CHECK(img.at(100 - s * k.dx, 100 - s * k.dy) != kArrowColour);
    }
    CHECK(img.at(100 + 36 * k.dx, 100 + 36 * k.dy) != kArrowColour);  // beyond its length
  }
  CHECK(arrow_length(0.0, 200, 200) == 0.0);
  CHECK(arrow_length(1e30, 200, 200) == Approx(90.0));
  CHECK(arrow_length(0.01, 200, 200) < arrow_length(0.1, 200, 200));
}

TEST_CASE("frame view: the legend is drawn only when asked; bad input throws", "[frame_view]") {
  const sim::Intrinsics K = small_camera(320, 240, 200.0);
  const Cloud c = one_point(K, 300, 200);
  const LabeledPoints pts = split_by_label(c);
  FrameViewParams params;
  params.intrinsics = K;
  const auto bright_in_corner = [&](bool legend) {
    params.legend = legend;
    const FrameImage img = draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params);
    long n = 0;
    for (int v = 0; v < 40; ++v)
      for (int u = 0; u < 150; ++u) {
        const Rgb p = img.at(u, v);
        n += p[0] > 150 && p[1] > 150 && p[2] > 150 ? 1 : 0;
      }
    return n;
  };
  CHECK(bright_in_corner(true) > 20);
  CHECK(bright_in_corner(false) == 0);
  params.legend = false;
  CHECK_THROWS_AS(draw_frame_view(Cloud{}, {}, {}, ControlOutput{}, std::nullopt, params), Error);
  params.every = 65;
  CHECK_THROWS_AS(draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params), Error);
  params.every = 1;
  params.intrinsics.fx = -1.0;
  CHECK_THROWS_AS(draw_frame_view(c, pts.ooi, pts.obstacles, ControlOutput{}, std::nullopt, params), Error);
}

TEST_CASE("frame view: obstacle_min_r_hat equals the minimum of pair_terms over every pair", "[frame_view]") {
  std::mt19937 rng(7);
  ControlParams control;
  std::uniform_real_distribution<double> t(0.05, 1.1), off(-0.015, 0.015);
  Points ooi = test_points(rng, 40);  // a small cluster, so that the box around it leaves most obstacles out
  for (Eigen::Vector3d& p : ooi) p = 0.1 * p + Eigen::Vector3d(0.05, -0.02, 0.5);
  Points obstacles;
  for (int k = 0; k < 3000; ++k) {  // near the rays (in front, beside, behind) and anywhere
    const Eigen::Vector3d& p_i = ooi[static_cast<std::size_t>(k) % ooi.size()];
    obstacles.push_back(k % 3 == 0 ? test_points(rng, 1)[0] : Eigen::Vector3d(t(rng) * p_i + Eigen::Vector3d(off(rng), off(rng), off(rng))));
  }
  const std::vector<double> got = obstacle_min_r_hat(ooi, obstacles, control);
  long pushing = 0;
  for (std::size_t j = 0; j < obstacles.size(); ++j) {
    double want = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p_i : ooi) {
      const PairTerms pt = pair_terms(p_i, obstacles[j], control);
      if (pt.contributes) want = std::min(want, pt.r_hat);
    }
    CHECK(got[j] == want);
    pushing += std::isfinite(want) ? 1 : 0;
  }
  CHECK(pushing > 300);
  CHECK(pushing < 2500);
}
