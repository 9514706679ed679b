#include "unveil/render/vine_scene.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "unveil/control/params.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/render/realsense.hpp"

namespace unveil::sim {

namespace {

// SplitMix64: the same stream on every platform (std::uniform_real_distribution is not).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1)); }
  double sign() { return (next() & 1) ? 1.0 : -1.0; }

 private:
  std::uint64_t s_;
};

std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string vec_text(const Eigen::Vector3d& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

bool finite3(const Eigen::Vector3d& v) { return v.allFinite(); }


Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& w) {
  const Eigen::Vector3d a = std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return w.cross(a).normalized();
}

// Rounds to a decimal step (1e-4, 0.01, ...) so that the YAML prints short: round(v * 10^k) / 10^k.
double round_to(double v, double step) {
  const double inv = std::round(1.0 / step);
  return std::round(v * inv) / inv;
}
Eigen::Vector3d round_to(const Eigen::Vector3d& v, double step) {
  return Eigen::Vector3d(round_to(v.x(), step), round_to(v.y(), step), round_to(v.z(), step));
}

double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Validation

std::string Rod::validate(const std::string& name) const {
  if (!finite3(p0_world)) return field_message(name + ".p0", vec_text(p0_world), "must be finite");
  if (!finite3(p1_world)) return field_message(name + ".p1", vec_text(p1_world), "must be finite");
  if ((p1_world - p0_world).norm() < 1e-6) return field_message(name + ".p1", vec_text(p1_world), "must differ from p0");
  if (!(radius > 0.0) || !std::isfinite(radius) || radius > 1.0)
    return field_message(name + ".radius", num(radius), "must be in (0, 1] m");
  return {};
}

std::string Leaf::validate(const std::string& name) const {
  if (!finite3(base_world)) return field_message(name + ".base", vec_text(base_world), "must be finite");
  if (!finite3(stem_world)) return field_message(name + ".stem", vec_text(stem_world), "must be finite");
  if (!finite3(axis_world) || axis_world.norm() < 1e-9) return field_message(name + ".axis", vec_text(axis_world), "must be a non-zero vector");
  if (!finite3(normal_world) || normal_world.norm() < 1e-9)
    return field_message(name + ".normal", vec_text(normal_world), "must be a non-zero vector");
  const Eigen::Vector3d e = axis_world.normalized();
  if ((normal_world.normalized() - normal_world.normalized().dot(e) * e).norm() < 1e-3)
    return field_message(name + ".normal", vec_text(normal_world), "must not be parallel to axis");
  if (!(length > 0.0) || length > 2.0) return field_message(name + ".length", num(length), "must be in (0, 2] m");
  if (!(width > 0.0) || width > 2.0) return field_message(name + ".width", num(width), "must be in (0, 2] m");
  const double rho = 0.5 * std::hypot(length, width);
  if (!std::isfinite(curvature) || std::abs(curvature) * rho >= 0.9)
    return field_message(name + ".curvature", num(curvature), "must satisfy |curvature| * half-diagonal < 0.9 (at most " +
                                                         num(0.9 / rho) + " 1/m for this blade)");
  if (!(lobe >= 0.0 && lobe <= 0.6)) return field_message(name + ".lobe", num(lobe), "must be in [0, 0.6]");
  if (!(stem_radius >= 0.0 && stem_radius <= 0.05)) return field_message(name + ".stem_radius", num(stem_radius), "must be in [0, 0.05] m");
  if (!std::isfinite(phase)) return field_message(name + ".phase", num(phase), "must be finite");
  return {};
}

std::string Cluster::validate(const std::string& name) const {
  if (!finite3(top_world)) return field_message(name + ".top", vec_text(top_world), "must be finite");
  if (!finite3(axis_world) || axis_world.norm() < 1e-9) return field_message(name + ".axis", vec_text(axis_world), "must be a non-zero vector");
  if (!(length > 0.0) || length > 2.0) return field_message(name + ".length", num(length), "must be in (0, 2] m");
  if (!(top_radius > 0.0) || top_radius > 1.0) return field_message(name + ".top_radius", num(top_radius), "must be in (0, 1] m");
  if (!(berry_radius > 0.0) || berry_radius > 0.1) return field_message(name + ".berry_radius", num(berry_radius), "must be in (0, 0.1] m");
  if (berries < 0 || berries > 2000) return field_message(name + ".berries", std::to_string(berries), "must be in [0, 2000]");
  return {};
}

std::string Wind::validate() const {
  if (!(amplitude >= 0.0 && amplitude <= 1.0)) return field_message("wind.amplitude", num(amplitude), "must be in [0, 1] rad");
  if (!(frequency >= 0.0 && frequency <= 50.0)) return field_message("wind.frequency", num(frequency), "must be in [0, 50] Hz");
  return {};
}

std::string VineScene::validate() const {
  for (std::size_t i = 0; i < canes.size(); ++i) {
    const std::string e = canes[i].validate("canes[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  for (std::size_t i = 0; i < wires.size(); ++i) {
    const std::string e = wires[i].validate("wires[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  if (std::string e = stalk.validate("stalk"); !e.empty()) return e;
  if (std::string e = cluster.validate("cluster"); !e.empty()) return e;
  for (std::size_t i = 0; i < leaves.size(); ++i) {
    const std::string e = leaves[i].validate("leaves[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  if (leaves.size() > 1000) return field_message("leaves", std::to_string(leaves.size()) + " leaves", "at most 1000");
  if (std::string e = wind.validate(); !e.empty()) return e;
  if (!(roi_radius > 0.0) || !std::isfinite(roi_radius)) return field_message("roi_radius", num(roi_radius), "must be > 0 m");
  if (!finite3(approach_start.eye_world)) return field_message("approach_start.eye", vec_text(approach_start.eye_world), "must be finite");
  if (approach_start.target_world && !finite3(*approach_start.target_world))
    return field_message("approach_start.target", vec_text(*approach_start.target_world), "must be finite");
  if (approach_start.pose && !approach_start.pose->allFinite()) return field_message("approach_start.pose", "(non-finite)", "must be finite");
  if (!approach_start.pose) {
    const Eigen::Vector3d target = approach_start.target_world ? *approach_start.target_world : roi_center_world();
    if ((target - approach_start.eye_world).norm() < 1e-6)
      return field_message("approach_start.eye", vec_text(approach_start.eye_world), "must differ from the target");
  }
  return {};
}

// ------------------------------------------------------------------------------------------------
// Geometry

std::vector<Eigen::Vector3d> Cluster::berry_centers_world() const {
  std::vector<Eigen::Vector3d> out;
  if (berries <= 0) return out;
  const Eigen::Vector3d w = axis_world.normalized();
  const Eigen::Vector3d e1 = any_perpendicular(w), e2 = w.cross(e1);
  const double min_d2 = (1.75 * berry_radius) * (1.75 * berry_radius);
  Rng rng(seed ^ 0xC1A5ULL);
  const long attempts = 400L * berries;
  for (long a = 0; a < attempts && static_cast<int>(out.size()) < berries; ++a) {
    const double s = berry_radius + rng.uniform() * std::max(length - berry_radius, 0.0);
    const double r_max = std::max(0.0, top_radius * (1.0 - s / length));
    const double rho = r_max * std::sqrt(rng.uniform());
    const double phi = 2.0 * kPi * rng.uniform();
    const Eigen::Vector3d c = top_world + s * w + rho * (std::cos(phi) * e1 + std::sin(phi) * e2);
    bool ok = true;
    for (const auto& q : out) {
      if ((q - c).squaredNorm() < min_d2) { ok = false; break; }
    }
    if (ok) out.push_back(c);
  }
  return out;
}

Eigen::Vector3d VineScene::roi_center_world() const {
  const auto b = cluster.berry_centers_world();
  if (b.empty()) return stalk.p1_world;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : b) c += p;
  return c / static_cast<double>(b.size());
}

Eigen::Isometry3d VineScene::T_world_cam_start() const {
  if (approach_start.pose) return pose_from_vector(*approach_start.pose);
  const Eigen::Vector3d target = approach_start.target_world ? *approach_start.target_world : roi_center_world();
  return look_at(approach_start.eye_world, target);
}

Leaf leaf_at_time(const Leaf& leaf, const Wind& wind, double time_s) {
  if (wind.amplitude == 0.0) return leaf;
  Eigen::Vector3d stem_unit = leaf.stem_world.norm() > 1e-9 ? leaf.stem_world.normalized() : leaf.axis_world.normalized();
  Eigen::Vector3d sway_axis = stem_unit.cross(Eigen::Vector3d::UnitZ());
  sway_axis = sway_axis.norm() > 1e-6 ? sway_axis.normalized() : Eigen::Vector3d::UnitX();
  const double w = 2.0 * kPi * wind.frequency;
  const double theta = wind.amplitude * std::sin(w * time_s + leaf.phase);
  const double psi = 0.5 * wind.amplitude * std::sin(1.37 * w * time_s + 1.3 * leaf.phase + 1.1);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(theta, sway_axis) * Eigen::AngleAxisd(psi, stem_unit)).toRotationMatrix();
  Leaf out = leaf;
  out.stem_world = R * leaf.stem_world;
  out.axis_world = R * leaf.axis_world;
  out.normal_world = R * leaf.normal_world;
  return out;
}

// ------------------------------------------------------------------------------------------------
// Generator

namespace {

Eigen::Vector3d cane_point(const Rod& cane, double x) {
  const Eigen::Vector3d d = cane.p1_world - cane.p0_world;
  const double t = std::clamp((x - cane.p0_world.x()) / d.x(), 0.0, 1.0);
  return cane.p0_world + t * d;
}

Eigen::Vector3d random_unit(Rng& rng) {
  for (;;) {
    const Eigen::Vector3d v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const double n = v.norm();
    if (n > 0.1 && n <= 1.0) return v / n;
  }
}

Rgb leaf_green(Rng& rng) {
  return Rgb{static_cast<std::uint8_t>(rng.integer(45, 80)), static_cast<std::uint8_t>(rng.integer(105, 150)),
             static_cast<std::uint8_t>(rng.integer(25, 55))};
}

// Orthonormal blade frame from a wished normal and a wished "down the blade" direction.
void blade_frame(const Eigen::Vector3d& normal_wish, const Eigen::Vector3d& axis_wish, Eigen::Vector3d& axis,
                 Eigen::Vector3d& normal) {
  normal = normal_wish.normalized();
  axis = axis_wish - axis_wish.dot(normal) * normal;
  if (axis.norm() < 1e-3) axis = any_perpendicular(normal);
  axis.normalize();
}

Leaf finish_leaf(Leaf l) {
  l.base_world = round_to(l.base_world, 1e-4);
  l.stem_world = round_to(l.stem_world, 1e-4);
  l.axis_world = round_to(l.axis_world, 1e-4);
  l.normal_world = round_to(l.normal_world, 1e-4);
  l.length = round_to(l.length, 1e-4);
  l.width = round_to(l.width, 1e-4);
  l.curvature = round_to(l.curvature, 0.01);
  l.lobe = round_to(l.lobe, 0.01);
  l.phase = round_to(l.phase, 0.001);
  return l;
}

// A leaf hanging from the cane, away from the stalk and the cluster.
bool background_leaf(Rng& rng, const VineScene& s, Leaf& out) {
  const Rod& cane = s.canes.front();
  Leaf l;
  const double x = rng.uniform(-0.6, 0.6);
  const double around = rng.uniform(0, 2 * kPi);
  l.base_world = cane_point(cane, x) + cane.radius * Eigen::Vector3d(0, std::cos(around), std::sin(around));
  const double side = rng.sign();
  const Eigen::Vector3d stem_dir =
      Eigen::Vector3d(rng.uniform(-0.4, 0.4), side * rng.uniform(0.4, 1.0), rng.uniform(-0.6, 0.7)).normalized();
  l.stem_world = rng.uniform(0.04, 0.10) * stem_dir;
  l.length = rng.uniform(0.10, 0.17);
  l.width = l.length * rng.uniform(0.9, 1.15);
  Eigen::Vector3d axis_wish = stem_dir + Eigen::Vector3d(rng.uniform(-0.4, 0.4), 0.0, -rng.uniform(0.6, 1.5));
  Eigen::Vector3d normal_wish = Eigen::Vector3d(rng.uniform(-0.5, 0.5), side, rng.uniform(-0.5, 0.5)) + 0.4 * random_unit(rng);
  blade_frame(normal_wish, axis_wish, l.axis_world, l.normal_world);
  l.curvature = rng.uniform(-4.0, 4.0);
  l.lobe = rng.uniform(0.1, 0.3);
  l.color = leaf_green(rng);
  l.phase = rng.uniform(0, 2 * kPi);
  l = finish_leaf(l);
  // Keep clear of the stalk and the cluster (the blade's centre and corners).
  const Eigen::Vector3d e = l.axis_world.normalized();
  const Eigen::Vector3d n = (l.normal_world - l.normal_world.dot(e) * e).normalized();
  const Eigen::Vector3d side_v = n.cross(e);
  const Eigen::Vector3d c0 = l.base_world + l.stem_world + 0.5 * l.length * e;
  const Eigen::Vector3d apex = s.cluster.top_world + s.cluster.length * s.cluster.axis_world.normalized();
  for (double a : {-0.5, 0.0, 0.5}) {
    for (double b : {-0.5, 0.0, 0.5}) {
      const Eigen::Vector3d p = c0 + a * l.length * e + b * l.width * side_v;
      if (segment_distance(p, s.stalk.p0_world, s.stalk.p1_world) < 0.06) return false;
      if (segment_distance(p, s.cluster.top_world, apex) < s.cluster.top_radius + 0.04) return false;
    }
  }
  out = l;
  return true;
}

// A leaf between the approach start and the stalk, covering part of it.
Leaf occluder_leaf(Rng& rng, const VineScene& s, const Eigen::Vector3d& eye_world, int which) {
  const Rod& cane = s.canes.front();
  Leaf l;
  const double along = rng.uniform(0.2, 0.8);
  const Eigen::Vector3d S = s.stalk.p0_world + along * (s.stalk.p1_world - s.stalk.p0_world);
  const Eigen::Vector3d u_app = (S - eye_world).normalized();
  Eigen::Vector3d h = u_app.cross(Eigen::Vector3d::UnitZ());
  h = h.norm() > 1e-6 ? h.normalized() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d vv = h.cross(u_app).normalized();  // up-ish
  l.length = rng.uniform(0.11, 0.16);
  l.width = l.length * rng.uniform(0.95, 1.15);
  const double d = rng.uniform(0.07, 0.13);
  // Alternate: below-and-aside, then beside, then above-and-aside, so that together they leave gaps.
  double ox = 0, oy = 0;
  switch (which % 3) {
    case 0: ox = rng.sign() * rng.uniform(0.1, 0.35) * l.width; oy = -rng.uniform(0.45, 0.6) * l.length; break;
    case 1: ox = rng.sign() * rng.uniform(0.45, 0.6) * l.width; oy = rng.uniform(-0.2, 0.2) * l.length; break;
    default: ox = rng.sign() * rng.uniform(0.2, 0.4) * l.width; oy = rng.uniform(0.45, 0.6) * l.length; break;
  }
  const Eigen::Vector3d C = S - d * u_app + ox * h + oy * vv;
  const Eigen::Vector3d normal_wish = -u_app + 0.35 * random_unit(rng);
  const Eigen::Vector3d axis_wish = Eigen::Vector3d(rng.uniform(-0.4, 0.4), 0.0, -1.0);
  blade_frame(normal_wish, axis_wish, l.axis_world, l.normal_world);
  const Eigen::Vector3d blade_base = C - 0.5 * l.length * l.axis_world;
  const double x = C.x() + rng.uniform(-0.06, 0.06);
  l.base_world = cane_point(cane, x) + cane.radius * Eigen::Vector3d(0, -0.7, -0.7);
  l.stem_world = blade_base - l.base_world;
  l.curvature = rng.uniform(-3.0, 3.0);
  l.lobe = rng.uniform(0.12, 0.25);
  l.color = leaf_green(rng);
  l.phase = rng.uniform(0, 2 * kPi);
  return finish_leaf(l);
}

VineScene generate(std::uint64_t seed, bool vary) {
  Rng rng(seed * 0x2545F4914F6CDD1DULL + 0x1234567ULL);
  VineScene s;
  const double cane_z = vary ? rng.uniform(1.15, 1.35) : 1.3;
  const double slope = vary ? rng.uniform(-0.03, 0.03) : 0.01;
  const double cane_r = vary ? rng.uniform(0.012, 0.018) : 0.015;
  Rod cane;
  cane.p0_world = round_to(Eigen::Vector3d(-0.9, 0.0, cane_z - slope), 1e-4);
  cane.p1_world = round_to(Eigen::Vector3d(0.9, 0.0, cane_z + slope), 1e-4);
  cane.radius = round_to(cane_r, 1e-4);
  cane.color = Rgb{105, 72, 44};
  s.canes.push_back(cane);
  Rod wire;
  wire.radius = 0.0015;
  wire.color = Rgb{158, 160, 166};
  wire.p0_world = round_to(Eigen::Vector3d(-1.2, 0.012, cane_z - slope * 1.2 + cane.radius + 0.0015), 1e-4);
  wire.p1_world = round_to(Eigen::Vector3d(1.2, 0.012, cane_z + slope * 1.2 + cane.radius + 0.0015), 1e-4);
  // The cordon wire runs just in front of and below the cane (a thin occluder across the top of
  // the stalk); the foliage wire 0.25 m above.
  wire.p0_world.y() = wire.p1_world.y() = -0.022;
  wire.p0_world.z() -= 2 * cane.radius + 0.006;
  wire.p1_world.z() -= 2 * cane.radius + 0.006;
  Rod wire2 = wire;
  wire2.p0_world.z() += 0.27;
  wire2.p1_world.z() += 0.27;
  wire2.p0_world.y() = wire2.p1_world.y() = 0.02;
  for (Rod* r : {&wire, &wire2}) {
    r->p0_world = round_to(r->p0_world, 1e-4);
    r->p1_world = round_to(r->p1_world, 1e-4);
    s.wires.push_back(*r);
  }

  const double xs = vary ? rng.uniform(-0.15, 0.15) : 0.0;
  const double stalk_len = vary ? rng.uniform(0.05, 0.07) : 0.06;
  const Eigen::Vector3d tilt = vary ? Eigen::Vector3d(rng.uniform(-0.15, 0.15), rng.uniform(-0.1, 0.1), -1.0)
                                    : Eigen::Vector3d(0.05, 0.0, -1.0);
  s.stalk.radius = 0.004;
  s.stalk.color = Rgb{200, 28, 32};
  s.stalk.p0_world = round_to(cane_point(cane, xs) - Eigen::Vector3d(0, 0, 0.8 * cane.radius), 1e-4);
  s.stalk.p1_world = round_to(s.stalk.p0_world + stalk_len * tilt.normalized(), 1e-4);

  s.cluster.top_world = round_to(s.stalk.p1_world + Eigen::Vector3d(0, 0, 0.002), 1e-4);
  s.cluster.axis_world = vary ? round_to(Eigen::Vector3d(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), -1.0), 1e-4)
                              : Eigen::Vector3d(0.03, 0.0, -1.0);
  s.cluster.length = vary ? round_to(rng.uniform(0.11, 0.17), 1e-4) : 0.14;
  s.cluster.top_radius = vary ? round_to(rng.uniform(0.04, 0.06), 1e-4) : 0.05;
  s.cluster.berry_radius = vary ? round_to(rng.uniform(0.008, 0.0105), 1e-4) : 0.009;
  s.cluster.berries = vary ? rng.integer(40, 80) : 60;
  s.cluster.seed = vary ? (rng.next() % 100000) : 7;

  const Eigen::Vector3d roi = s.roi_center_world();
  const Eigen::Vector3d dir = vary ? Eigen::Vector3d(rng.uniform(-0.25, 0.25), -1.0, rng.uniform(-0.15, 0.15)).normalized()
                                   : Eigen::Vector3d(0.06, -1.0, 0.03).normalized();
  const double dist = vary ? rng.uniform(0.85, 1.0) : 0.95;
  s.approach_start.eye_world = round_to(roi + dist * dir, 1e-4);

  const int n_leaves = vary ? rng.integer(10, 30) : 18;
  const int n_occ = vary ? rng.integer(1, 3) : 2;
  // Occluders: retry until the stalk is partly (not wholly, not at all) hidden from the start.
  Intrinsics small;
  small.fx = small.fy = 227.5;
  small.cx = 160;
  small.cy = 90;
  small.width = 320;
  small.height = 180;
  RenderParams rp;
  rp.intrinsics = small;
  rp.noise_c = 0;
  const Eigen::Isometry3d T_world_cam = s.T_world_cam_start();
  std::vector<Leaf> best;
  double best_score = 1e9;
  for (int attempt = 0; attempt < 30; ++attempt) {
    std::vector<Leaf> occ;
    for (int i = 0; i < n_occ; ++i) occ.push_back(occluder_leaf(rng, s, s.approach_start.eye_world, i + attempt));
    VineScene trial = s;
    trial.leaves = occ;
    VirtualRealSense cam(trial, rp);
    const double f = cam.truth(T_world_cam).visible_fraction;
    const double score = std::abs(f - 0.5);
    if (score < best_score) { best_score = score; best = occ; }
    if (f >= 0.25 && f <= 0.75) break;
  }
  s.leaves = best;
  // Background leaves: anywhere along the cane, but none of them may hide the stalk from the start.
  VineScene alone = s;
  alone.canes.clear();
  alone.wires.clear();
  alone.cluster.berries = 0;
  alone.leaves.clear();
  const long unoccluded = VirtualRealSense(alone, rp).truth(T_world_cam).stalk_pixels_unoccluded;
  int guard = 0;
  while (static_cast<int>(s.leaves.size()) < n_leaves && guard++ < 2000) {
    Leaf l;
    if (!background_leaf(rng, s, l)) continue;
    alone.leaves = {l};
    if (VirtualRealSense(alone, rp).truth(T_world_cam).stalk_pixels_visible < unoccluded) continue;
    s.leaves.push_back(l);
  }
  return s;
}

}  // namespace

VineScene default_scene() { return generate(1, false); }

VineScene random_scene(std::uint64_t seed) { return generate(seed, true); }

// ------------------------------------------------------------------------------------------------
// YAML

namespace {

class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(name_ + ": " + quote_for_message(key) + ": " + what);  // keys are user text: one line
  }
  void keys(const YAML::Node& map, const std::string& key, std::initializer_list<const char*> allowed) const {
    if (!map.IsMap()) fail(key, "expected a mapping");
    for (const auto& kv : map) {
      std::string k;
      try { k = kv.first.as<std::string>(); } catch (const YAML::Exception&) { fail(key, "a key is not a string"); }
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) fail(key.empty() ? k : key + "." + k, "unknown key");
    }
  }
  YAML::Node required(const YAML::Node& map, const std::string& key, const char* field) const {
    const YAML::Node n = map[field];
    if (!n) fail(key.empty() ? std::string(field) : key, std::string("missing key '") + field + "'");
    return n;
  }
  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, "expected a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) fail(key, "must be finite");
      return v;
    } catch (const YAML::Exception&) {
      fail(key, "'" + quote_for_message(n.Scalar()) + "' is not a number");
    }
  }
  long integer(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (v != std::floor(v) || std::abs(v) > 9e15) fail(key, "'" + quote_for_message(n.Scalar()) + "' is not an integer");
    return static_cast<long>(v);
  }
  Eigen::Vector3d vec3(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(key, "expected a list of 3 numbers");
    return Eigen::Vector3d(number(n[0], key + "[0]"), number(n[1], key + "[1]"), number(n[2], key + "[2]"));
  }
  Rgb rgb(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(key, "expected a list of 3 integers 0-255 [r, g, b]");
    Rgb c;
    std::uint8_t* dst[3] = {&c.r, &c.g, &c.b};
    for (int i = 0; i < 3; ++i) {
      const long v = integer(n[i], key + "[" + std::to_string(i) + "]");
      if (v < 0 || v > 255) fail(key + "[" + std::to_string(i) + "]", std::to_string(v) + " is not in 0-255");
      *dst[i] = static_cast<std::uint8_t>(v);
    }
    return c;
  }
  // Optional fields: set dst only when present.
  void opt(const YAML::Node& m, const std::string& key, const char* f, double& dst) const {
    if (m[f]) dst = number(m[f], key + "." + f);
  }
  void opt(const YAML::Node& m, const std::string& key, const char* f, Rgb& dst) const {
    if (m[f]) dst = rgb(m[f], key + "." + f);
  }
  void opt(const YAML::Node& m, const std::string& key, const char* f, Eigen::Vector3d& dst) const {
    if (m[f]) dst = vec3(m[f], key + "." + f);
  }

  Rod rod(const YAML::Node& m, const std::string& key, Rgb default_color) const {
    keys(m, key, {"p0", "p1", "radius", "color"});
    Rod r;
    r.color = default_color;
    r.p0_world = vec3(required(m, key, "p0"), key + ".p0");
    r.p1_world = vec3(required(m, key, "p1"), key + ".p1");
    r.radius = number(required(m, key, "radius"), key + ".radius");
    opt(m, key, "color", r.color);
    return r;
  }

 private:
  std::string name_;
};

}  // namespace

