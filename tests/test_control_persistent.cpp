// The persistent-unveil additions (control/persistent.hpp): the OOI memory, the normalised field,
// the stand-off and the clearance, each against what its definition says.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "unveil/control/persistent.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/io/config.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/robot/two_rate_loop.hpp"
#include "unveil/robot/ur5e.hpp"
#include "support.hpp"

using unveil::DepthView;
using unveil::OoiMemory;
using unveil::PersistentParams;
using unveil::Points;
using V3 = Eigen::Vector3d;

namespace {
// A depth image of a flat surface at depth z everywhere, for a camera with fx = fy = 100.
DepthView flat_depth(float z) {
  DepthView d;
  d.width = 64;
  d.height = 48;
  d.fx = d.fy = 100.0;
  d.cx = 32.0;
  d.cy = 24.0;
  d.z.assign(static_cast<std::size_t>(d.width * d.height), z);
  return d;
}
// A square grid of obstacle points at depth z, x in [x0, x1], y in [y0, y1], spacing h.
Points plate(double x0, double x1, double y0, double y1, double z, double h) {
  Points p;
  for (double x = x0; x <= x1 + 1e-12; x += h)
    for (double y = y0; y <= y1 + 1e-12; y += h) p.emplace_back(x, y, z);
  return p;
}
// Samples per steradian of a grid of spacing h at depth z: (z / h)^2.
double sps(double z, double h) { return (z / h) * (z / h); }
}  // namespace

TEST_CASE("OOI memory keeps a point hidden behind an obstacle and drops one that frames see through",
          "[control][persistent][memory]") {
  PersistentParams p;
  p.memory_voxel = 0.01;
  p.memory_contradictions = 3;
  OoiMemory mem(p);
  const Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  const Points stalk = {V3(0.0, 0.0, 0.4), V3(0.0, 0.03, 0.4)};  // two voxels, on the optical axis
  mem.update(stalk, T_world_cam, nullptr, 0);
  REQUIRE(mem.size() == 2);
  REQUIRE(mem.seen_last() == 2);

  // Hidden: a leaf in front (depth 0.3 < 0.4) and no OOI point: nothing learnt, both kept.
  const DepthView leaf = flat_depth(0.3f);
  for (long f = 1; f <= 10; ++f) mem.update({}, T_world_cam, &leaf, f);
  REQUIRE(mem.size() == 2);
  const Points kept = mem.points_in(T_world_cam);
  REQUIRE(kept.size() == 2);
  CHECK((kept[0] - stalk[0]).norm() < 1e-12);  // the centroid of the one point in each voxel
  CHECK((kept[1] - stalk[1]).norm() < 1e-12);

  // Seen through (a return at 0.6 m behind the 0.4 m point): dropped at the third such frame.
  const DepthView beyond = flat_depth(0.6f);
  mem.update({}, T_world_cam, &beyond, 11);
  mem.update({}, T_world_cam, &beyond, 12);
  CHECK(mem.size() == 2);
  // A consistent frame in between resets the count.
  const DepthView at = flat_depth(0.4f);
  mem.update({}, T_world_cam, &at, 13);
  mem.update({}, T_world_cam, &beyond, 14);
  mem.update({}, T_world_cam, &beyond, 15);
  CHECK(mem.size() == 2);
  mem.update({}, T_world_cam, &beyond, 16);
  CHECK(mem.size() == 0);
}

TEST_CASE("OOI memory lives in the world frame and is bounded, least recently seen first", "[control][persistent][memory]") {
  PersistentParams p;
  p.memory_voxel = 0.01;
  p.memory_max_voxels = 3;
  OoiMemory mem(p);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = V3(1.0, 2.0, 3.0);
  T.linear() = Eigen::AngleAxisd(0.7, V3(0, 1, 0)).toRotationMatrix();
  const V3 p_cam(0.02, -0.01, 0.45);
  mem.update({p_cam}, T, nullptr, 0);
  // Seen from another pose, the remembered point is where the world has it.
  Eigen::Isometry3d T2 = T;
  T2.translation() += V3(0.1, 0, 0);
  const Points in2 = mem.points_in(T2);
  REQUIRE(in2.size() == 1);
  CHECK((T2 * in2[0] - T * p_cam).norm() < 1e-12);
  // Four more voxels over frames 1-4: the bound keeps the three most recently seen.
  for (long f = 1; f <= 4; ++f) mem.update({p_cam + V3(0.05 * static_cast<double>(f), 0, 0)}, T, nullptr, f);
  REQUIRE(mem.size() == 3);
  const Points left = mem.points_in(T);
  for (const V3& q : left) CHECK(q.x() > p_cam.x() + 0.07);  // frames 2, 3, 4 remain
}

