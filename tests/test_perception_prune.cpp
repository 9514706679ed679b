// Every pruning method against the brute-force oracle unveil_velocity_brute() (eq. (10)-(11) over
// all n m pairs): the same n, m, pair count and clamp counts, v_c2 within 1e-12 relative; the
// frustum method on every instruction set this CPU runs (UNVEIL_SIMD).
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>

#include "support.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/core/error.hpp"
#include "unveil/bench/bench.hpp"
#include "unveil/control/prune.hpp"

using unveil::ControlParams;
using unveil::Points;
using unveil::PruneMethod;

namespace {

void check_same(const unveil::UnveilResult& oracle, const unveil::UnveilResult& r, bool bitwise) {
  CHECK(r.n == oracle.n);
  CHECK(r.m == oracle.m);
  CHECK(r.pairs == oracle.pairs);
  CHECK(r.r_hat_clamped == oracle.r_hat_clamped);
  CHECK(r.lever_clamped == oracle.lever_clamped);
  const double scale = oracle.v_c2.norm();
  const double err = (r.v_c2 - oracle.v_c2).norm();
  INFO("|v_c2| = " << scale << ", |difference| = " << err);
  CHECK(err <= 1e-12 * scale);
  if (bitwise) CHECK((r.v_c2.array() == oracle.v_c2.array()).all());
}

/// The instruction sets of the frustum kernel this CPU runs (baseline always; AVX2, AVX-512 when
/// present), so that each is checked against the oracle here.
std::vector<unveil::SimdPath> runnable_paths() {
  std::vector<unveil::SimdPath> out;
  for (unveil::SimdPath s : unveil::all_simd_paths())
    if (unveil::simd_supported(s)) out.push_back(s);
  return out;
}

/// The frustum method forced onto instruction set `s` (UNVEIL_SIMD, read at each call).
unveil::UnveilResult frustum_on(unveil::SimdPath s, const Points& ooi, const Points& obs, const ControlParams& p,
                                int threads) {
  setenv("UNVEIL_SIMD", unveil::to_string(s).c_str(), 1);
  const unveil::UnveilResult r = unveil::unveil_velocity_pruned(ooi, obs, p, PruneMethod::frustum, threads);
  unsetenv("UNVEIL_SIMD");
  return r;
}

void check_all(const Points& ooi, const Points& obs, const ControlParams& p, std::size_t min_pairs = 1) {
  const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(ooi, obs, p);
  CHECK(oracle.pairs >= min_pairs);
  for (PruneMethod m : unveil::all_prune_methods())
    for (int threads : {1, 2}) {
      INFO("method " << unveil::to_string(m) << ", " << threads << " threads");
      check_same(oracle, unveil::unveil_velocity_pruned(ooi, obs, p, m, threads), m == PruneMethod::brute ||
                                                                                      m == PruneMethod::kdtree);
    }
  for (unveil::SimdPath s : runnable_paths())
    for (int threads : {1, 2}) {
      INFO("frustum, " << unveil::to_string(s) << ", " << threads << " threads");
      check_same(oracle, frustum_on(s, ooi, obs, p, threads), false);
    }
}

}  // namespace

TEST_CASE("prune: method names", "[perception][prune]") {
  for (PruneMethod m : unveil::all_prune_methods()) CHECK(unveil::parse_prune_method(unveil::to_string(m)) == m);
  CHECK(unveil::kFastestPrune == PruneMethod::frustum);
  CHECK_THROWS_AS(unveil::parse_prune_method("octree"), unveil::Error);
}

