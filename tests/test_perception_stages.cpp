// The perception stages: which points survive, their order, rgb and label, and bad parameters.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

#include "unveil/core/error.hpp"
#include "unveil/perception/stages.hpp"

using unveil::Cloud;
using unveil::Point;

namespace {

Point pt(float x, float y, float z, std::uint8_t r = 0, std::uint8_t g = 0, std::uint8_t b = 0, std::uint32_t label = 0) {
  Point p;
  p.x = x; p.y = y; p.z = z;
  p.r = r; p.g = g; p.b = b; p.a = 255;
  p.label = label;
  return p;
}

/// An organized w x h cloud; point k at (k, 0, 1) with label k, every `bad`-th point invalid.
Cloud indexed(std::size_t w, std::size_t h, std::size_t bad = 0) {
  Cloud c;
  c.width = static_cast<std::uint32_t>(w);
  c.height = static_cast<std::uint32_t>(h);
  c.points.resize(w * h);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t k = 0; k < w * h; ++k) {
    c.points[k] = pt(static_cast<float>(k), 0.0f, 1.0f, 1, 2, 3, static_cast<std::uint32_t>(k));
    if (bad && k % bad == 1) c.points[k].x = (k % 2) ? nan : 0.0f;
    if (bad && k % bad == 1 && k % 2 == 0) c.points[k].z = 0.0f, c.points[k].x = 0.0f;  // exactly (0,0,0)
  }
  return c;
}

}  // namespace

TEST_CASE("stages: drop_invalid drops NaN, inf and (0,0,0) and keeps order, rgb, label", "[perception][stages]") {
  Cloud c;
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  c.push_back(pt(1, 2, 3, 10, 20, 30, 1));
  c.push_back(pt(nan, 0, 1));
  c.push_back(pt(0, 0, 0));
  c.push_back(pt(0, inf, 1));
  c.push_back(pt(0, 0, 1e-9f, 5, 6, 7, 4));
  const Cloud out = unveil::drop_invalid(c);
  REQUIRE(out.size() == 2);
  CHECK(out[0].x == 1.0f);
  CHECK(out[0].r == 10);
  CHECK(out[0].b == 30);
  CHECK(out[0].label == 1u);
  CHECK(out[1].label == 4u);
  CHECK(out.height == 1);
  CHECK(out.width == 2);
}

TEST_CASE("stages: undersample keeps indices 0, K, 2K, ... that are valid", "[perception][stages]") {
  const Cloud c = indexed(10, 4, 7);  // 40 points, k % 7 == 1 invalid
  const Cloud out = unveil::undersample(c, 3);
  std::vector<std::uint32_t> expect;
  for (std::uint32_t k = 0; k < 40; k += 3)
    if (k % 7 != 1) expect.push_back(k);
  REQUIRE(out.size() == expect.size());
  for (std::size_t i = 0; i < expect.size(); ++i) CHECK(out[i].label == expect[i]);
  CHECK(unveil::undersample(c, 1).size() == unveil::drop_invalid(c).size());
  CHECK(unveil::undersample(c, 100).size() == 1);
  CHECK(unveil::undersample(Cloud(), 5).empty());
  CHECK_THROWS_AS(unveil::undersample(c, 0), unveil::Error);
  CHECK_THROWS_AS(unveil::undersample(c, -2), unveil::Error);
}

TEST_CASE("stages: parallel compaction equals the sequential definition on a large frame", "[perception][stages]") {
  const Cloud c = indexed(1280, 72, 5);  // > 8192 points: several threads
  for (int every : {1, 5, 7}) {
    const Cloud out = unveil::undersample(c, every);
    std::size_t q = 0;
    bool same = true;
    for (std::size_t k = 0; k < c.size(); k += every) {
      if (!unveil::is_valid(c[k])) continue;
      same = same && q < out.size() && out[q].label == c[k].label;
      ++q;
    }
    CHECK(same);
    CHECK(q == out.size());
  }
}

TEST_CASE("stages: crop keeps points up to the range, inclusive", "[perception][stages]") {
  Cloud c;
  c.push_back(pt(0, 0, 0.5f, 0, 0, 0, 1));
  c.push_back(pt(0, 0, 1.0f, 0, 0, 0, 2));   // exactly at the range: kept
  c.push_back(pt(0.8f, 0.0f, 0.8f, 0, 0, 0, 3));  // 1.13 m: dropped
  c.push_back(pt(0, 0, 0));                  // invalid
  c.push_back(pt(0, -0.6f, -0.6f, 0, 0, 0, 5));  // behind the camera, 0.85 m: kept
  const Cloud out = unveil::crop(c, 1.0);
  REQUIRE(out.size() == 3);
  CHECK(out[0].label == 1u);
  CHECK(out[1].label == 2u);
  CHECK(out[2].label == 5u);
  CHECK_THROWS_AS(unveil::crop(c, 0.0), unveil::Error);
  CHECK_THROWS_AS(unveil::crop(c, std::nan("")), unveil::Error);
}