TEST_CASE("occlusion field: zero when the neighbourhood is clear, pushes away from an edge, does not depend on density",
          "[control][persistent][field]") {
  PersistentParams p;
  const double d_c = 1e-3;
  // OOI points on a short vertical segment 0.5 m ahead.
  Points ooi;
  for (int k = -5; k <= 5; ++k) ooi.emplace_back(0.0, 0.01 * k, 0.5);

  SECTION("clear: obstacles beyond the kernel give exactly zero") {
    const Points far = plate(0.05, 0.2, -0.2, 0.2, 0.3, 0.004);  // every point > 3 cm from every ray at 0.3 m
    const auto f = unveil::occlusion_field(ooi, far, d_c, sps(0.3, 0.004), p);
    CHECK(f.pairs == 0);
    CHECK(f.mean_push.norm() == 0.0);
    // obstacles behind the OOI points (beyond |p_i| - neighbour) do not count either
    const Points behind = plate(-0.2, 0.2, -0.2, 0.2, 0.49, 0.004);
    CHECK(unveil::occlusion_field(ooi, behind, d_c, sps(0.49, 0.004), p).mean_push.norm() == 0.0);
  }
  SECTION("a leaf edge to the left of the rays pushes to the right (+x), eq. (8)'s direction") {
    const Points leaf = plate(-0.2, -0.005, -0.2, 0.2, 0.3, 0.002);
    const auto f = unveil::occlusion_field(ooi, leaf, d_c, sps(0.3, 0.002), p);
    CHECK(f.mean_push.x() > 0.1);
    CHECK(std::abs(f.mean_push.y()) < 0.05 * f.mean_push.x());
    CHECK(f.occluded == 0);
  }
  SECTION("the same leaf sampled twice as densely gives the same field within 3 %") {
    const double h = 0.003, z = 0.3;
    const Points coarse = plate(-0.2, 0.0, -0.2, 0.2, z, h), fine = plate(-0.2, 0.0, -0.2, 0.2, z, h / 2);
    const auto a = unveil::occlusion_field(ooi, coarse, d_c, sps(z, h), p);
    const auto b = unveil::occlusion_field(ooi, fine, d_c, sps(z, h / 2), p);
    REQUIRE(a.mean_push.norm() > 0.05);
    CHECK(b.pairs > 3 * a.pairs);
    CHECK((a.mean_push - b.mean_push).norm() < 0.03 * a.mean_push.norm());
    // and doubling the OOI points (each twice) leaves the mean unchanged
    Points twice = ooi;
    twice.insert(twice.end(), ooi.begin(), ooi.end());
    const auto c = unveil::occlusion_field(twice, coarse, d_c, sps(z, h), p);
    CHECK((c.mean_push - a.mean_push).norm() < 1e-12);
  }
  SECTION("mean_over_pushed averages over the pushed OOI points only") {
    // A leaf near the lower end of the segment: only the lowest rays have it inside their kernel.
    const Points leaf = plate(-0.2, -0.005, -0.2, -0.03, 0.3, 0.002);
    const auto all = unveil::occlusion_field(ooi, leaf, d_c, sps(0.3, 0.002), p);
    PersistentParams q = p;
    q.mean_over_pushed = true;
    const auto pushed = unveil::occlusion_field(ooi, leaf, d_c, sps(0.3, 0.002), q);
    REQUIRE(all.mean_push.norm() > 0.0);
    // Count the pushed points: the field of each point alone is non-zero.
    std::size_t k = 0;
    for (const auto& p_i : ooi) k += unveil::occlusion_field({p_i}, leaf, d_c, sps(0.3, 0.002), p).pairs > 0 ? 1 : 0;
    REQUIRE(k > 0);
    REQUIRE(k < ooi.size());
    CHECK((pushed.mean_push - all.mean_push * (static_cast<double>(ooi.size()) / static_cast<double>(k))).norm() <
          1e-12 * all.mean_push.norm());
    // and nothing pushed: zero either way
    const Points far = plate(0.05, 0.2, -0.2, 0.2, 0.3, 0.004);
    CHECK(unveil::occlusion_field(ooi, far, d_c, sps(0.3, 0.004), q).mean_push.norm() == 0.0);
  }
  SECTION("a straight edge through the ray gives the closed form 1 + 4 d_c/kernel + 6 (d_c/kernel)^2") {
    const double z = 0.3, h = 0.0005;
    Points one = {V3(0, 0, 0.5)};
    const Points half = plate(-0.04, -d_c * 0.5, -0.04, 0.04, z, h);  // edge d_c/2 left of the ray
    const auto f = unveil::occlusion_field(one, half, d_c, sps(z, h), p);
    CHECK(f.occluded == 1);
    // 6 / kernel^2 times the integral of (1 - max(0, rho - d_c) / kernel)^2 cos(phi) over the half disk
    const double q = d_c / p.kernel;
    CHECK(f.mean_push.x() == Approx(1.0 + 4.0 * q + 6.0 * q * q).epsilon(0.03));
  }
}

TEST_CASE("stand-off pushes the camera out only deeper than r - depth; tangential removes the radial part",
          "[control][persistent][standoff]") {
  const double r = 0.4, depth = 0.06, gain = 2.0;
  // ROI centre 0.2 m ahead: 0.14 m too deep, pushed back along -z at gain * 0.14.
  const auto v = unveil::standoff_velocity(V3(0, 0, 0.2), r, depth, gain);
  CHECK(v.head<3>().isApprox(V3(0, 0, -gain * 0.14)));
  CHECK(v.tail<3>().norm() == 0.0);
  CHECK(unveil::standoff_velocity(V3(0, 0, 0.35), r, depth, gain).norm() == 0.0);
  CHECK(unveil::standoff_velocity(V3(0, 0, 0.2), r, 0.0, gain).norm() == 0.0);  // off
  const V3 t = unveil::tangential(V3(1, 2, 3), V3(0, 0, 0.3));
  CHECK(t.isApprox(V3(1, 2, 0)));
}

TEST_CASE("clearance pushes away from near obstacle points and reports the nearest", "[control][persistent][clearance]") {
  PersistentParams p;
  const double h = 0.002, z = 0.08;  // a leaf 8 cm ahead: inside the 12 cm zone
  const Points leaf = plate(-0.03, 0.03, -0.03, 0.03, z, h);
  double nearest = 0.0;
  const V3 v = unveil::clearance_velocity(leaf, sps(z, h), p, &nearest);
  CHECK(nearest == Approx(z));
  CHECK(v.z() < -0.5 * p.clearance_speed);
  CHECK(v.norm() <= p.clearance_speed + 1e-12);
  const Points far = plate(-0.03, 0.03, -0.03, 0.03, 0.3, h);
  CHECK(unveil::clearance_velocity(far, sps(0.3, h), p, &nearest).norm() == 0.0);
}

TEST_CASE("persistent v_c2 is zero for a fully unveiled OOI and bounded for a hidden one", "[control][persistent]") {
  PersistentParams p;
  p.search = false;  // the local field alone
  unveil::PersistentState st(p);
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const V3 roi(0, 0, 0.4);
  Points ooi;
  for (int k = -5; k <= 5; ++k) ooi.emplace_back(0.0, 0.01 * k, 0.45);
  const Points clear = plate(0.1, 0.3, -0.2, 0.2, 0.6, 0.004);  // beside and behind: no push
  auto s = unveil::persistent_v_c2(ooi, clear, T, roi, 0.4, 0.5, 0.0, 0, nullptr, 1e-3, sps(0.6, 0.004), p, st);
  CHECK(s.v_c2.norm() == 0.0);
  CHECK(s.memory_size > 0);
  // The stalk now behind a leaf that covers its left half: the memory keeps it, v_c2 moves the
  // camera right (away from the leaf, tangentially to the ROI sphere), no faster than v_max.
  const Points leaf = plate(-0.2, 0.0, -0.2, 0.2, 0.3, 0.002);
  s = unveil::persistent_v_c2({}, leaf, T, roi, 0.4, 0.5, 0.1, 1, nullptr, 1e-3, sps(0.3, 0.002), p, st);
  CHECK(s.v_c2.x() > 0.0);
  CHECK(std::abs(s.v_c2.z()) < 1e-12);
  CHECK(s.v_c2.head<3>().norm() <= p.v_max + 1e-12);
  CHECK(s.v_c2.tail<3>().norm() == 0.0);
  // Without the memory there is nothing to unveil: n = 0, v_c2 = 0 as in the paper.
  PersistentParams off = p;
  off.memory = false;
  unveil::PersistentState st2(off);
  s = unveil::persistent_v_c2({}, leaf, T, roi, 0.4, 0.5, 0.1, 1, nullptr, 1e-3, sps(0.3, 0.002), off, st2);
  CHECK(s.v_c2.norm() == 0.0);
}

