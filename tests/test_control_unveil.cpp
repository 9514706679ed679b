// v_c2 of eq. (10)-(11) and u_c of eq. (1), against the independent oracle and the paper's claims.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "oracle.hpp"
#include "support.hpp"
#include "unveil/control/barrier.hpp"
#include "unveil/control/unveil.hpp"

using unveil::ControlParams;
using unveil::Points;
using unveil::Twist;
using V3 = Eigen::Vector3d;

namespace {
// OOI points about 1 m ahead, obstacles in front of them, spread so that many rays pass close.
struct Scene { Points ooi, obs; };
Scene random_scene(std::mt19937& rng, std::size_t n, std::size_t m, double spread) {
  Scene s;
  s.ooi = test::random_points(rng, n, V3(-0.05, -0.05, 0.9), V3(0.05, 0.05, 1.1));
  s.obs = test::random_points(rng, m, V3(-spread, -spread, 0.2), V3(spread, spread, 1.2));
  return s;
}
ControlParams random_params(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ControlParams p;
  p.d_c = std::pow(10.0, -4 + 2.5 * u(rng));          // 1e-4 .. 3e-2 m
  p.d_0 = std::pow(10.0, -2.5 + 2 * u(rng));          // 3e-3 .. 0.3 m
  p.k = std::pow(10.0, -2 + 2 * u(rng));
  p.k_p = 0.5 + 10 * u(rng);
  p.k_o = 0.5 + 10 * u(rng);
  p.roi_radius = 0.05 + u(rng);
  p.r_hat_min = p.d_0 * (0.001 + 0.04 * u(rng));
  p.lever_min = 1e-4 + 1e-3 * u(rng);
  return p;
}
double rel_err(const Twist& a, const Twist& b) { return (a - b).norm() / std::max(b.norm(), 1e-300); }

double total_potential(const Points& ooi, const Points& obs, const ControlParams& p) {
  double V = 0;
  for (const auto& pi : ooi)
    for (const auto& po : obs) {
      const auto t = unveil::pair_terms(pi, po, p);
      if (t.contributes) V += unveil::barrier_potential(t.r_hat, p.d_0);
    }
  return V;
}
// Points fixed in the world, seen from a camera moving with body twist xi for time dt (first order).
Points moved(const Points& pts, const Twist& xi, double dt) {
  Points out;
  for (const auto& p : pts) out.push_back(p - (xi.head<3>() + xi.tail<3>().cross(p)) * dt);
  return out;
}
}  // namespace

TEST_CASE("v_c2 agrees with the oracle on random clouds and random parameters", "[control][unveil][oracle]") {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> count(1, 300);
  std::uniform_real_distribution<double> spread(0.02, 0.3);
  std::size_t with_pairs = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const ControlParams p = random_params(rng);
    REQUIRE(p.validate().empty());
    const Scene s = random_scene(rng, count(rng), count(rng), spread(rng));
    const auto lib = unveil::unveil_velocity_brute(s.ooi, s.obs, p);
    const auto ref = oracle::v_c2(s.ooi, s.obs, p);
    CHECK(lib.n == ref.n);
    CHECK(lib.m == ref.m);
    CHECK(lib.pairs == ref.pairs);
    if (ref.pairs > 0) {
      ++with_pairs;
      CHECK(rel_err(lib.v_c2, ref.v) < 1e-9);
    } else {
      CHECK(lib.v_c2.isZero(0));
    }
  }
  CHECK(with_pairs > 200);  // the generator really exercises the barrier
}

TEST_CASE("u_c = v_c1 + v_c2 (eq. 1) agrees with the oracle", "[control][unveil][oracle]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 100; ++trial) {
    const ControlParams p = random_params(rng);
    const Scene s = random_scene(rng, 50, 200, 0.1);
    const V3 p_r(u(rng), u(rng), 1.0 + u(rng));
    const auto out = unveil::control_law(p_r, s.ooi, s.obs, p);
    const Twist ref = oracle::v_c1(p_r, p) + oracle::v_c2(s.ooi, s.obs, p).v;
    CHECK(rel_err(out.u_c, ref) < 1e-9);
    CHECK(out.u_c == out.v_c1 + out.v_c2);
  }
}