TEST_CASE("stages: voxel keeps one centroid per voxel with mean colour and majority label", "[perception][stages]") {
  Cloud c;
  // 4 points in the voxel [0, 0.1)^3 + (0,0,1): labels 1, 1, 1, 0; red 100, 200, 100, 200.
  c.push_back(pt(0.01f, 0.01f, 1.01f, 100, 0, 0, 1));
  c.push_back(pt(0.03f, 0.01f, 1.01f, 200, 0, 0, 1));
  c.push_back(pt(0.01f, 0.05f, 1.05f, 100, 0, 0, 1));
  c.push_back(pt(0.05f, 0.05f, 1.05f, 200, 0, 0, 0));
  c.push_back(pt(0.55f, 0.55f, 1.55f, 9, 9, 9, 0));  // its own voxel
  c.push_back(pt(0, 0, 0, 255, 255, 255, 1));        // invalid: dropped, not averaged
  const Cloud out = unveil::voxel(c, 0.1);
  REQUIRE(out.size() == 2);
  const Point& a = out[0].z < 1.3f ? out[0] : out[1];
  const Point& b = out[0].z < 1.3f ? out[1] : out[0];
  CHECK(a.x == Approx(0.025f));
  CHECK(a.y == Approx(0.03f));
  CHECK(a.z == Approx(1.03f));
  CHECK(a.r == 150);
  CHECK(a.label == 1u);
  CHECK(b.r == 9);
  CHECK(b.label == 0u);
  CHECK(unveil::voxel(Cloud(), 0.1).empty());
  CHECK_THROWS_AS(unveil::voxel(c, 0.0), unveil::Error);
  CHECK_THROWS_AS(unveil::voxel(c, -1.0), unveil::Error);
  Cloud wide = c;
  wide.push_back(pt(1000, 1000, 1000));
  CHECK_THROWS_AS(unveil::voxel(wide, 1e-4), unveil::Error);  // PCL's 32-bit voxel index would overflow
}

TEST_CASE("stages: HSV thresholds validate and wrap through red", "[perception][stages][segment]") {
  unveil::HsvThresholds t;
  CHECK(t.validate().empty());
  CHECK(t.selects(179, 200, 200));
  CHECK(t.selects(0, 200, 200));
  CHECK(t.selects(5, 200, 200));
  CHECK_FALSE(t.selects(90, 200, 200));
  CHECK_FALSE(t.selects(179, 50, 200));  // unsaturated
  t.hue_lo = 40; t.hue_hi = 80;          // no wrap: green
  CHECK(t.selects(60, 200, 200));
  CHECK_FALSE(t.selects(0, 200, 200));
  unveil::HsvThresholds bad;
  bad.hue_hi = 181;
  CHECK_THAT(bad.validate(), Catch::Contains("hue_hi"));
  bad = {};
  bad.sat_lo = 200; bad.sat_hi = 100;
  CHECK_THAT(bad.validate(), Catch::Contains("sat_lo"));
  bad = {};
  bad.val_lo = -1;
  CHECK_THAT(bad.validate(), Catch::Contains("val_lo"));
  unveil::SegmentParams sp;
  sp.ooi_range_m = 0.0;
  CHECK_THAT(sp.validate(), Catch::Contains("ooi_range"));
  CHECK_THROWS_AS(unveil::segment(Cloud(), sp), unveil::Error);
}

TEST_CASE("stages: segment picks the red stalk and not grapes, leaves, cane or wire", "[perception][stages][segment]") {
  // The vine scene's colours (render/vine_scene.cpp), at the renderer's shading extremes 0.45 .. 1.05.
  struct C { std::uint8_t r, g, b; bool ooi; };
  const C colours[] = {{200, 28, 32, true}, {62, 128, 42, false}, {72, 30, 88, false},
                       {105, 72, 44, false}, {158, 160, 166, false}, {45, 105, 30, false}};
  Cloud c;
  std::uint32_t id = 0;
  for (const C& col : colours)
    for (double f : {0.45, 0.7, 1.0, 1.05}) {
      auto ch = [f](std::uint8_t v) { return static_cast<std::uint8_t>(std::min(255.0, std::round(v * f))); };
      c.push_back(pt(0.0f, 0.0f, 0.3f, ch(col.r), ch(col.g), ch(col.b), 100 + id++));
    }
  unveil::SegmentStats st;
  const Cloud out = unveil::segment(c, {}, &st);
  REQUIRE(out.size() == c.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    INFO("colour " << i / 4 << " shade " << i % 4);
    CHECK(out[i].label == (colours[i / 4].ooi ? 1u : 0u));
    CHECK(out[i].rgba == c[i].rgba);  // colour kept
  }
  CHECK(st.ooi == 4);
  CHECK(st.obstacles == out.size() - 4);
  CHECK(st.dropped_beyond_range == 0);
}