TEST_CASE("persistent parameters are validated field by field", "[control][persistent]") {
  PersistentParams p;
  CHECK(p.validate().empty());
  p.clearance_zone = p.clearance;
  CHECK(p.validate().find("clearance_zone") != std::string::npos);
  p = PersistentParams{};
  p.memory_max_voxels = 0;
  CHECK(p.validate().find("memory_max_voxels") != std::string::npos);
  p = PersistentParams{};
  p.dead_zone = 1.0;
  CHECK(p.validate().find("dead_zone") != std::string::npos);
  p = PersistentParams{};
  p.hold_bin = 0.0;
  CHECK(p.validate().find("hold_bin") != std::string::npos);
  p = PersistentParams{};
  p.hold_axis_radius = std::nan("");
  CHECK(p.validate().find("hold_axis_radius") != std::string::npos);
}

TEST_CASE("occlusion field equals its definition summed over every pair (the box prefilter loses none)",
          "[control][persistent][field][oracle]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PersistentParams p;
  const double d_c = 1e-3, samples = 2e5;
  for (int trial = 0; trial < 20; ++trial) {
    Points ooi, obs;
    const V3 centre(0.1 * u(rng), 0.1 * u(rng), 0.45 + 0.05 * u(rng));
    for (int k = 0; k < 15; ++k) ooi.push_back(centre + V3(0.004 * u(rng), 0.03 * u(rng), 0.004 * u(rng)));
    for (int k = 0; k < 3000; ++k) obs.emplace_back(0.25 * u(rng), 0.25 * u(rng), 0.45 + 0.3 * u(rng));
    const auto f = unveil::occlusion_field(ooi, obs, d_c, samples, p);
    // The definition, written out: every pair, no prefilter.
    V3 total = V3::Zero();
    std::size_t pairs = 0;
    for (const V3& pi : ooi) {
      const V3 d = pi.normalized();
      V3 a = V3::Zero();
      for (const V3& po : obs) {
        const double s = d.dot(po);
        if (!(s > 0.0 && s < pi.norm() - p.neighbour)) continue;
        const V3 diff = s * d - po;
        const double rho = std::max(0.0, diff.norm() - d_c);
        if (!(rho < p.kernel) || diff.norm() == 0.0) continue;
        const double b = 1.0 - rho / p.kernel;
        a += po.squaredNorm() / samples * b * b * diff.normalized();
        ++pairs;
      }
      total += 6.0 / (p.kernel * p.kernel) * a;
    }
    total /= static_cast<double>(ooi.size());
    CHECK(f.pairs == pairs);
    CHECK(f.m == obs.size());
    CHECK((f.mean_push - total).norm() <= 1e-9 * std::max(1.0, total.norm()));
  }
}

TEST_CASE("the free roll about the optical axis acts only near a joint limit, and away from it",
          "[control][persistent][robot]") {
  const unveil::Ur5e arm;
  unveil::JointVector q;
  q << 0.3, -1.2, 1.4, -1.7, -1.5, 0.2;  // every joint far from its limits
  // The ROI centre 0.3 m straight ahead: inside the ROI and centred, so v_c1 of eq. (3) is zero.
  const auto roi_ahead = [&](const unveil::JointVector& qq) { return Eigen::Vector3d(arm.fk_cam(qq) * V3(0, 0, 0.3)); };
  unveil::TwoRateLoopParams off, on;
  on.limit_avoid_gain = 1.0;
  {
    unveil::TwoRateLoop a(arm, off, q, roi_ahead(q)), b(arm, on, q, roi_ahead(q));
    const auto sa = a.step(), sb = b.step();
    CHECK(sa.v_c1.norm() < 1e-9);
    CHECK(sb.v_c1 == sa.v_c1);  // mid-range: the addition changes nothing
    CHECK(b.q() == a.q());
  }
  // Wrist 1 half a radian from its +360 deg limit: the roll turns it back.
  q(3) = on.stepper.q_max(3) - 0.5;
  unveil::TwoRateLoop a(arm, off, q, roi_ahead(q)), b(arm, on, q, roi_ahead(q));
  const auto sa = a.step(), sb = b.step();
  CHECK(std::abs(sb.v_c1(5)) > 1e-3);
  CHECK(sb.v_c1.head<5>() == sa.v_c1.head<5>());  // only the roll
  CHECK(a.q()(3) == Approx(q(3)).margin(1e-9));
  CHECK(b.q()(3) < q(3));  // (by little here: wrist 3 does most of a roll in this pose)
  // A dead zone just above that roll drops it; just below keeps it unchanged.
  const double roll = std::abs(sb.v_c1(5));
  unveil::TwoRateLoopParams dz_over = on, dz_under = on;
  dz_over.limit_avoid_dead_zone = 1.01 * roll;
  dz_under.limit_avoid_dead_zone = 0.99 * roll;
  unveil::TwoRateLoop c(arm, dz_over, q, roi_ahead(q)), d(arm, dz_under, q, roi_ahead(q));
  const auto sc = c.step(), sd = d.step();
  CHECK(sc.v_c1 == sa.v_c1);
  CHECK(sd.v_c1 == sb.v_c1);
  // The soft roll: the roll less the dead zone, with its sign, and still zero below it.
  unveil::TwoRateLoopParams soft_under = dz_under, soft_over = dz_over;
  soft_under.limit_avoid_soft = soft_over.limit_avoid_soft = true;
  unveil::TwoRateLoop e(arm, soft_under, q, roi_ahead(q)), f(arm, soft_over, q, roi_ahead(q));
  const auto se = e.step(), sf = f.step();
  CHECK(se.v_c1(5) == Approx(sb.v_c1(5) - std::copysign(dz_under.limit_avoid_dead_zone, sb.v_c1(5))).margin(1e-12));
  CHECK(std::abs(se.v_c1(5)) == Approx(0.01 * roll).epsilon(1e-6));
  CHECK(se.v_c1.head<5>() == sa.v_c1.head<5>());
  CHECK(sf.v_c1 == sa.v_c1);
  unveil::TwoRateLoopParams bad = on;
  bad.limit_avoid_dead_zone = -0.1;
  CHECK(bad.validate().find("limit_avoid_dead_zone") != std::string::npos);
}