TEST_CASE("v_c2 is zero with no OOI point and with obstacles outside the influence distance", "[control][unveil]") {
  ControlParams p;
  std::mt19937 rng(1);
  const Points obs = test::random_points(rng, 100, V3(-0.1, -0.1, 0.2), V3(0.1, 0.1, 0.8));
  const auto none = unveil::unveil_velocity_brute({}, obs, p);
  CHECK(none.v_c2.isZero(0));
  CHECK(none.n == 0);
  CHECK(none.m == 100);
  // only invalid OOI points: still n = 0
  const auto invalid = unveil::unveil_velocity_brute({V3::Zero(), V3(NAN, 0, 1)}, obs, p);
  CHECK(invalid.v_c2.isZero(0));
  CHECK(invalid.n == 0);
  // obstacles at least d_c + d_0 from the ray x = y = 0
  Points far;
  for (int j = 0; j < 50; ++j) far.emplace_back(0.0111 + 0.001 * j, 0.0, 0.1 + 0.01 * j);
  const auto out = unveil::unveil_velocity_brute({V3(0, 0, 1)}, far, p);
  CHECK(out.pairs == 0);
  CHECK(out.v_c2.isZero(0));
}

TEST_CASE("the linear part of each per-point term is orthogonal to p_i", "[control][unveil]") {
  std::mt19937 rng(3);
  ControlParams p;
  p.d_0 = 0.05;
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s = random_scene(rng, 1, 100, 0.1);
    const auto out = unveil::unveil_velocity_brute(s.ooi, s.obs, p);
    if (out.pairs == 0) continue;
    const V3 v = out.v_c2.head<3>();
    CHECK(std::abs(v.dot(s.ooi[0])) <= 1e-12 * v.norm() * s.ooi[0].norm());
    // and the motion is a rotation about p_i: p_i does not move in the camera frame
    const V3 p_dot = -(v + out.v_c2.tail<3>().cross(s.ooi[0]));
    CHECK(p_dot.norm() <= 1e-12 * v.norm());
  }
}

TEST_CASE("V does not increase along the motion v_c2 commands (V_dot <= 0)", "[control][unveil][vdot]") {
  std::mt19937 rng(8);
  ControlParams p;
  p.d_c = 0.005;
  p.d_0 = 0.05;
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // one OOI point and one obstacle near its ray, not clamped: the paper's claim is per pair
    // (with several obstacles at different depths the superposed rotation can raise one V_ij).
    const Scene s = random_scene(rng, 1, 1, 0.06);
    const auto out = unveil::unveil_velocity_brute(s.ooi, s.obs, p);
    if (out.pairs == 0 || out.r_hat_clamped > 0 || out.lever_clamped > 0) continue;
    const double dt = 1e-6 / std::max(1.0, out.v_c2.norm());
    const double V_plus = total_potential(moved(s.ooi, out.v_c2, dt), moved(s.obs, out.v_c2, dt), p);
    const double V_minus = total_potential(moved(s.ooi, out.v_c2, -dt), moved(s.obs, out.v_c2, -dt), p);
    const double V_dot = (V_plus - V_minus) / (2 * dt);
    CHECK(V_dot < 0.0);
    ++checked;
  }
  CHECK(checked > 50);
}

TEST_CASE("degenerate inputs give finite twists", "[control][unveil][degenerate]") {
  ControlParams p;
  const Points ooi = {V3(0, 0, 1), V3::Zero(), V3(NAN, 1, 1), V3(0.001, 0, 0.5), V3(1e-9, 0, 1e-9)};
  const Points obs = {V3(0, 0, 0.5),          // exactly on a ray
                      V3(0.0002, 0, 0.3),     // within d_c of a ray (r_hat < 0)
                      V3(0.003, 0, 0.999999), // projection next to p_i
                      V3(0, 0, 1),            // coincident with an OOI point
                      V3::Zero(), V3(INFINITY, 0, 1), V3(0.0005, 0, 0.25)};
  const V3 rois[] = {V3::Zero(), V3(0, 0, 1), V3(0, 0, -1), V3(1e-12, 0, 0), V3(5, 5, 5)};
  for (const auto& p_r : rois) {
    const auto out = unveil::control_law(p_r, ooi, obs, p);
    CHECK(out.u_c.allFinite());
    CHECK(out.n == 3);
    CHECK(out.m == 5);
    CHECK(out.pairs > 0);
  }
}