TEST_CASE("stages: segment drops OOI-coloured points beyond the OOI range", "[perception][stages][segment]") {
  Cloud c;
  c.push_back(pt(0, 0, 0.4f, 200, 28, 32));   // stalk at 0.4 m: OOI
  c.push_back(pt(0, 0.3f, 0.6f, 200, 28, 32));  // stalk at 0.67 m: dropped
  c.push_back(pt(0, 0, 2.0f, 62, 128, 42));   // far leaf: an obstacle, kept
  c.push_back(pt(0, 0, 0, 200, 28, 32));      // invalid: dropped, not counted
  unveil::SegmentStats st;
  const Cloud out = unveil::segment(c, {}, &st);
  REQUIRE(out.size() == 2);
  CHECK(out[0].label == 1u);
  CHECK(out[1].label == 0u);
  CHECK(out[1].z == 2.0f);
  CHECK(st.dropped_beyond_range == 1);
  unveil::SegmentParams far;
  far.ooi_range_m = std::numeric_limits<double>::infinity();
  CHECK(unveil::segment(c, far).size() == 3);
}

TEST_CASE("stages: segment agrees with per-point cvtColor on many random colours", "[perception][stages][segment]") {
  std::mt19937 rng(3);
  Cloud c;
  for (int k = 0; k < 20000; ++k)
    c.push_back(pt(0.01f * static_cast<float>(k % 7), 0.0f, 0.2f, rng() % 256, rng() % 256, rng() % 256));
  unveil::SegmentParams p;
  p.hsv = {0, 180, 0, 255, 0, 255};
  p.hsv.hue_lo = 150; p.hsv.hue_hi = 20; p.hsv.sat_lo = 60; p.hsv.val_lo = 40;
  const Cloud out = unveil::segment(c, p);
  REQUIRE(out.size() == c.size());
  std::size_t mismatches = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    int h, s, v;
    unveil::rgb_to_hsv(c[k].r, c[k].g, c[k].b, h, s, v);
    mismatches += (out[k].label == 1u) != p.hsv.selects(h, s, v);
  }
  CHECK(mismatches == 0);
}

TEST_CASE("stages: a pipeline composes the stage functions", "[perception][stages]") {
  Cloud c = indexed(640, 30, 9);
  for (std::size_t k = 0; k < c.size(); ++k) {
    c[k].x = 0.001f * static_cast<float>(k % 640);
    c[k].y = 0.001f * static_cast<float>(k / 640);
    c[k].z = 0.3f + 0.0005f * static_cast<float>(k % 13);
    if (k % 9 == 1) c[k].x = c[k].y = c[k].z = 0.0f;
    c[k].r = (k % 3) ? 200 : 60;
    c[k].g = (k % 3) ? 28 : 128;
    c[k].b = (k % 3) ? 32 : 42;
  }
  unveil::Pipeline p;
  p.then_undersample(5).then_crop(0.305).then_segment();
  REQUIRE(p.stages().size() == 3);
  const Cloud a = p.run(c);
  const Cloud b = unveil::segment(unveil::crop(unveil::undersample(c, 5), 0.305));
  REQUIRE(a.size() == b.size());
  REQUIRE(!a.empty());
  bool same = true;
  for (std::size_t k = 0; k < a.size(); ++k) same = same && a[k].x == b[k].x && a[k].label == b[k].label;
  CHECK(same);
  CHECK_THROWS_AS(unveil::Pipeline().then_undersample(0), unveil::Error);
}