TEST_CASE("parking fades the joint-limit roll as the camera nears its hold position", "[control][persistent][robot]") {
  const unveil::Ur5e arm;
  unveil::JointVector q;
  q << 0.3, -1.2, 1.4, -1.7, -1.5, 0.2;
  unveil::TwoRateLoopParams full;
  full.limit_avoid_gain = 1.0;
  q(3) = full.stepper.q_max(3) - 0.5;  // wrist 1 half a radian from its limit: the roll acts
  const Eigen::Vector3d p_cam = arm.fk_cam(q).translation();
  const Eigen::Vector3d roi = arm.fk_cam(q) * V3(0, 0, 0.3);
  unveil::TwoRateLoopParams park = full;
  park.limit_avoid_park_near = 0.02;
  const Eigen::Vector3d dir = V3(0.3, -0.5, 0.8).normalized();
  // The roll of one step with the hold position at distance d from the camera (none: no hold).
  const auto roll = [&](const unveil::TwoRateLoopParams& lp, std::optional<double> d) {
    unveil::TwoRateLoop loop(arm, lp, q, roi);
    if (d) REQUIRE(loop.submit_v_c2(unveil::Twist::Zero(), 0.0, 0.0, Eigen::Vector3d(p_cam + *d * dir)));
    return loop.step().v_c1(5);
  };
  const double ref = roll(full, 0.01);
  REQUIRE(std::abs(ref) > 1e-3);
  CHECK(roll(full, 0.005) == ref);  // without parking the distance does not matter
  CHECK(roll(park, std::nullopt) == ref);  // parking needs a hold position
  CHECK(roll(park, 0.01) == 0.0);          // within near: none
  CHECK(roll(park, 0.02) == Approx(0.0).margin(1e-12));
  CHECK(roll(park, 0.03) == Approx(0.5 * ref).epsilon(1e-12));  // share d / near - 1
  CHECK(roll(park, 0.035) == Approx(0.75 * ref).epsilon(1e-12));
  CHECK(roll(park, 0.04) == Approx(ref).epsilon(1e-12));  // beyond 2 near: all of it
  CHECK(roll(park, 0.2) == ref);
  unveil::TwoRateLoopParams bad = park;
  bad.limit_avoid_park_near = -0.01;
  CHECK_THAT(bad.validate(), Catch::Contains("limit_avoid_park_near"));
  bad.limit_avoid_park_near = std::numeric_limits<double>::quiet_NaN();
  CHECK_THAT(bad.validate(), Catch::Contains("limit_avoid_park_near"));
}

TEST_CASE("the hold chooses the view that saw the most voxels, or the longest stretch of the stalk",
          "[control][persistent][patience]") {
  // A vertical stalk on the z axis. View A saw its whole 60 mm length as a thin line (15 voxels of
  // 4 mm); view B saw only its lower 30 mm, but over 9 mm of width (32 voxels).
  Points a, b;
  for (int k = 0; k < 60; ++k) a.emplace_back(0.0, 0.0, (k + 0.5) * 1e-3);
  for (int k = 0; k < 30; ++k)
    for (double x : {-0.0045, -0.0015, 0.0015, 0.0045}) b.emplace_back(x, 0.0, (k + 0.5) * 1e-3);
  PersistentParams params;
  OoiMemory memory(params);
  unveil::PatienceState patience;
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const V3 cam_a(1.0, 0.0, 0.03), cam_b(0.0, 1.0, 0.03);
  memory.update(a, I, nullptr, 0);
  REQUIRE(memory.seen_keys().size() == 15);
  patience.observe(0.0, a.size(), memory.seen_keys(), cam_a, true, a);
  memory.update(b, I, nullptr, 1);
  REQUIRE(memory.seen_keys().size() == 32);
  patience.observe(0.1, b.size(), memory.seen_keys(), cam_b, true, b);
  patience.observe(0.2, a.size(), {}, V3(5.0, 5.0, 5.0), false, a);  // off the boundary: no candidate
  REQUIRE(patience.views.size() == 2);

  unveil::PatienceState by_voxels = patience, by_length = patience;
  by_voxels.choose(&memory);
  CHECK(by_voxels.chosen);
  CHECK(by_voxels.p_world_best.isApprox(cam_b));  // 32 of the 39 voxels against 15
  params.hold_by_length = true;
  by_length.choose(&memory, params);
  CHECK(by_length.p_world_best.isApprox(cam_a));  // 60 bins of 1 mm against 30
  // Points beyond hold_axis_radius of the axis do not count: A's line moved 2 cm off it counts none.
  unveil::PatienceState off = patience;
  for (auto& p : off.views[0].ooi_world) p.x() += 0.02;
  off.choose(&memory, params);
  CHECK(off.p_world_best.isApprox(cam_b));
  // Once chosen, the choice stays.
  by_length.views.clear();
  by_length.choose(&memory, params);
  CHECK(by_length.p_world_best.isApprox(cam_a));
}

TEST_CASE("the hold by area chooses the view that saw the most stalk surface, whatever its distance",
          "[control][persistent][patience]") {
  // The same 60 mm stalk seen from two frames on the ROI boundary: view A from 0.40 m with 100
  // OOI points, view B from 0.34 m with 130 (nearer, so more points for less surface). The area
  // sum of z^2 is 100 * 0.16 = 16 against 130 * 0.1156 = 15.0: A saw more of the stalk.
  PersistentParams p;
  p.search = false;
  p.budget_s = 0.5;
  const V3 roi_world(0.0, 0.0, 0.0);
  auto stalk_at = [](double z, int n) {
    Points pts;
    for (int k = 0; k < n; ++k) pts.emplace_back(0.0, -0.03 + 0.06 * (k + 0.5) / n, z);
    return pts;
  };
  auto camera_at = [](const V3& eye) {  // looking along -x at the origin
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() << 0, 0, -1, 1, 0, 0, 0, -1, 0;  // columns: x_cam = +y, y_cam = -z, z_cam = -x
    T.translation() = eye;
    return T;
  };
  const Eigen::Isometry3d Ta = camera_at(V3(0.40, 0.0, 0.0)), Tb = camera_at(V3(0.34, 0.0, 0.0));
  REQUIRE((Ta.inverse() * roi_world).isApprox(V3(0.0, 0.0, 0.40)));
  for (bool by_area : {true, false}) {
    PersistentParams q = p;
    q.hold_by_area = by_area;
    q.memory = false;  // without the memory the count score is the OOI count of the view
    unveil::PersistentState st(q);
    unveil::persistent_v_c2(stalk_at(0.40, 100), {}, Ta, roi_world, 0.4, 0.5, 0.0, 0, nullptr, 1e-3, 1e6, q, st);
    unveil::persistent_v_c2(stalk_at(0.34, 130), {}, Tb, roi_world, 0.4, 0.5, 0.1, 1, nullptr, 1e-3, 1e6, q, st);
    REQUIRE(st.patience.views.size() == 2);
    if (by_area) {
      CHECK(st.patience.views[0].area == Approx(100 * 0.16));
      CHECK(st.patience.views[1].area == Approx(130 * 0.34 * 0.34));
    }
    const auto s = unveil::persistent_v_c2(stalk_at(0.34, 130), {}, Tb, roi_world, 0.4, 0.5, 0.6, 2, nullptr, 1e-3, 1e6, q, st);
    CHECK(s.holding);
    CHECK(st.patience.p_world_best.isApprox(by_area ? Ta.translation() : Tb.translation()));
  }
  // The YAML key.
  unveil::ControlParams cp;
  PersistentParams from_yaml;
  unveil::apply_control_yaml_text("persistent: {hold_by_area: true}\n", "c.yaml", cp, nullptr, &from_yaml);
  CHECK(from_yaml.hold_by_area);
  CHECK(!PersistentParams{}.hold_by_area);
}

