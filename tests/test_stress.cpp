// The twist bounds of control/bounds.hpp: derived from eq. (7)-(11) with the clamps, checked
// against the law on cases where they are attained (so they are not vacuous), and the stress run
// of render/stress.hpp on a shorter run (20k random degenerate clouds, every pruning method, and the
// stepper at and around the UR5e's singularities): every twist finite and within the bound.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <vector>

#include "support.hpp"
#include "unveil/control/barrier.hpp"
#include "unveil/control/bounds.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/render/stress.hpp"

using namespace unveil;

namespace {

/// n coincident OOI points at p and m coincident obstacles just in front of p (lever < lever_min),
/// within d_c of the ray (r_hat < r_hat_min): every pair is at both clamps and all w_ij align, so
/// |v_c2 angular| = k n m U / lever_min and |v_c2 linear| = k n m |p| U / lever_min exactly.
void clamped_cloud(const ControlParams& p, const Eigen::Vector3d& p_i, std::size_t n, std::size_t m, Points& ooi,
                   Points& obs) {
  const Eigen::Vector3d d = p_i.normalized();
  const Eigen::Vector3d side = d.unitOrthogonal();
  ooi.assign(n, p_i);
  obs.assign(m, p_i - 0.5 * std::min(p.lever_min, p_i.norm()) * d + 0.5 * p.d_c * side);
}

}  // namespace

TEST_CASE("bounds: U is |u| at r_hat_min and bounds |u| over the whole influence range", "[stress][bounds]") {
  ControlParams p;
  const double U = pair_speed_bound(p);
  CHECK(U == Approx(repulsive_speed(p.r_hat_min, p.d_0)).epsilon(1e-9));
  // |u|(r) decreases on [r_hat_min, d_0): sample it densely, including just above the clamp.
  for (int k = 0; k <= 10000; ++k) {
    const double r = p.r_hat_min + (p.d_0 - p.r_hat_min) * k / 10000.0;
    CHECK(repulsive_speed(r, p.d_0) <= U * (1 + 1e-12));
  }
  CHECK(pair_rotation_bound(p) == Approx(U / p.lever_min));
  // ~ ln(d_0 / (2 r_hat_min)) / r_hat_min for r_hat_min << d_0 (docs/reliability.md).
  p.r_hat_min = 1e-8;
  CHECK(pair_speed_bound(p) == Approx(std::log(p.d_0 / (2 * p.r_hat_min)) / p.r_hat_min).epsilon(1e-3));
  // Invalid parameters have no bound.
  p.r_hat_min = p.d_0;
  CHECK(std::isnan(pair_speed_bound(p)));
}

TEST_CASE("bounds: attained by pairs at both clamps, so the bound is tight", "[stress][bounds]") {
  ControlParams p;
  for (std::size_t n : {1u, 3u, 7u}) {
    for (std::size_t m : {1u, 5u, 40u}) {
      const Eigen::Vector3d p_i(0.1, -0.05, 0.8);
      Points ooi, obs;
      clamped_cloud(p, p_i, n, m, ooi, obs);
      const CloudExtent e = cloud_extent(ooi, obs);
      REQUIRE(e.n == n);
      REQUIRE(e.m == m);
      const TwistBound b = twist_bound(p, e.n, e.m, e.max_ooi_range_m, 0.0);
      for (PruneMethod method : all_prune_methods()) {
        const UnveilResult v = unveil_velocity_pruned(ooi, obs, p, method, 1);
        REQUIRE(v.pairs == n * m);
        REQUIRE(v.r_hat_clamped == n * m);
        REQUIRE(v.lever_clamped == n * m);
        const double ang = v.v_c2.tail<3>().norm() / b.v_c2_angular;
        const double lin = v.v_c2.head<3>().norm() / b.v_c2_linear;
        CHECK(ang <= b.slack);
        CHECK(lin <= b.slack);
        CHECK(ang > 1 - 1e-9);  // attained
        CHECK(lin > 1 - 1e-9);
      }
    }
  }
}