VineScene parse_scene_yaml(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(name + ": malformed YAML: " + quote_for_message(e.msg));
  }
  const Reader rd(name);
  if (!root.IsMap()) throw Error(name + ": expected a mapping (canes, wires, stalk, cluster, leaves, wind, roi_radius, approach_start)");
  rd.keys(root, "", {"canes", "wires", "stalk", "cluster", "leaves", "wind", "roi_radius", "approach_start"});
  VineScene s;
  auto rods = [&](const char* key, Rgb color) {
    std::vector<Rod> out;
    const YAML::Node n = root[key];
    if (!n) return out;
    if (!n.IsSequence()) rd.fail(key, "expected a list");
    for (std::size_t i = 0; i < n.size(); ++i) out.push_back(rd.rod(n[i], std::string(key) + "[" + std::to_string(i) + "]", color));
    return out;
  };
  s.canes = rods("canes", Rgb{105, 72, 44});
  s.wires = rods("wires", Rgb{158, 160, 166});
  s.stalk = rd.rod(rd.required(root, "", "stalk"), "stalk", Rgb{200, 28, 32});

  if (const YAML::Node c = root["cluster"]) {
    rd.keys(c, "cluster", {"top", "axis", "length", "top_radius", "berry_radius", "berries", "seed", "color"});
    s.cluster.top_world = rd.vec3(rd.required(c, "cluster", "top"), "cluster.top");
    rd.opt(c, "cluster", "axis", s.cluster.axis_world);
    rd.opt(c, "cluster", "length", s.cluster.length);
    rd.opt(c, "cluster", "top_radius", s.cluster.top_radius);
    rd.opt(c, "cluster", "berry_radius", s.cluster.berry_radius);
    if (c["berries"]) s.cluster.berries = static_cast<int>(std::clamp(rd.integer(c["berries"], "cluster.berries"), -1L, 100000L));
    if (c["seed"]) {
      const long v = rd.integer(c["seed"], "cluster.seed");
      if (v < 0) rd.fail("cluster.seed", std::to_string(v) + " must be >= 0");
      s.cluster.seed = static_cast<std::uint64_t>(v);
    }
    rd.opt(c, "cluster", "color", s.cluster.color);
  } else {
    s.cluster.berries = 0;
    s.cluster.top_world = s.stalk.p1_world;
  }

  if (const YAML::Node ls = root["leaves"]) {
    if (!ls.IsSequence()) rd.fail("leaves", "expected a list");
    for (std::size_t i = 0; i < ls.size(); ++i) {
      const std::string key = "leaves[" + std::to_string(i) + "]";
      const YAML::Node m = ls[i];
      rd.keys(m, key, {"base", "stem", "axis", "normal", "length", "width", "curvature", "lobe", "stem_radius", "color", "phase"});
      Leaf l;
      l.base_world = rd.vec3(rd.required(m, key, "base"), key + ".base");
      l.stem_world = rd.vec3(rd.required(m, key, "stem"), key + ".stem");
      l.axis_world = rd.vec3(rd.required(m, key, "axis"), key + ".axis");
      l.normal_world = rd.vec3(rd.required(m, key, "normal"), key + ".normal");
      l.length = rd.number(rd.required(m, key, "length"), key + ".length");
      l.width = rd.number(rd.required(m, key, "width"), key + ".width");
      rd.opt(m, key, "curvature", l.curvature);
      rd.opt(m, key, "lobe", l.lobe);
      rd.opt(m, key, "stem_radius", l.stem_radius);
      rd.opt(m, key, "color", l.color);
      rd.opt(m, key, "phase", l.phase);
      s.leaves.push_back(l);
    }
  }
  if (const YAML::Node w = root["wind"]) {
    rd.keys(w, "wind", {"amplitude", "frequency"});
    rd.opt(w, "wind", "amplitude", s.wind.amplitude);
    rd.opt(w, "wind", "frequency", s.wind.frequency);
  }
  if (root["roi_radius"]) s.roi_radius = rd.number(root["roi_radius"], "roi_radius");
  if (const YAML::Node a = root["approach_start"]) {
    rd.keys(a, "approach_start", {"eye", "target", "pose"});
    if (a["pose"]) {
      const YAML::Node p = a["pose"];
      if (!p.IsSequence() || p.size() != 6) rd.fail("approach_start.pose", "expected a list of 6 numbers [x, y, z, rx, ry, rz]");
      Eigen::Matrix<double, 6, 1> v;
      for (int i = 0; i < 6; ++i) v(i) = rd.number(p[i], "approach_start.pose[" + std::to_string(i) + "]");
      s.approach_start.pose = v;
      if (a["eye"] || a["target"]) rd.fail("approach_start", "give either pose or eye/target, not both");
    } else {
      s.approach_start.eye_world = rd.vec3(rd.required(a, "approach_start", "eye"), "approach_start.eye");
      if (a["target"]) s.approach_start.target_world = rd.vec3(a["target"], "approach_start.target");
    }
  } else {
    // No approach start given: 0.95 m in front (-y) of the ROI centre. The cluster is checked
    // first: the berry packing behind roi_center_world() costs O(berries^2), so a count beyond the
    // validated range is refused before it is packed.
    if (const std::string e = s.cluster.validate("cluster"); !e.empty()) throw Error(name + ": " + e);
    s.approach_start.eye_world = s.roi_center_world() + Eigen::Vector3d(0, -0.95, 0);
  }
  const std::string err = s.validate();
  if (!err.empty()) throw Error(name + ": " + err);
  return s;
}

