// The per-pair terms, eq. (5)-(9).
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "unveil/control/barrier.hpp"

using unveil::ControlParams;
using V3 = Eigen::Vector3d;

TEST_CASE("p_hat of eq. (5) in its three cases", "[control][barrier]") {
  const V3 p_i(0, 0, 1);
  CHECK(unveil::nearest_ray_point(p_i, V3(0.1, 0, 0.5)).isApprox(V3(0, 0, 0.5)));
  CHECK(unveil::nearest_ray_point(p_i, V3(0.1, 0, -0.2)).isZero(0));   // behind the camera
  CHECK(unveil::nearest_ray_point(p_i, V3(0.1, 0, 2.0)) == p_i);        // beyond p_i
  CHECK(unveil::nearest_ray_point(V3(1, 1, 0), V3(1, 0, 0)).isApprox(V3(0.5, 0.5, 0)));
}

TEST_CASE("V of eq. (6) and |u| of eq. (7)-(8) worked out by hand", "[control][barrier]") {
  // d_0 = 0.01, r_hat = 0.005: d_0^2 / (d_0^2 - (d_0 - r)^2) = 1e-4 / 7.5e-5 = 4/3.
  const double l = std::log(4.0 / 3.0);
  CHECK(unveil::barrier_potential(0.005, 0.01) == Approx(0.5 * l * l).epsilon(1e-13));
  CHECK(unveil::repulsive_speed(0.005, 0.01) == Approx(2.0 / 7.5e-5 * l * 0.005).epsilon(1e-13));
  CHECK(unveil::barrier_potential(0.01, 0.01) == 0.0);
  CHECK(unveil::barrier_potential(0.02, 0.01) == 0.0);
  CHECK(unveil::repulsive_speed(0.01, 0.01) == 0.0);
  // V decreases in r_hat and grows without bound as r_hat -> 0 (Fig. 3)
  CHECK(unveil::barrier_potential(1e-3, 0.01) > unveil::barrier_potential(2e-3, 0.01));
  CHECK(unveil::barrier_potential(1e-9, 0.01) > 50.0);
}

TEST_CASE("w_ij of eq. (9) for one pair worked out by hand", "[control][barrier]") {
  ControlParams p;  // d_c = 1e-3, d_0 = 1e-2
  // OOI point 1 m ahead, obstacle 4 mm right of the ray at 0.5 m: p_hat = (0,0,0.5),
  // r_hat = 0.004 - 0.001 = 0.003, u along -x with |u| = 2 (d_0 - r)/(d_0^2 - (d_0 - r)^2) ln(...).
  const auto t = unveil::pair_terms(V3(0, 0, 1), V3(0.004, 0, 0.5), p);
  const double den = 1e-4 - 0.007 * 0.007;
  const double speed = 2.0 * 0.007 / den * std::log(1e-4 / den);
  REQUIRE(t.contributes);
  CHECK(t.r_hat == Approx(0.003).epsilon(1e-12));
  CHECK(t.u.isApprox(V3(-speed, 0, 0), 1e-13));
  // w = S(p_hat - p_i) u / |p_hat - p_i|^2 = (0,0,-0.5) x (-speed,0,0) / 0.25 = (0, 2 speed, 0)
  CHECK(t.w.isApprox(V3(0, 2 * speed, 0), 1e-13));
  CHECK_FALSE(t.r_hat_clamped);
  CHECK_FALSE(t.lever_clamped);
}

TEST_CASE("a pair contributes only with its projection inside (0, |p_i|) and r_hat < d_0", "[control][barrier]") {
  ControlParams p;
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 1), V3(0.004, 0, -0.1), p).contributes);  // behind camera
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 1), V3(0.004, 0, 1.1), p).contributes);   // behind p_i
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 1), V3(0.0111, 0, 0.5), p).contributes);  // r_hat >= d_0
  CHECK(unveil::pair_terms(V3(0, 0, 1), V3(0.0109, 0, 0.5), p).contributes);
}

TEST_CASE("u equals minus the gradient of V with respect to p_hat (finite differences)", "[control][barrier][fd]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ControlParams p;
  p.d_c = 0.05;
  p.d_0 = 0.2;
  p.r_hat_min = 1e-6;
  int checked = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const V3 p_o(u(rng), u(rng), u(rng));
    const V3 p_hat = p_o + (0.06 + 0.17 * (0.5 + 0.5 * u(rng))) * V3(u(rng), u(rng), u(rng)).normalized();
    const double r_hat = (p_hat - p_o).norm() - p.d_c;
    if (!(r_hat > 1e-3 && r_hat < p.d_0 - 1e-3)) continue;
    // u of eq. (7)-(8) written through the library: |u| along (p_hat - p_o)/|p_hat - p_o|
    const V3 u_lib = unveil::repulsive_speed(r_hat, p.d_0) * (p_hat - p_o).normalized();
    auto V = [&](const V3& x) { return unveil::barrier_potential((x - p_o).norm() - p.d_c, p.d_0); };
    V3 grad;
    const double h = 1e-7;
    for (int a = 0; a < 3; ++a) {
      V3 e = V3::Zero();
      e(a) = h;
      grad(a) = (V(p_hat + e) - V(p_hat - e)) / (2 * h);
    }
    CHECK((u_lib + grad).norm() <= 1e-5 * std::max(1.0, u_lib.norm()));
    ++checked;
  }
  CHECK(checked > 100);
}

TEST_CASE("degenerate pairs give finite, documented terms", "[control][barrier][degenerate]") {
  ControlParams p;
  // obstacle exactly on the ray: pushed along the documented normal (camera x projected off the ray)
  const auto on_ray = unveil::pair_terms(V3(0, 0, 1), V3(0, 0, 0.5), p);
  REQUIRE(on_ray.contributes);
  CHECK(on_ray.r_hat_clamped);
  CHECK(on_ray.u.allFinite());
  CHECK(on_ray.u.normalized().isApprox(V3(1, 0, 0)));
  CHECK(on_ray.w.allFinite());
  // r_hat <= 0: an obstacle point closer than d_c to the ray (the raw formula is NaN there)
  const auto inside = unveil::pair_terms(V3(0, 0, 1), V3(0.0004, 0, 0.5), p);
  REQUIRE(inside.contributes);
  CHECK(inside.r_hat < 0);
  CHECK(inside.r_hat_clamped);
  CHECK(inside.u.norm() == Approx(unveil::repulsive_speed(p.r_hat_min, p.d_0)));
  CHECK(std::isnan(unveil::repulsive_speed(-0.0006, p.d_0)));  // why the clamp exists
  // projection next to p_i: lever arm below lever_min, |w| = |u| / lever_min
  const auto near_pi = unveil::pair_terms(V3(0, 0, 1), V3(0.005, 0, 0.99999), p);
  REQUIRE(near_pi.contributes);
  CHECK(near_pi.lever_clamped);
  CHECK(near_pi.w.norm() == Approx(near_pi.u.norm() / p.lever_min).epsilon(1e-9));
  // invalid points are neither OOI nor obstacle points
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 0), V3(0.004, 0, 0.5), p).contributes);
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 1), V3(0, 0, 0), p).contributes);
  CHECK_FALSE(unveil::pair_terms(V3(NAN, 0, 1), V3(0.004, 0, 0.5), p).contributes);
  CHECK_FALSE(unveil::pair_terms(V3(0, 0, 1), V3(INFINITY, 0, 0.5), p).contributes);
}