TEST_CASE("bounds: the linear part grows with |p_i| as the bound says, the angular part does not", "[stress][bounds]") {
  ControlParams p;
  for (double range : {1e-6, 1.0, 30.0, 1e3}) {
    Points ooi, obs;
    clamped_cloud(p, Eigen::Vector3d(0.3, 0.2, 1.0).normalized() * range, 2, 3, ooi, obs);
    const UnveilResult v = unveil_velocity_brute(ooi, obs, p);
    const CloudExtent e = cloud_extent(ooi, obs);
    const TwistBound b = twist_bound(p, e.n, e.m, e.max_ooi_range_m, 0.0);
    CHECK(e.max_ooi_range_m == Approx(range));
    CHECK(v.v_c2.allFinite());
    CHECK(v.v_c2.tail<3>().norm() == Approx(b.v_c2_angular).epsilon(1e-9));  // no |p_i| in it
    CHECK(v.v_c2.tail<3>().norm() == Approx(p.k * 6 * pair_rotation_bound(p)).epsilon(1e-9));
    CHECK(v.v_c2.head<3>().norm() == Approx(b.v_c2_linear).epsilon(1e-9));   // k P R W
    CHECK(v.v_c2.head<3>().norm() <= b.v_c2_linear * b.slack);
  }
}

TEST_CASE("bounds: points beyond the 1 km coordinate limit or at the camera centre are rejected", "[stress][bounds]") {
  ControlParams p;
  const double L = unveil::kMaxPointCoordinate;
  CHECK(unveil::is_valid_point(Eigen::Vector3d(L, -L, L)));
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(std::nextafter(L, 2 * L), 0.0, 0.5)));
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(0.5, 0.0, -std::nextafter(L, 2 * L))));
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(0.0, 0.0, 0.0)));
  // Denormal coordinates: |p|^2 underflows to 0 and p / |p| is NaN; such a point is the camera centre.
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(-6.9e-313, -1.96e-311, 1.7e-310)));
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(0.0, 0.0, 0.99e-150)));
  CHECK(unveil::is_valid_point(Eigen::Vector3d(0.0, 0.0, -1e-150)));
  const Eigen::Vector3d tiny(0.0, 1e-150, 0.0);
  CHECK((tiny / tiny.norm()).allFinite());
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(0.0, std::numeric_limits<double>::quiet_NaN(), 1.0)));
  CHECK_FALSE(unveil::is_valid_point(Eigen::Vector3d(0.0, 0.0, std::numeric_limits<double>::infinity())));
  // A clamped cloud at the box corner and the same cloud pushed just past it: the first is counted
  // by every method (the vector validity test of the frustum kernel agrees with is_valid_point()),
  // the second by none, and its twist is zero.
  const Eigen::Vector3d corner(L, L, L);
  Points ooi, obs;
  clamped_cloud(p, corner * (1.0 - 1e-9), 2, 3, ooi, obs);
  CloudExtent e = cloud_extent(ooi, obs);
  REQUIRE(e.n == 2);
  CHECK(e.max_ooi_range_m <= unveil::kMaxPointRange);
  for (PruneMethod method : all_prune_methods()) {
    INFO(unveil::to_string(method));
    const UnveilResult v = unveil_velocity_pruned(ooi, obs, p, method, 1);
    CHECK(v.n == e.n);
    CHECK(v.m == e.m);
    CHECK(v.v_c2.head<3>().norm() <= twist_bound(p, e.n, e.m, unveil::kMaxPointRange, 0.0).v_c2_linear);
  }
  for (auto* set : {&ooi, &obs})
    for (auto& q : *set) q *= 1.0 + 1e-6;  // now beyond: |coordinate| > L for the points at the corner
  e = cloud_extent(ooi, obs);
  CHECK(e.n == 0);
  for (PruneMethod method : all_prune_methods()) {
    INFO(unveil::to_string(method));
    const UnveilResult v = unveil_velocity_pruned(ooi, obs, p, method, 1);
    CHECK(v.n == 0);
    CHECK(v.m == e.m);
    CHECK(v.v_c2.isZero(0.0));
  }
}

TEST_CASE("bounds: v_c1 and u_c parts, and pairs outside the clamps stay well below", "[stress][bounds]") {
  ControlParams p;
  // v_c1 linear is exactly k_p (|p_r|^2 - r^2) |p_r| outside the ROI; angular is at most k_o pi.
  const Eigen::Vector3d p_r(0.0, 0.0, -2.0);  // behind the camera: theta = pi
  const ControlOutput out = control_law(p_r, {}, {}, p);
  const TwistBound b = twist_bound(p, 0, 0, 0.0, p_r.norm());
  CHECK(out.v_c1.head<3>().norm() == Approx(b.v_c1_linear).epsilon(1e-12));
  CHECK(out.v_c1.tail<3>().norm() == Approx(b.v_c1_angular).epsilon(1e-12));
  CHECK(b.v_c2_angular == 0.0);
  CHECK(b.v_c2_linear == 0.0);
  // An obstacle at r_hat = d_0 / 2 and a long lever arm contributes a small fraction of W.
  const Eigen::Vector3d p_i(0, 0, 1), p_o(p.d_c + 0.5 * p.d_0, 0, 0.5);
  const PairTerms t = pair_terms(p_i, p_o, p);
  REQUIRE(t.contributes);
  CHECK(t.w.norm() < 1e-3 * pair_rotation_bound(p));
}