TEST_CASE("prune: UNVEIL_SIMD picks the frustum kernel's instruction set", "[perception][prune]") {
  CHECK(unveil::simd_supported(unveil::SimdPath::baseline));
  unsetenv("UNVEIL_SIMD");
  const unveil::SimdPath best = runnable_paths().back();  // auto: the widest this CPU runs
  CHECK(unveil::simd_path() == best);
  for (const char* text : {"auto", ""}) {
    setenv("UNVEIL_SIMD", text, 1);
    CHECK(unveil::simd_path() == best);
  }
  for (unveil::SimdPath s : unveil::all_simd_paths()) {
    setenv("UNVEIL_SIMD", unveil::to_string(s).c_str(), 1);
    if (unveil::simd_supported(s)) CHECK(unveil::simd_path() == s);
    else CHECK_THROWS_AS(unveil::simd_path(), unveil::Error);  // a path the CPU lacks is refused
  }
  std::mt19937 rng(5);
  const Points some = test::random_points(rng, 10, {-0.1, -0.1, 0.3}, {0.1, 0.1, 0.4});
  for (const char* text : {"sse9", "AVX2", "avx2 "}) {
    INFO("UNVEIL_SIMD=" << text);
    setenv("UNVEIL_SIMD", text, 1);
    CHECK_THROWS_WITH(unveil::simd_path(), Catch::Contains("not one of auto, avx512, avx2, baseline"));
    CHECK_THROWS_AS(unveil::unveil_velocity_pruned(some, some, {}, PruneMethod::frustum), unveil::Error);
  }
  unsetenv("UNVEIL_SIMD");
}

TEST_CASE("prune: random clouds in front of the camera", "[perception][prune]") {
  std::mt19937 rng(42);
  ControlParams p;
  p.d_c = 0.005;
  p.d_0 = 0.03;  // a wide influence: many pairs
  for (int trial = 0; trial < 6; ++trial) {
    INFO("trial " << trial);
    const Points ooi = test::random_points(rng, 150, {-0.05, -0.1, 0.35}, {0.05, 0.1, 0.45});
    const Points obs = test::random_points(rng, 4000, {-0.3, -0.3, 0.1}, {0.3, 0.3, 0.8});
    check_all(ooi, obs, p, 10);
  }
}

TEST_CASE("prune: the paper's experimental parameters on a dense cloud", "[perception][prune]") {
  std::mt19937 rng(7);
  const ControlParams p;  // d_c = 1e-3, d_0 = 0.01
  const Points ooi = test::random_points(rng, 200, {-0.02, -0.05, 0.38}, {0.02, 0.05, 0.42});
  const Points obs = test::random_points(rng, 30000, {-0.1, -0.1, 0.2}, {0.1, 0.1, 0.5});
  check_all(ooi, obs, p, 10);
}