namespace {
// A vertical 60 mm stalk of 100 points at the origin, and world points in the frame of a camera at T.
Points vertical_stalk() {
  Points stalk;
  for (int k = 0; k < 100; ++k) stalk.emplace_back(0.0, 0.0, -0.03 + 0.06 * (k + 0.5) / 100);
  return stalk;
}
Points in_cam(const Points& world, const Eigen::Isometry3d& T) {
  Points out;
  for (const auto& p : world) out.push_back(T.inverse() * p);
  return out;
}
// Views A (0.40 m along +x) and B (0.37 m along -y) of the origin, both on the ROI boundary.
const Eigen::Isometry3d kViewA = unveil::sim::look_at(V3(0.40, 0.0, 0.0), V3::Zero());
const Eigen::Isometry3d kViewB = unveil::sim::look_at(V3(0.0, -0.37, 0.0), V3::Zero());
}  // namespace

TEST_CASE("hold_clear turns down a view whose line of sight the obstacle map saw blocked", "[control][persistent]") {
  // A vertical 60 mm stalk at the ROI centre. View A from 0.40 m along +x saw 100 OOI points
  // (surface 100 * 0.16 = 16), view B from 0.37 m along -y saw 100 (13.7): by area A wins. A later
  // frame, with no stalk in view, saw a leaf 0.2 m along +x, across A's line of sight and clear of
  // B's. Weighed by the share of the memory a camera at each view would see past the map, A
  // scores 0 and B wins.
  const V3 roi(0.0, 0.0, 0.0);
  const Points stalk_world = vertical_stalk();
  Points leaf_world;
  for (double y = -0.02; y <= 0.02 + 1e-9; y += 0.002)
    for (double z = -0.03; z <= 0.03 + 1e-9; z += 0.002) leaf_world.emplace_back(0.2, y, z);
  const Eigen::Isometry3d &Ta = kViewA, &Tb = kViewB, Tc = unveil::sim::look_at(V3(0.30, -0.25, 0.0), roi);
  for (bool clear : {false, true}) {
    PersistentParams p;
    p.hold_by_area = true;
    p.hold_clear = clear;
    p.budget_s = 0.5;
    REQUIRE(p.validate().empty());
    unveil::PersistentState st(p);
    unveil::persistent_v_c2(in_cam(stalk_world, Ta), {}, Ta, roi, 0.4, 0.5, 0.0, 0, nullptr, 1e-3, 1e6, p, st);
    unveil::persistent_v_c2(in_cam(stalk_world, Tb), {}, Tb, roi, 0.4, 0.5, 0.1, 1, nullptr, 1e-3, 1e6, p, st);
    unveil::persistent_v_c2({}, in_cam(leaf_world, Tc), Tc, roi, 0.4, 0.5, 0.2, 2, nullptr, 1e-3, 1e6, p, st);
    REQUIRE(st.patience.views.size() == 2);
    CHECK(st.patience.views[0].area > st.patience.views[1].area);
    const auto s = unveil::persistent_v_c2(in_cam(stalk_world, Tb), {}, Tb, roi, 0.4, 0.5, 0.6, 3, nullptr, 1e-3, 1e6, p, st);
    CHECK(s.holding);
    CHECK(st.patience.p_world_best.isApprox(clear ? Tb.translation() : Ta.translation()));
  }
  // It needs the map (search) and the hold (patience); the YAML key.
  PersistentParams bad;
  bad.hold_clear = true;
  bad.search = false;
  CHECK(bad.validate().find("hold_clear") != std::string::npos);
  unveil::ControlParams cp;
  PersistentParams from_yaml;
  unveil::apply_control_yaml_text("persistent: {hold_clear: true}\n", "c.yaml", cp, nullptr, &from_yaml);
  CHECK(from_yaml.hold_clear);
  CHECK(!PersistentParams{}.hold_clear);
}

TEST_CASE("hold_servo hands the held view to the loop and leaves the pull out of v_c2", "[control][persistent]") {
  // Two frames on the boundary, then the hold: without the servo v_c2 pulls towards the held view
  // (hold_gain, capped at search_speed); with it v_c2 has no pull and the step reports the view.
  const V3 roi(0.0, 0.0, 0.0);
  const Points stalk_world = vertical_stalk();
  const Eigen::Isometry3d &Ta = kViewA, &Tb = kViewB;
  for (bool servo : {false, true}) {
    PersistentParams p;
    p.search = false;
    p.hold_by_area = true;  // A, from 0.40 m, saw the larger surface
    p.hold_servo = servo;
    p.budget_s = 0.5;
    p.clearance_speed = 0.0;  // nothing else translates
    REQUIRE(p.validate().empty());
    unveil::PersistentState st(p);
    unveil::persistent_v_c2(in_cam(stalk_world, Ta), {}, Ta, roi, 0.4, 0.5, 0.0, 0, nullptr, 1e-3, 1e6, p, st);
    unveil::persistent_v_c2(in_cam(stalk_world, Tb), {}, Tb, roi, 0.4, 0.5, 0.1, 1, nullptr, 1e-3, 1e6, p, st);
    const auto s = unveil::persistent_v_c2(in_cam(stalk_world, Tb), {}, Tb, roi, 0.4, 0.5, 0.6, 2, nullptr, 1e-3, 1e6, p, st);
    REQUIRE(s.holding);
    REQUIRE(st.patience.p_world_best.isApprox(Ta.translation()));
    if (servo) {
      REQUIRE(s.p_world_hold);
      CHECK(s.p_world_hold->isApprox(Ta.translation()));
      CHECK(s.v_c2.head<3>().norm() < 1e-12);
    } else {
      CHECK_FALSE(s.p_world_hold);
      // Towards A (0.545 m away: hold_gain 0.8 capped at search_speed), then tangential to the
      // ROI sphere.
      const V3 to_a = Tb.linear().transpose() * (Ta.translation() - Tb.translation());
      const V3 want = unveil::tangential(to_a.normalized() * p.search_speed, Tb.inverse() * roi);
      CHECK((s.v_c2.head<3>() - want).norm() < 1e-9);
    }
  }
  unveil::ControlParams cp;
  PersistentParams from_yaml;
  unveil::apply_control_yaml_text("persistent: {hold_servo: true, hold_servo_gain: 1.5}\n", "c.yaml", cp, nullptr, &from_yaml);
  CHECK(from_yaml.hold_servo);
  CHECK(from_yaml.hold_servo_gain == 1.5);
  CHECK(!PersistentParams{}.hold_servo);
  PersistentParams bad;
  bad.hold_servo_gain = 0.0;
  CHECK(bad.validate().find("hold_servo_gain") != std::string::npos);
  bad = PersistentParams{};
  bad.hold_servo = true;
  bad.patience = false;
  CHECK(bad.validate().find("hold_servo = true: needs patience") != std::string::npos);
}