VineScene load_scene_yaml(const std::string& path) { return parse_scene_yaml(read_file_bytes(path), path); }

std::string scene_to_yaml(const VineScene& s) {
  std::ostringstream os;
  auto rgb = [](const Rgb& c) {
    return "[" + std::to_string(c.r) + ", " + std::to_string(c.g) + ", " + std::to_string(c.b) + "]";
  };
  auto rod = [&](const Rod& r) {
    return "{p0: " + vec_text(r.p0_world) + ", p1: " + vec_text(r.p1_world) + ", radius: " + num(r.radius) +
           ", color: " + rgb(r.color) + "}";
  };
  os << "# unveil mock vine scene: world frame, z up, metres, colours 0-255.\n"
        "# canes / wires / stalk: capped cylinders p0 -> p1. The stalk is the object of interest (label 1).\n"
        "# cluster: berries packed (seeded) in a cone from top along axis; ROI centre = berry centroid.\n"
        "# leaves: stem (petiole) from base to base+stem, then a blade of length x width along axis,\n"
        "#   normal (orthogonalised to axis), curvature [1/m], lobe depth, wind phase [rad].\n"
        "# wind: sway amplitude [rad] and frequency [Hz]; approach_start: camera eye/target (or pose).\n";
  os << "roi_radius: " << num(s.roi_radius) << "\n";
  os << "canes:\n";
  for (const auto& r : s.canes) os << "  - " << rod(r) << "\n";
  if (s.canes.empty()) os << "  []\n";
  os << "wires:\n";
  for (const auto& r : s.wires) os << "  - " << rod(r) << "\n";
  if (s.wires.empty()) os << "  []\n";
  os << "stalk: " << rod(s.stalk) << "\n";
  const Cluster& c = s.cluster;
  os << "cluster: {top: " << vec_text(c.top_world) << ", axis: " << vec_text(c.axis_world) << ", length: " << num(c.length)
     << ", top_radius: " << num(c.top_radius) << ", berry_radius: " << num(c.berry_radius) << ", berries: " << c.berries
     << ", seed: " << c.seed << ", color: " << rgb(c.color) << "}\n";
  os << "wind: {amplitude: " << num(s.wind.amplitude) << ", frequency: " << num(s.wind.frequency) << "}\n";
  os << "approach_start: {";
  if (s.approach_start.pose) {
    const auto& p = *s.approach_start.pose;
    os << "pose: [" << num(p(0)) << ", " << num(p(1)) << ", " << num(p(2)) << ", " << num(p(3)) << ", " << num(p(4)) << ", "
       << num(p(5)) << "]";
  } else {
    os << "eye: " << vec_text(s.approach_start.eye_world);
    if (s.approach_start.target_world) os << ", target: " << vec_text(*s.approach_start.target_world);
  }
  os << "}\n";
  os << "leaves:\n";
  for (const auto& l : s.leaves) {
    os << "  - {base: " << vec_text(l.base_world) << ", stem: " << vec_text(l.stem_world) << ", axis: " << vec_text(l.axis_world)
       << ", normal: " << vec_text(l.normal_world) << ",\n     length: " << num(l.length) << ", width: " << num(l.width)
       << ", curvature: " << num(l.curvature) << ", lobe: " << num(l.lobe) << ", stem_radius: " << num(l.stem_radius)
       << ", color: " << rgb(l.color) << ", phase: " << num(l.phase) << "}\n";
  }
  if (s.leaves.empty()) os << "  []\n";
  return os.str();
}

}  // namespace unveil::sim