TEST_CASE("prune: degenerate geometry everywhere around the camera", "[perception][prune]") {
  std::mt19937 rng(9);
  ControlParams p;
  p.d_c = 0.01;
  p.d_0 = 0.05;
  // Rays in every direction (behind and beside the camera: the "odd" rays of the frustum method),
  // obstacles in every direction including very near the camera (the near list).
  Points ooi = test::random_points(rng, 120, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
  Points obs = test::random_points(rng, 3000, {-0.6, -0.6, -0.6}, {0.6, 0.6, 0.6});
  const Points near = test::random_points(rng, 300, {-0.03, -0.03, -0.03}, {0.03, 0.03, 0.03});
  obs.insert(obs.end(), near.begin(), near.end());
  // Obstacles exactly on rays, at their ends, just past them, and duplicates.
  for (std::size_t i = 0; i < 30; ++i) {
    const Eigen::Vector3d& q = ooi[i];
    obs.push_back(0.5 * q);
    obs.push_back(q);
    obs.push_back(1.0001 * q);
    obs.push_back(0.999 * q + Eigen::Vector3d(0.0, 0.001, 0.0));
    obs.push_back(0.999 * q + Eigen::Vector3d(0.0, 0.001, 0.0));
  }
  // Invalid points on both sides.
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  ooi.emplace_back(0, 0, 0);
  ooi.emplace_back(nan, 0, 1);
  obs.emplace_back(0, 0, 0);
  obs.emplace_back(0, inf, 1);
  obs.emplace_back(nan, nan, nan);
  check_all(ooi, obs, p, 100);
}

TEST_CASE("prune: empty inputs", "[perception][prune]") {
  std::mt19937 rng(1);
  const Points some = test::random_points(rng, 10, {-0.1, -0.1, 0.3}, {0.1, 0.1, 0.4});
  for (PruneMethod m : unveil::all_prune_methods()) {
    const auto a = unveil::unveil_velocity_pruned({}, some, {}, m);
    CHECK(a.n == 0);
    CHECK(a.m == 10);
    CHECK(a.v_c2.isZero());
    const auto b = unveil::unveil_velocity_pruned(some, {}, {}, m);
    CHECK(b.n == 10);
    CHECK(b.pairs == 0);
    CHECK(b.v_c2.isZero());
  }
}

TEST_CASE("prune: a rendered vine frame, 5x undersampled and segmented", "[perception][prune][vine]") {
  const unveil::BenchFrame f = unveil::render_occluded_frame(1, 0.4);
  const unveil::Cloud labeled = unveil::segment(unveil::undersample(f.full, 5));
  const unveil::LabeledPoints pts = unveil::split_by_label(labeled);
  REQUIRE(pts.ooi.size() > 20);
  REQUIRE(pts.obstacles.size() > 10000);
  const ControlParams p;
  // The oracle on all points; only obstacles nearer than the farthest OOI point (+ reach) can pair,
  // which the pruned methods do not know.
  const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(pts.ooi, pts.obstacles, p);
  CHECK(oracle.pairs > 0);
  for (PruneMethod m : unveil::all_prune_methods()) {
    INFO("method " << unveil::to_string(m));
    check_same(oracle, unveil::unveil_velocity_pruned(pts.ooi, pts.obstacles, p, m, 2), m != PruneMethod::frustum);
  }
  for (unveil::SimdPath s : runnable_paths()) {
    INFO("frustum, " << unveil::to_string(s));
    check_same(oracle, frustum_on(s, pts.ooi, pts.obstacles, p, 2), false);
  }
  // The in-code per-frame pipeline gives the same twist.
  const unveil::ControlOutput out = unveil::frame_pipeline(f.full, f.p_r, 5, {}, p, unveil::kFastestPrune, 2);
  CHECK(out.pairs == oracle.pairs);
  CHECK((out.v_c2 - oracle.v_c2).norm() <= 1e-12 * oracle.v_c2.norm());
}

TEST_CASE("prune: a tiny r_hat_min clamp stays finite in every method", "[perception][prune]") {
  // With r_hat_min = 1e-19 (valid: positive and below d_0), d_0^2 - (d_0 - r)^2 lost every digit
  // to cancellation and the barrier of eq. (7) became NaN; r (2 d_0 - r) keeps it finite.
  std::mt19937 rng(3);
  ControlParams p;
  p.d_c = 0.005;
  p.r_hat_min = 1e-19;
  REQUIRE(p.validate().empty());
  const Points ooi = test::random_points(rng, 60, {-0.05, -0.1, 0.35}, {0.05, 0.1, 0.45});
  const Points obs = test::random_points(rng, 3000, {-0.2, -0.2, 0.1}, {0.2, 0.2, 0.6});
  const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(ooi, obs, p);
  REQUIRE(oracle.r_hat_clamped > 0);  // some pairs sit at the clamp
  CHECK(oracle.v_c2.allFinite());
  check_all(ooi, obs, p, 10);
}

TEST_CASE("prune: obstacles at the ends of the segment decide like the oracle", "[perception][prune]") {
  // An obstacle exactly at p_i (or at the camera end) puts s = d'p_o at |p_i| (or 0) up to rounding:
  // eq. (9)'s (0, |p_i|) is then decided by the last bit, which a vectorised dot product may round
  // differently; the pruned methods must still find exactly the oracle's pairs.
  std::mt19937 rng(11);
  ControlParams p;
  p.d_c = 2e-4;
  p.d_0 = 0.006;
  for (int trial = 0; trial < 40; ++trial) {
    const Points ooi = test::random_points(rng, 1, {-0.3, -0.3, 0.2}, {0.3, 0.3, 1.5});
    Points obs = ooi;                                          // coincident with p_i
    obs.push_back(ooi[0] * 1e-13);                             // next to the camera, on the ray
    obs.push_back(ooi[0] * (1.0 - 1e-16));
    const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(ooi, obs, p);
    auto check = [&](const unveil::UnveilResult& r) {
      CHECK(r.pairs == oracle.pairs);
      CHECK(r.lever_clamped == oracle.lever_clamped);
      CHECK((r.v_c2 - oracle.v_c2).norm() <= 1e-12 * oracle.v_c2.norm());
    };
    for (PruneMethod m : unveil::all_prune_methods()) {
      INFO("trial " << trial << ", method " << unveil::to_string(m));
      check(unveil::unveil_velocity_pruned(ooi, obs, p, m, 1));
    }
    for (unveil::SimdPath s : runnable_paths()) {
      INFO("trial " << trial << ", frustum, " << unveil::to_string(s));
      check(frustum_on(s, ooi, obs, p, 1));
    }
  }
}

TEST_CASE("prune: obstacles exactly on the ray between its ends stay finite and match the oracle",
          "[perception][prune]") {
  // An obstacle on the ray (distance ~0 or exactly 0, not near either end) takes pair_terms()' fallback
  // direction; the frustum kernel redoes it exactly and must leave nothing of it, not even 0 / 0,
  // in its vector pass. Other obstacles beside the rays keep v_c2 non-zero.
  std::mt19937 rng(23);
  const ControlParams p;
  for (int trial = 0; trial < 20; ++trial) {
    Points ooi = test::random_points(rng, 12, {-0.05, -0.05, 0.3}, {0.05, 0.05, 0.5});
    ooi.emplace_back(0.0, 0.0, 0.3 + 0.01 * trial);  // on the optical axis: distance exactly 0 below
    Points obs = test::random_points(rng, 300, {-0.06, -0.06, 0.1}, {0.06, 0.06, 0.5});
    for (const Eigen::Vector3d& q : ooi)
      for (double t : {0.25, 0.5, 0.75}) obs.push_back(t * q);  // on the ray, s = t |p_i|
    const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(ooi, obs, p);
    REQUIRE(oracle.v_c2.allFinite());
    REQUIRE(oracle.pairs >= 3 * ooi.size());
    for (PruneMethod m : unveil::all_prune_methods())
      for (int threads : {1, 2}) {
        INFO("trial " << trial << ", method " << unveil::to_string(m) << ", " << threads << " threads");
        const unveil::UnveilResult r = unveil::unveil_velocity_pruned(ooi, obs, p, m, threads);
        CHECK(r.v_c2.allFinite());
        check_same(oracle, r, m != PruneMethod::frustum);
      }
    for (unveil::SimdPath s : runnable_paths()) {
      INFO("trial " << trial << ", frustum, " << unveil::to_string(s));
      const unveil::UnveilResult r = frustum_on(s, ooi, obs, p, 2);
      CHECK(r.v_c2.allFinite());
      check_same(oracle, r, false);
    }
  }
}

TEST_CASE("prune: a ray far longer than the barrier's reach does not run a search per ball", "[perception][prune]") {
  // |p_i| = 1 km (the largest accepted, kMaxPointCoordinate) against d_c + d_0 = 11 mm would
  // cover the segment with ~9e4 KD-tree balls; with fewer obstacles than balls the kdtree method
  // tests every obstacle instead.
  ControlParams p;
  const Points ooi = {Eigen::Vector3d(1e2, -2e2, 9.7e2)};
  const Eigen::Vector3d d = ooi[0].normalized();
  Points obs;
  for (int j = 1; j <= 49; ++j) obs.push_back(d * (20.0 * j) + Eigen::Vector3d(0.0, 0.004 * (j % 3), 0.0));
  const auto t0 = std::chrono::steady_clock::now();
  const unveil::UnveilResult r = unveil::unveil_velocity_pruned(ooi, obs, p, PruneMethod::kdtree, 1);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(s < 2.0);
  const unveil::UnveilResult oracle = unveil::unveil_velocity_brute(ooi, obs, p);
  CHECK(oracle.pairs > 0);
  CHECK(r.pairs == oracle.pairs);
  CHECK((r.v_c2 - oracle.v_c2).norm() <= 1e-12 * oracle.v_c2.norm());
}