TEST_CASE("hold_sway leaves a held view that the frames at it see covered", "[control][persistent]") {
  // A (0.40 m along +x) saw the larger surface and is held. Frames at A then see no OOI point (a
  // leaf across its line of sight): after hold_sway_frames of them in a row the hold chooses B.
  // A frame that sees the stalk again breaks the run; frames away from the held view do not count;
  // with the option off, or no candidate left away from the covered views, A stays.
  const V3 roi(0.0, 0.0, 0.0);
  const Points stalk_world = vertical_stalk();
  const Eigen::Isometry3d &Ta = kViewA, &Tb = kViewB;
  const Eigen::Isometry3d T_away = unveil::sim::look_at(V3(0.28, 0.28, 0.0), roi);  // 0.31 m from A along the sphere
  struct Case {
    bool sway;
    bool with_b;
    int max;
  };
  for (const Case c : {Case{false, true, 2}, Case{true, true, 2}, Case{true, false, 2}, Case{true, true, 0}}) {
    PersistentParams p;
    p.search = false;
    p.hold_by_area = true;
    p.hold_servo = true;
    p.hold_sway = c.sway;
    p.hold_sway_max = c.max;
    p.hold_sway_frames = 3;
    p.budget_s = 0.5;
    REQUIRE(p.validate().empty());
    unveil::PersistentState st(p);
    long frame = 0;
    double t = 0.0;
    auto step = [&](const Points& ooi_world, const Eigen::Isometry3d& T) {
      const auto s = unveil::persistent_v_c2(in_cam(ooi_world, T), {}, T, roi, 0.4, 0.5, t, frame++, nullptr, 1e-3, 1e6, p, st);
      t += 1.0 / 15.0;
      return s;
    };
    step(stalk_world, Ta);
    if (c.with_b) step(stalk_world, Tb);
    t = 0.6;
    REQUIRE(step(stalk_world, Ta).holding);
    REQUIRE(st.patience.p_world_best.isApprox(Ta.translation()));
    REQUIRE(st.patience.n_best == in_cam(stalk_world, Ta).size());
    for (int k = 0; k < 5; ++k) step({}, T_away);  // away from the held view: not counted
    step({}, Ta);
    step({}, Ta);
    step(stalk_world, Ta);  // seen again: the run starts over
    step({}, Ta);
    step({}, Ta);
    CHECK(st.patience.p_world_best.isApprox(Ta.translation()));
    const auto s = step({}, Ta);  // the third covered frame in a row
    const bool leaves = c.sway && c.with_b && c.max > 0;
    INFO("sway " << c.sway << ", B a candidate " << c.with_b << ", max " << c.max);
    CHECK(s.holding);
    CHECK(st.patience.p_world_best.isApprox(leaves ? Tb.translation() : Ta.translation()));
    REQUIRE(s.p_world_hold);
    CHECK(s.p_world_hold->isApprox(st.patience.p_world_best));
    CHECK(st.patience.covered.size() == (c.sway && c.max > 0 ? 1u : 0u));  // A, whether or not it was left
  }
  // The YAML keys and validation.
  unveil::ControlParams cp;
  PersistentParams from_yaml;
  unveil::apply_control_yaml_text(
      "persistent: {hold_sway: true, hold_sway_fraction: 0.3, hold_sway_frames: 8, hold_sway_radius: 0.04, "
      "hold_sway_max: 1, hold_sway_near: 0.01}\n",
      "c.yaml", cp, nullptr, &from_yaml);
  CHECK(from_yaml.hold_sway);
  CHECK(from_yaml.hold_sway_fraction == 0.3);
  CHECK(from_yaml.hold_sway_frames == 8);
  CHECK(from_yaml.hold_sway_radius == 0.04);
  CHECK(from_yaml.hold_sway_max == 1);
  CHECK(from_yaml.hold_sway_near == 0.01);
  CHECK(!PersistentParams{}.hold_sway);
  PersistentParams bad;
  bad.hold_sway = true;
  bad.patience = false;
  CHECK(bad.validate().find("hold_sway") != std::string::npos);
  bad = PersistentParams{};
  bad.hold_sway_fraction = 1.5;
  CHECK(bad.validate().find("hold_sway_fraction") != std::string::npos);
  bad = PersistentParams{};
  bad.hold_sway_frames = 0;
  CHECK(bad.validate().find("hold_sway_frames") != std::string::npos);
}