TEST_CASE("stress: 20k random degenerate clouds and 20k stepper steps stay finite and bounded", "[stress]") {
  StressConfig cfg;
  cfg.clouds = 20000;
  cfg.steps = 20000;
  cfg.seed = 7;
  const StressReport r = run_stress(cfg);
  INFO(r.law.first_violation);
  INFO(r.stepper.first_violation);
  REQUIRE(r.ok());
  CHECK(r.law.evaluations > 3 * 20000);  // brute, pruned brute, frustum; kdtree on every 8th
  CHECK(r.law.non_finite == 0);
  CHECK(r.law.violations == 0);
  CHECK(r.law.pair_mismatches == 0);
  // The degenerate kinds were all generated.
  CHECK(r.scale_kinds[1] > 1000);  // tiny, 1e-9
  CHECK(r.scale_kinds[2] > 1000);  // huge, x300
  CHECK(r.scale_kinds[4] > 1000);  // beyond the limit, 1e6
  CHECK(r.invalid_points > 1000);
  CHECK(r.empty > 1000);
  // The worst ratio is 1 to rounding: the random clouds reach the bound too (coincident clamped
  // pairs). Above 1 only by the code's cancellation in d_0^2 - (d_0 - r)^2, ~eps d_0 / r_hat_min
  // (up to ~1e-7 for r_hat_min = 1e-9 d_0); each case was checked against its own slack.
  for (double m : {r.law.v_c2_angular, r.law.v_c2_linear, r.law.u_c_angular, r.law.u_c_linear}) {
    CHECK(m <= 1.0 + 1e-6);
    CHECK(m >= 1.0 - 1e-6);
  }
  CHECK(r.law.v_c2_angular_pairs > 0.5);
  const StressStepStats& s = r.stepper;
  CHECK(s.steps == 20000);
  CHECK(s.non_finite == 0);
  CHECK(s.speed_violations == 0);
  CHECK(s.position_violations == 0);
  CHECK(s.gain_violations == 0);
  CHECK(s.max_speed_ratio <= 1.0 + 1e-12);
  CHECK(s.max_speed_ratio > 0.999);  // the huge twists are scaled to the limit
  CHECK(s.max_sigma_exact < 1e-9);   // the configurations are singular
  CHECK(s.near_singular > 10000);
}

TEST_CASE("stress: `unveil stress --json` reports what run_stress returns", "[stress][cli]") {
  StressConfig cfg;
  cfg.clouds = 300;
  cfg.steps = 300;
  cfg.seed = 3;
  cfg.kdtree_every = 2;
  std::vector<long> cases;
  const StressReport r = run_stress(cfg, [&](long i, const StressCase&) { cases.push_back(i); });
  REQUIRE(cases.size() == 300);
  CHECK(cases.back() == 299);
  const auto out = test::run_unveil("stress --clouds 300 --steps 300 --seed 3 --kdtree-every 2 --json");
  INFO(out.err);
  REQUIRE(out.exit_code == (r.ok() ? 0 : 1));
  const auto j = nlohmann::json::parse(out.out);
  CHECK(j["ok"].get<bool>() == r.ok());
  CHECK(j["clouds"].get<long>() == 300);
  CHECK(j["evaluations"].get<long>() == r.law.evaluations);
  CHECK(j["kdtree_skipped"].get<long>() == r.kdtree_skipped);
  CHECK(j["invalid_points"].get<long>() == r.invalid_points);
  CHECK(j["scales"]["beyond_limit_1e6"].get<long>() == r.scale_kinds[4]);
  CHECK(j["max_ratio"]["v_c2_linear"].get<double>() == r.law.v_c2_linear);
  CHECK(j["stepper"]["max_gain_ratio"].get<double>() == r.stepper.max_gain_ratio);
  CHECK(j["stepper"]["near_singularity"].get<long>() == r.stepper.near_singular);
}