TEST_CASE("stages: classify_frame equals split_by_label(segment(undersample)) point for point", "[perception][stages][segment]") {
  // A large frame (both OpenMP threads take part) of random colours, a quarter of them red, with
  // NaN, inf and (0,0,0) points and OOI-coloured points on both sides of the detection range.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> pos(-1.0f, 1.0f), depth(0.05f, 1.2f);
  std::uniform_int_distribution<int> byte(0, 255), kind(0, 19);
  Cloud frame;
  frame.width = 640;
  frame.height = 120;
  frame.points.resize(frame.width * frame.height);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (Point& p : frame.points) {
    const int k = kind(rng);
    p = k < 5 ? pt(pos(rng), pos(rng), depth(rng), 200, 20, 25)
              : pt(pos(rng), pos(rng), depth(rng), static_cast<std::uint8_t>(byte(rng)), static_cast<std::uint8_t>(byte(rng)),
                   static_cast<std::uint8_t>(byte(rng)));
    if (k == 6) p.x = nan;
    if (k == 7) p.z = inf;
    if (k == 8) p.x = p.y = p.z = 0.0f;
  }
  for (int every : {1, 3, 5}) {
    for (double range : {0.5, std::numeric_limits<double>::infinity()}) {
      unveil::SegmentParams sp;
      sp.ooi_range_m = range;
      unveil::SegmentStats staged_stats, fused_stats;
      const Cloud staged_cloud = unveil::segment(every == 1 ? unveil::drop_invalid(frame) : unveil::undersample(frame, every), sp, &staged_stats);
      const unveil::LabeledPoints staged = unveil::split_by_label(staged_cloud);
      const unveil::LabeledPoints fused = unveil::classify_frame(frame, every, sp, &fused_stats);
      INFO("every " << every << ", range " << range);
      REQUIRE(staged.ooi.size() > 100);
      REQUIRE(fused.ooi.size() == staged.ooi.size());
      REQUIRE(fused.obstacles.size() == staged.obstacles.size());
      CHECK(fused.ooi == staged.ooi);
      CHECK(fused.obstacles == staged.obstacles);
      CHECK(fused_stats.ooi == staged_stats.ooi);
      CHECK(fused_stats.obstacles == staged_stats.obstacles);
      CHECK(fused_stats.dropped_beyond_range == staged_stats.dropped_beyond_range);
      if (std::isfinite(range)) CHECK(fused_stats.dropped_beyond_range > 0);
    }
  }
  CHECK_THROWS_AS(unveil::classify_frame(frame, 0), unveil::Error);
  unveil::SegmentParams bad;
  bad.hsv.sat_lo = 300;
  CHECK_THROWS_AS(unveil::classify_frame(frame, 5, bad), unveil::Error);
}

TEST_CASE("stages: classify_frame selects like cvtColor's HSV on every 24-bit colour", "[perception][stages][segment]") {
  // classify_frame computes OpenCV's 8-bit HSV with its own integer arithmetic; segment() calls
  // cvtColor. Over all 2^24 colours (16 frames of 2^20 points) and thresholds that wrap or not,
  // with edges inside every channel's range, both must keep the same points with the same labels.
  unveil::SegmentParams wrap;  // the defaults: hue 170..10 through red
  unveil::SegmentParams plain;
  plain.hsv.hue_lo = 35; plain.hsv.hue_hi = 85; plain.hsv.sat_lo = 1; plain.hsv.sat_hi = 254;
  plain.hsv.val_lo = 1; plain.hsv.val_hi = 254;
  unveil::SegmentParams narrow;
  narrow.hsv.hue_lo = 0; narrow.hsv.hue_hi = 0; narrow.hsv.sat_lo = 128; narrow.hsv.sat_hi = 128;
  narrow.hsv.val_lo = 0; narrow.hsv.val_hi = 255;
  unveil::SegmentParams top;
  top.hsv.hue_lo = 180; top.hsv.hue_hi = 180; top.hsv.sat_lo = 0; top.hsv.sat_hi = 255;
  Cloud frame;
  frame.width = 1u << 20;
  frame.height = 1;
  frame.points.resize(frame.width);
  for (std::uint32_t block = 0; block < 16; ++block) {
    for (std::uint32_t q = 0; q < frame.width; ++q) {
      const std::uint32_t c = (block << 20) | q;  // r g b
      frame.points[q] = pt(0.001f * static_cast<float>(q & 1023), 0.001f * static_cast<float>(q >> 10), 0.4f,
                           static_cast<std::uint8_t>(c >> 16), static_cast<std::uint8_t>((c >> 8) & 255),
                           static_cast<std::uint8_t>(c & 255));
    }
    for (const unveil::SegmentParams* sp : {&wrap, &plain, &narrow, &top}) {
      const unveil::LabeledPoints staged = unveil::split_by_label(unveil::segment(frame, *sp));
      const unveil::LabeledPoints fused = unveil::classify_frame(frame, 1, *sp);
      INFO("block " << block << ", hue " << sp->hsv.hue_lo << ".." << sp->hsv.hue_hi);
      CHECK(fused.ooi == staged.ooi);
      CHECK(fused.obstacles == staged.obstacles);
    }
  }
  // The selected counts are not trivial: the thresholds select something and reject something.
  // (wrap selects red: (255, 0, 0) is H 0, S 255, V 255.)
  Cloud red;
  red.points = {pt(0.1f, 0.0f, 0.4f, 255, 0, 0), pt(0.2f, 0.0f, 0.4f, 0, 255, 0)};
  red.width = 2;
  red.height = 1;
  const unveil::LabeledPoints r = unveil::classify_frame(red, 1, wrap);
  CHECK(r.ooi.size() == 1);
  CHECK(r.obstacles.size() == 1);
}