TEST_CASE("the search's level arc and reach test choose only the candidates they allow", "[control][persistent]") {
  // A vertical stalk 10 cm above the ROI centre, nothing in the obstacle map, the camera in front
  // (along -y) on the boundary: every candidate sees the whole stalk, and the nearest one wins.
  const V3 roi(0.0, 0.0, 1.0), approach(0.0, -1.0, 0.0);
  Points stalk;
  for (int k = 0; k <= 15; ++k) stalk.emplace_back(0.0, 0.0, 1.10 - 0.004 * k);
  PersistentParams p;
  p.search_band = true;
  p.search_band_elevation = 0.05;
  p.search_band_min_azimuth = 1.0;
  p.search_max_angle = 1.4;
  const unveil::ObstacleMap map(p);
  const V3 cam = roi + 0.4 * approach;
  const double az0 = std::atan2(approach.y(), approach.x());
  auto azimuth_elevation = [&](const V3& eye, double& az, double& el) {
    const V3 d = (eye - roi).normalized();
    az = std::abs(std::remainder(std::atan2(d.y(), d.x()) - az0, 2.0 * M_PI));
    el = std::asin(d.z());
  };
  const unveil::ViewPlan plan = unveil::plan_view(stalk, map, roi, approach, cam, 0.4, 0.5, p);
  REQUIRE(plan.valid);
  double az = 0.0, el = 0.0;
  azimuth_elevation(plan.p_world_target, az, el);
  CHECK(el == Approx(0.05).margin(1e-9));
  CHECK(az == Approx(1.0).margin(1e-9));  // the nearest candidate of the arc: its first azimuth
  CHECK((plan.p_world_target - roi).norm() == Approx(0.4 - p.search_radius).margin(1e-12));
  // The current view is not on the arc: it does not compete.
  CHECK(plan.score_current == 0.0);
  CHECK(plan.candidates == 2 * 5);  // azimuths 1.0, 1.1, ..., 1.4 on either side

  // A shoulder out on +x: only the +x side of the arc is within reach.
  const V3 shoulder(1.0, 0.0, 1.0);
  p.search_reach = 1.0;
  const unveil::ViewPlan reach = unveil::plan_view(stalk, map, roi, approach, cam, 0.4, 0.5, p, &shoulder);
  REQUIRE(reach.valid);
  CHECK(reach.p_world_target.x() > roi.x());
  CHECK((reach.p_world_target - shoulder).norm() <= 1.0);
  CHECK(reach.candidates == 5);
  // Nothing within reach: no target.
  p.search_reach = 0.1;
  CHECK_FALSE(unveil::plan_view(stalk, map, roi, approach, cam, 0.4, 0.5, p, &shoulder).valid);
  // Without the shoulder the reach test is off.
  CHECK(unveil::plan_view(stalk, map, roi, approach, cam, 0.4, 0.5, p).candidates == 10);

  // The YAML keys are read.
  unveil::ControlParams cp;
  PersistentParams q;
  unveil::apply_control_yaml_text(
      "persistent: {search_band: true, search_band_elevation: 0.1, search_band_min_azimuth: 0.5, search_band_step: 0.2, "
      "search_reach: 0.7}\n", "c.yaml", cp, nullptr, &q);
  CHECK(q.search_band);
  CHECK(q.search_band_elevation == 0.1);
  CHECK(q.search_band_min_azimuth == 0.5);
  CHECK(q.search_band_step == 0.2);
  CHECK(q.search_reach == 0.7);
}

TEST_CASE("the shipped arc configuration reads, validates and differs from the defaults where it says", "[control][persistent]") {
  unveil::ControlParams cp;
  PersistentParams p;
  unveil::apply_control_yaml(test::source_path("data/config/persistent-arc.yaml"), cp, nullptr, &p);
  CHECK(p.validate().empty());
  CHECK(p.hold_by_area);
  CHECK(p.search_band);
  CHECK(p.search_band_min_azimuth == 0.0);
  CHECK(p.search_max_angle == 1.45);
  CHECK(p.search_reach == 0.7);
  CHECK(p.search_speed == 0.3);
  CHECK(p.singular_threshold == 0.02);
  CHECK(p.limit_avoid_soft);
  const PersistentParams d;
  CHECK_FALSE(d.search_band);
  CHECK(d.search_reach == 0.0);
  CHECK(p.search_speed != d.search_speed);
  CHECK(d.singular_threshold == unveil::StepperParams{}.singular_threshold);
  CHECK_FALSE(d.limit_avoid_soft);
  PersistentParams bad;
  bad.singular_threshold = 0.0;
  CHECK(bad.validate().find("singular_threshold") != std::string::npos);
}

namespace {
// Runs the sweep frame by frame at 15 fps from the front of the ROI, the camera moved by v_c2
// and kept aimed at the ROI centre (eq. (3)'s centring); `margin(az)` is the joint margin the
// caller reports at azimuth az (none when it returns a negative number). Returns the camera
// positions, one per frame.
std::vector<V3> run_sweep(const PersistentParams& p, const V3& shoulder, double (*margin)(double), int frames,
                          std::vector<bool>* searching = nullptr) {
  const V3 roi(0.0, 0.0, 1.0);
  Points stalk_world;
  for (int k = 0; k <= 15; ++k) stalk_world.emplace_back(0.0, 0.0, 1.10 - 0.004 * k);
  unveil::PersistentState st(p);
  st.p_world_shoulder = shoulder;
  V3 cam = roi + V3(0.0, -0.4, 0.0);
  std::vector<V3> path;
  const double dt = 1.0 / 15.0;
  for (int f = 0; f < frames; ++f) {
    const Eigen::Isometry3d T = unveil::sim::look_at(cam, roi);
    Points ooi;
    for (const V3& s : stalk_world) ooi.push_back(T.inverse() * s);
    const V3 c = cam - roi;
    const double az = std::remainder(std::atan2(c.y(), c.x()) + M_PI / 2.0, 2.0 * M_PI);
    const double m = margin(az);
    if (m >= 0.0) st.joint_margin = m; else st.joint_margin.reset();
    const auto s = unveil::persistent_v_c2(ooi, {}, T, roi, 0.4, 0.5, f * dt, f, nullptr, 1e-3, 1e5, p, st);
    if (searching) searching->push_back(s.searching);
    CHECK(s.v_c2.head<3>().norm() <= p.search_speed + 1e-12);
    cam += T.linear() * s.v_c2.head<3>() * dt;
    path.push_back(cam);
  }
  return path;
}
double no_margin(double) { return -1.0; }
double margin_falling(double az) { return 0.5 - 0.5 * az; }  // 0.1 at az = 0.8
}  // namespace

TEST_CASE("the sweep travels the arc to the end the arm reaches farther, or until a joint nears its limit",
          "[control][persistent]") {
  // Arc points 0.37 m from the ROI centre (0, 0, 1) at azimuth az from the approach (-y) are
  // (0.37 sin az, -0.37 cos az, 1); from a shoulder at (1, 0, 1) they are sqrt(1.137 - 0.74 sin az)
  // away: within a reach of 1.07 m every one on the +x side (az > 0), none on the -x side.
  PersistentParams p;
  p.search_band = true;
  p.search_max_angle = 1.45;
  p.search_reach = 1.07;
  p.search_speed = 0.3;
  p.search_sweep = true;
  p.patience = false;  // the sweep alone
  REQUIRE(p.validate().empty());
  const V3 roi(0.0, 0.0, 1.0), shoulder(1.0, 0.0, 1.0);
  auto azimuth = [&](const V3& cam) {
    const V3 c = cam - roi;
    return std::remainder(std::atan2(c.y(), c.x()) + M_PI / 2.0, 2.0 * M_PI);
  };
  std::vector<bool> searching;
  const std::vector<V3> path = run_sweep(p, shoulder, no_margin, 150, &searching);
  // The end: the last azimuth of the steps of 0.1 rad up to 1.45, 1.4 rad, on the +x side.
  CHECK(azimuth(path.back()) == Approx(1.4).margin(0.05));
  double az_prev = azimuth(path.front()), r_min = 1.0, r_max = 0.0, dz = 0.0;
  bool monotonic = true;
  for (const V3& c : path) {
    monotonic = monotonic && azimuth(c) >= az_prev - 1e-9;
    az_prev = azimuth(c);
    r_min = std::min(r_min, (c - roi).norm());
    r_max = std::max(r_max, (c - roi).norm());
    dz = std::max(dz, std::abs(c.z() - roi.z()));
  }
  CHECK(monotonic);
  // Inside the on-boundary band [r - 0.1 m, r + 5 mm]: it heads for arc points 0.45 rad ahead,
  // on chords that dip below the arc's radius (0.37 m) to 0.37 cos(0.225) = 0.361 m and less.
  CHECK(r_min > 0.30);
  CHECK(r_min < 0.37);
  CHECK(r_max < 0.405);
  CHECK(dz < 0.005);    // the arc is level
  // It has stopped sweeping at the end: the last frames do not search.
  REQUIRE(searching.size() == 150);
  CHECK(searching.front());
  CHECK_FALSE(searching.back());

  // The joint margin the caller reports falls below search_sweep_margin (0.1) at az = 0.8: the
  // sweep ends there.
  const std::vector<V3> cut = run_sweep(p, shoulder, margin_falling, 150);
  CHECK(azimuth(cut.back()) > 0.75);
  CHECK(azimuth(cut.back()) < 0.9);

  // The shoulder on the -x side: the sweep goes the other way.
  const std::vector<V3> other = run_sweep(p, V3(-1.0, 0.0, 1.0), no_margin, 150);
  CHECK(azimuth(other.back()) == Approx(-1.4).margin(0.05));

  // The sweep needs the arc, and the YAML keys are read.
  PersistentParams bad = p;
  bad.search_band = false;
  CHECK(bad.validate().find("search_sweep") != std::string::npos);
  bad = p;
  bad.search_sweep_margin = -0.1;
  CHECK(bad.validate().find("search_sweep_margin") != std::string::npos);
  unveil::ControlParams cp;
  PersistentParams q;
  unveil::apply_control_yaml_text("persistent: {search_band: true, search_sweep: true, search_sweep_margin: 0.2}\n", "c.yaml",
                                  cp, nullptr, &q);
  CHECK(q.search_sweep);
  CHECK(q.search_sweep_margin == 0.2);
  CHECK(q.validate().empty());
}

TEST_CASE("the shipped sweep configuration is the arc file with the sweep and the hold's additions on", "[control][persistent]") {
  unveil::ControlParams cp, cp2;
  PersistentParams arc, sweep;
  unveil::apply_control_yaml(test::source_path("data/config/persistent-arc.yaml"), cp, nullptr, &arc);
  unveil::apply_control_yaml(test::source_path("data/config/persistent-sweep.yaml"), cp2, nullptr, &sweep);
  CHECK(sweep.validate().empty());
  CHECK(sweep.search_sweep);
  CHECK_FALSE(arc.search_sweep);
  CHECK(sweep.search_sweep_margin == 0.1);
  CHECK(sweep.hold_clear);
  CHECK(sweep.hold_servo);
  CHECK_FALSE(arc.hold_clear);
  CHECK_FALSE(arc.hold_servo);
  CHECK(sweep.budget_s == 5.0);
  CHECK(arc.budget_s == 4.0);
  CHECK(sweep.limit_resolve);
  CHECK_FALSE(arc.limit_resolve);
  CHECK(sweep.hold_sway);
  CHECK_FALSE(arc.hold_sway);
  CHECK(sweep.limit_avoid_park);
  CHECK_FALSE(arc.limit_avoid_park);
  // The fields the arc file sets, as there.
  sweep.search_sweep = arc.search_sweep;
  sweep.search_sweep_margin = arc.search_sweep_margin;
  CHECK(sweep.hold_by_area == arc.hold_by_area);
  CHECK(sweep.search_band == arc.search_band);
  CHECK(sweep.search_max_angle == arc.search_max_angle);
  CHECK(sweep.search_reach == arc.search_reach);
  CHECK(sweep.search_speed == arc.search_speed);
  CHECK(sweep.singular_threshold == arc.singular_threshold);
  CHECK(sweep.limit_avoid_soft == arc.limit_avoid_soft);
}

TEST_CASE("limit_avoid_park's YAML keys reach PersistentParams and are validated", "[control][persistent]") {
  unveil::ControlParams cp;
  PersistentParams p;
  unveil::apply_control_yaml_text("persistent: {limit_avoid_park: true, limit_avoid_park_near: 0.03}\n", "c.yaml", cp,
                                  nullptr, &p);
  CHECK(p.limit_avoid_park);
  CHECK(p.limit_avoid_park_near == 0.03);
  const PersistentParams d;
  CHECK_FALSE(d.limit_avoid_park);  // off unless a file sets it
  CHECK(d.limit_avoid_park_near == 0.02);
  PersistentParams bad;
  bad.limit_avoid_park_near = 0.0;
  CHECK(bad.validate().find("limit_avoid_park_near") != std::string::npos);
  CHECK_THROWS_WITH(unveil::apply_control_yaml_text("persistent: {limit_avoid_park_near: x}\n", "c.yaml", cp, nullptr, &p),
                    Catch::Contains("limit_avoid_park_near"));
}

TEST_CASE("limit_resolve's YAML keys reach PersistentParams and are validated", "[control][persistent]") {
  unveil::ControlParams cp;
  PersistentParams p;
  unveil::apply_control_yaml_text(
      "persistent: {limit_resolve: true, limit_resolve_roll_weight: 0.3, limit_resolve_length: 0.2}\n", "c.yaml", cp,
      nullptr, &p);
  CHECK(p.limit_resolve);
  CHECK(p.limit_resolve_roll_weight == 0.3);
  CHECK(p.limit_resolve_length == 0.2);
  const PersistentParams d;
  CHECK_FALSE(d.limit_resolve);  // off unless a file sets it
  CHECK(d.limit_resolve_roll_weight == unveil::StepperParams{}.limit_resolve_roll_weight);
  CHECK(d.limit_resolve_length == unveil::StepperParams{}.limit_resolve_length);
  PersistentParams bad;
  bad.limit_resolve_roll_weight = -0.1;
  CHECK(bad.validate().find("limit_resolve_roll_weight") != std::string::npos);
  bad = PersistentParams{};
  bad.limit_resolve_length = 0.0;
  CHECK(bad.validate().find("limit_resolve_length") != std::string::npos);
  CHECK_THROWS_WITH(unveil::apply_control_yaml_text("persistent: {limit_resolve: 2}\n", "c.yaml", cp, nullptr, &p),
                    Catch::Contains("limit_resolve"));
}
