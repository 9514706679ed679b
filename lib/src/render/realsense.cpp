#include "unveil/render/realsense.hpp"

#include "unveil/control/params.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "unveil/core/error.hpp"

namespace unveil::sim {

namespace {

constexpr float kTMin = 1e-4f;  // nearest ray parameter (= depth) a surface may have [m]
constexpr std::uint16_t kNoPrim = 0xFFFF;

std::string num(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Acklam's rational approximation of the standard normal quantile (|error| < 1.2e-9).
double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00};
  const double plow = 0.02425;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - plow) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// A standard normal sample from 64 random bits: the quantile function tabulated at 4096 bins and
// interpolated linearly (a few ns instead of Box-Muller's log/sqrt/cos; tails cut at ~3.7 sigma).
class NormalTable {
 public:
  NormalTable() {
    constexpr int n = kBins;
    for (int i = 0; i <= n; ++i) {
      const double p = std::clamp(static_cast<double>(i) / n, 0.5 / n, 1.0 - 0.5 / n);
      q_[i] = static_cast<float>(normal_quantile(p));
    }
  }
  float sample(std::uint64_t bits) const {
    const std::uint32_t hi = static_cast<std::uint32_t>(bits >> 32);
    const std::uint32_t bin = hi >> (32 - kBits);
    const float frac = static_cast<float>(hi & ((1u << (32 - kBits)) - 1u)) * (1.0f / static_cast<float>(1u << (32 - kBits)));
    return q_[bin] + frac * (q_[bin + 1] - q_[bin]);
  }

 private:
  static constexpr int kBits = 12, kBins = 1 << kBits;
  std::array<float, kBins + 1> q_{};
};

const NormalTable& normal_table() {
  static const NormalTable t;
  return t;
}

enum class PrimType : std::uint8_t { sphere, cylinder, leaf };

struct Object {
  Kind kind;
  Rgb color;
};

// A primitive in the world frame.
struct WorldPrim {
  PrimType type = PrimType::sphere;
  std::uint16_t object = 0;
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // sphere: centre; cylinder: p0; leaf: blade centre
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // cylinder: p1
  double r = 0;                                 // sphere / cylinder radius
  // leaf only
  Eigen::Vector3d e = Eigen::Vector3d::Zero(), side = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
  double hl = 0, hw = 0, k = 0, lobe = 0;
};

// The same in the camera frame, single precision, with its screen rectangle.
struct CamPrim {
  PrimType type = PrimType::sphere;
  std::uint16_t object = 0;
  int u0 = 0, u1 = -1, v0 = 0, v1 = -1;
  Eigen::Vector3f a = Eigen::Vector3f::Zero(), w = Eigen::Vector3f::Zero(), e = Eigen::Vector3f::Zero(),
                  side = Eigen::Vector3f::Zero(), n = Eigen::Vector3f::Zero(), S = Eigen::Vector3f::Zero();
  float r2 = 0, h = 0, cc = 0;  // sphere: cc = |c|^2 - r^2; cylinder: h length, r2, cc = |m_perp|^2 - r^2
  float mw = 0;                  // cylinder: m.w with m = -p0
  Eigen::Vector3f m_perp = Eigen::Vector3f::Zero();  // cylinder
  float hl = 0, hw = 0, inv_hl = 0, inv_hw = 0, lobe = 0, nd = 0, R2 = 0, k = 0;
  float zmin = 0;  // nearest depth of the bounding box (primitives are drawn front to back)
  bool flat = true;
};

inline float sphere_hit(const CamPrim& p, float ax, float by) {
  const float A = ax * ax + by * by + 1.0f;
  const float B = ax * p.a.x() + by * p.a.y() + p.a.z();  // d . c
  const float disc = B * B - A * p.cc;
  if (disc < 0.0f) return -1.0f;
  const float sq = std::sqrt(disc);
  float t = (B - sq) / A;
  if (t < kTMin) t = (B + sq) / A;
  return t;
}

inline float cylinder_hit(const CamPrim& p, float ax, float by) {
  const float dw = ax * p.w.x() + by * p.w.y() + p.w.z();
  const float dd = ax * ax + by * by + 1.0f;
  const float A = dd - dw * dw;
  const float Bh = ax * p.m_perp.x() + by * p.m_perp.y() + p.m_perp.z();  // m_perp . d
  float best = std::numeric_limits<float>::infinity();
  if (A > 1e-9f) {
    const float disc = Bh * Bh - A * p.cc;
    if (disc >= 0.0f) {
      const float sq = std::sqrt(disc);
      const float t1 = (-Bh - sq) / A;
      const float s1 = t1 * dw + p.mw;
      if (t1 > kTMin && s1 >= 0.0f && s1 <= p.h) {
        best = t1;
      } else {
        const float t2 = (-Bh + sq) / A;
        const float s2 = t2 * dw + p.mw;
        if (t2 > kTMin && s2 >= 0.0f && s2 <= p.h) best = t2;
      }
    }
  }
  if (std::abs(dw) > 1e-9f) {
    // Caps at s = 0 and s = h: radial distance^2 = |t d + m|^2 - s^2 with s = 0 or h.
    for (int c = 0; c < 2; ++c) {
      const float s = c == 0 ? 0.0f : p.h;
      const float t = (s - p.mw) / dw;
      if (t <= kTMin || t >= best) continue;
      // m = -p0 in camera coordinates is -a
      const float qx = t * ax - p.a.x(), qy = t * by - p.a.y(), qz = t - p.a.z();
      const float rad2 = qx * qx + qy * qy + qz * qz - s * s;
      if (rad2 <= p.r2) best = t;
    }
  }
  return best == std::numeric_limits<float>::infinity() ? -1.0f : best;
}

inline bool in_outline(const CamPrim& p, float du, float dv) {
  const float x = du * p.inv_hl, y = dv * p.inv_hw;
  const float rho2 = x * x + y * y;
  if (rho2 > 1.0f) return false;
  if (p.lobe <= 0.0f) return true;
  const float rho = std::sqrt(rho2);
  if (rho < 1e-6f) return true;
  const float c = x / rho;
  const float c2 = c * c;
  const float cos5 = c * (16.0f * c2 * c2 - 20.0f * c2 + 5.0f);  // cos(5 phi), Chebyshev T5
  return rho <= 1.0f - p.lobe * 0.5f * (1.0f - cos5);
}

// Nearest hit of the blade with depth below z_limit (the z-buffer's), else -1.
inline float leaf_hit(const CamPrim& p, float ax, float by, float z_limit = std::numeric_limits<float>::infinity()) {
  if (p.flat) {
    const float nd = ax * p.n.x() + by * p.n.y() + p.n.z();
    if (std::abs(nd) < 1e-9f) return -1.0f;
    const float t = p.nd / nd;
    if (t <= kTMin || t >= z_limit) return -1.0f;
    const float qx = t * ax - p.a.x(), qy = t * by - p.a.y(), qz = t - p.a.z();
    const float du = qx * p.e.x() + qy * p.e.y() + qz * p.e.z();
    const float dv = qx * p.side.x() + qy * p.side.y() + qz * p.side.z();
    return in_outline(p, du, dv) ? t : -1.0f;
  }
  // Spherical cap: sphere centre S, radius^2 R2 (cc = |S|^2 - R2); only the half around a.
  const float A = ax * ax + by * by + 1.0f;
  const float B = ax * p.S.x() + by * p.S.y() + p.S.z();
  const float disc = B * B - A * p.cc;
  if (disc < 0.0f) return -1.0f;
  const float sq = std::sqrt(disc);
  for (int i = 0; i < 2; ++i) {
    const float t = (B + (i == 0 ? -sq : sq)) / A;
    if (t >= z_limit) break;
    if (t <= kTMin) continue;
    const float qx = t * ax - p.a.x(), qy = t * by - p.a.y(), qz = t - p.a.z();
    // Same half as the blade centre: (P - S).(a - S) > 0, with a - S = -n/k.
    const float px = t * ax - p.S.x(), py = t * by - p.S.y(), pz = t - p.S.z();
    const float side_of = -(px * p.n.x() + py * p.n.y() + pz * p.n.z()) * p.k;
    if (side_of <= 0.0f) continue;
    const float du = qx * p.e.x() + qy * p.e.y() + qz * p.e.z();
    const float dv = qx * p.side.x() + qy * p.side.y() + qz * p.side.z();
    if (in_outline(p, du, dv)) return t;
  }
  return -1.0f;
}

inline float prim_hit(const CamPrim& p, float ax, float by) {
  switch (p.type) {
    case PrimType::sphere: return sphere_hit(p, ax, by);
    case PrimType::cylinder: return cylinder_hit(p, ax, by);
    default: return leaf_hit(p, ax, by);
  }
}

// Unit normal at the camera-frame point q on primitive p.
Eigen::Vector3f prim_normal(const CamPrim& p, const Eigen::Vector3f& q) {
  switch (p.type) {
    case PrimType::sphere: return (q - p.a).normalized();
    case PrimType::cylinder: {
      const Eigen::Vector3f rel = q - p.a;
      const float s = rel.dot(p.w);
      const Eigen::Vector3f radial = rel - s * p.w;
      if (radial.squaredNorm() < 0.98f * p.r2) return p.w;  // on a cap
      return radial.normalized();
    }
    default: return p.flat ? p.n : (q - p.S).normalized();
  }
}

Rgb shade(const Rgb& c, float f) {
  auto ch = [f](std::uint8_t v) { return static_cast<std::uint8_t>(std::min(255.0f, std::round(static_cast<float>(v) * f))); };
  return Rgb{ch(c.r), ch(c.g), ch(c.b)};
}

Rgb jitter(const Rgb& c, std::uint64_t key, int amount) {
  const std::uint64_t h = mix64(key);
  auto ch = [&](std::uint8_t v, int shift) {
    const int d = static_cast<int>((h >> shift) % static_cast<std::uint64_t>(2 * amount + 1)) - amount;
    return static_cast<std::uint8_t>(std::clamp(static_cast<int>(v) + d, 0, 255));
  };
  return Rgb{ch(c.r, 0), ch(c.g, 16), ch(c.b, 32)};
}

void push_rod(std::vector<WorldPrim>& out, const Rod& rod, std::uint16_t object, double max_chunk) {
  const Eigen::Vector3d d = rod.p1_world - rod.p0_world;
  const int chunks = std::max(1, static_cast<int>(std::ceil(d.norm() / max_chunk)));
  for (int i = 0; i < chunks; ++i) {
    WorldPrim p;
    p.type = PrimType::cylinder;
    p.object = object;
    p.a = rod.p0_world + d * (static_cast<double>(i) / chunks);
    p.b = rod.p0_world + d * (static_cast<double>(i + 1) / chunks);
    p.r = rod.radius;
    out.push_back(p);
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------------

std::string Intrinsics::validate() const {
  if (!(fx > 0.0) || !std::isfinite(fx)) return field_message("intrinsics.fx", num(fx), "must be > 0");
  if (!(fy > 0.0) || !std::isfinite(fy)) return field_message("intrinsics.fy", num(fy), "must be > 0");
  if (!std::isfinite(cx)) return field_message("intrinsics.cx", num(cx), "must be finite");
  if (!std::isfinite(cy)) return field_message("intrinsics.cy", num(cy), "must be finite");
  if (width < 1 || width > 8192) return field_message("intrinsics.width", std::to_string(width), "must be in [1, 8192]");
  if (height < 1 || height > 8192) return field_message("intrinsics.height", std::to_string(height), "must be in [1, 8192]");
  if (!(min_depth > 0.0) || !std::isfinite(min_depth)) return field_message("intrinsics.min_depth", num(min_depth), "must be > 0");
  if (!(max_depth > min_depth) || !std::isfinite(max_depth))
    return field_message("intrinsics.max_depth", num(max_depth), "must be finite and > min_depth (" + num(min_depth) + ")");
  if (!(depth_unit >= 0.0 && depth_unit <= 0.1)) return field_message("intrinsics.depth_unit", num(depth_unit), "must be in [0, 0.1] m");
  return {};
}

Eigen::Vector2d Intrinsics::project(const Eigen::Vector3d& p_cam) const {
  return Eigen::Vector2d(fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy);
}

Eigen::Vector3d Intrinsics::back_project(double u, double v, double z) const {
  return Eigen::Vector3d((u - cx) / fx * z, (v - cy) / fy * z, z);
}

std::string RenderParams::validate() const {
  if (std::string e = intrinsics.validate(); !e.empty()) return e;
  if (!(noise_c >= 0.0 && noise_c <= 1.0)) return field_message("noise_c", num(noise_c), "must be in [0, 1] 1/m");
  if (!std::isfinite(time_s)) return field_message("time_s", num(time_s), "must be finite");
  return {};
}

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::none: return "none";
    case Kind::stalk: return "stalk";
    case Kind::berry: return "berry";
    case Kind::leaf: return "leaf";
    case Kind::leaf_stem: return "leaf_stem";
    case Kind::cane: return "cane";
    case Kind::wire: return "wire";
  }
  return "?";
}

Eigen::Isometry3d look_at(const Eigen::Vector3d& eye_world, const Eigen::Vector3d& target_world) {
  const Eigen::Vector3d z = (target_world - eye_world).normalized();
  const Eigen::Vector3d down(0, 0, -1);
  Eigen::Vector3d y = down - down.dot(z) * z;
  if (y.norm() < 1e-9) {
    const Eigen::Vector3d wy = Eigen::Vector3d::UnitY();
    y = wy - wy.dot(z) * z;
  }
  y.normalize();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye_world;
  return T;
}

Eigen::Isometry3d pose_from_vector(const Eigen::Matrix<double, 6, 1>& v) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = v.head<3>();
  const Eigen::Vector3d r = v.tail<3>();
  const double angle = r.norm();
  if (angle > 0.0) T.linear() = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
  return T;
}

Cloud undersample_every(const Cloud& cloud, int every) {
  if (every < 1) throw Error("undersample: every = " + std::to_string(every) + ": must be >= 1");
  Cloud out;
  out.points.reserve(cloud.points.size() / static_cast<std::size_t>(every) + 1);
  for (std::size_t k = 0; k < cloud.points.size(); k += static_cast<std::size_t>(every)) out.points.push_back(cloud.points[k]);
  if (cloud.height > 1 && cloud.width % static_cast<std::uint32_t>(every) == 0) {
    out.width = cloud.width / static_cast<std::uint32_t>(every);
    out.height = cloud.height;
  } else {
    out.width = static_cast<std::uint32_t>(out.points.size());
    out.height = 1;
  }
  out.is_dense = cloud.is_dense;
  return out;
}

// ------------------------------------------------------------------------------------------------

struct VirtualRealSense::Impl {
  std::vector<Object> objects;
  std::vector<WorldPrim> static_prims;  // canes, wires, stalk, berries
  std::uint16_t stalk_object = 0;
  std::vector<std::uint16_t> leaf_objects, stem_objects;
  double posed_time = std::numeric_limits<double>::quiet_NaN();
  std::vector<WorldPrim> leaf_prims;  // at posed_time
  std::vector<CamPrim> cam;           // per render
  std::vector<float> zbuf;
  std::vector<std::uint16_t> ibuf;
  std::vector<float> ax, by;
  Frame frame;

  void build(const VineScene& s) {
    auto add_object = [&](Kind k, Rgb c) {
      if (objects.size() >= kNoPrim - 1) throw Error("scene: too many objects");
      objects.push_back({k, c});
      return static_cast<std::uint16_t>(objects.size() - 1);
    };
    stalk_object = add_object(Kind::stalk, s.stalk.color);
    push_rod(static_prims, s.stalk, stalk_object, 1e9);
    for (const Rod& r : s.canes) push_rod(static_prims, r, add_object(Kind::cane, r.color), 0.1);
    for (const Rod& r : s.wires) push_rod(static_prims, r, add_object(Kind::wire, r.color), 0.1);
    const auto berries = s.cluster.berry_centers_world();
    for (std::size_t i = 0; i < berries.size(); ++i) {
      WorldPrim p;
      p.type = PrimType::sphere;
      p.object = add_object(Kind::berry, jitter(s.cluster.color, s.cluster.seed * 7919 + i, 12));
      p.a = berries[i];
      p.r = s.cluster.berry_radius;
      static_prims.push_back(p);
    }
    for (std::size_t i = 0; i < s.leaves.size(); ++i) {
      const Rgb& c = s.leaves[i].color;
      leaf_objects.push_back(add_object(Kind::leaf, c));
      const Rgb stem_color{static_cast<std::uint8_t>(std::min(255, c.r + 40)), static_cast<std::uint8_t>(c.g * 0.85),
                           static_cast<std::uint8_t>(c.b)};
      stem_objects.push_back(add_object(Kind::leaf_stem, stem_color));
    }
    if (static_prims.size() + 2 * s.leaves.size() >= kNoPrim) throw Error("scene: too many primitives");
  }

  void pose_leaves(const VineScene& s, double time_s) {
    if (time_s == posed_time) return;
    leaf_prims.clear();
    for (std::size_t i = 0; i < s.leaves.size(); ++i) {
      const Leaf l = leaf_at_time(s.leaves[i], s.wind, time_s);
      const Eigen::Vector3d blade_base = l.base_world + l.stem_world;
      if (l.stem_radius > 0.0 && l.stem_world.norm() > 1e-6) {
        WorldPrim p;
        p.type = PrimType::cylinder;
        p.object = stem_objects[i];
        p.a = l.base_world;
        p.b = blade_base;
        p.r = l.stem_radius;
        leaf_prims.push_back(p);
      }
      WorldPrim p;
      p.type = PrimType::leaf;
      p.object = leaf_objects[i];
      p.e = l.axis_world.normalized();
      p.n = (l.normal_world - l.normal_world.dot(p.e) * p.e).normalized();
      p.side = p.n.cross(p.e);
      p.hl = 0.5 * l.length;
      p.hw = 0.5 * l.width;
      p.a = blade_base + p.hl * p.e;
      p.k = l.curvature;
      p.lobe = l.lobe;
      leaf_prims.push_back(p);
    }
    posed_time = time_s;
  }

  // Projects camera-frame bounding points to a clipped screen rectangle; false if nothing to draw.
  static bool rect_of(const Eigen::Vector3f* pts, int n, const Intrinsics& K, float max_depth, CamPrim& cp) {
    float zmin = std::numeric_limits<float>::infinity(), zmax = -zmin;
    for (int i = 0; i < n; ++i) { zmin = std::min(zmin, pts[i].z()); zmax = std::max(zmax, pts[i].z()); }
    if (zmax <= kTMin || zmin > max_depth) return false;
    cp.zmin = zmin;
    if (zmin <= 1e-3f) {
      cp.u0 = 0; cp.v0 = 0; cp.u1 = K.width - 1; cp.v1 = K.height - 1;
      return true;
    }
    float umin = std::numeric_limits<float>::infinity(), umax = -umin, vmin = umin, vmax = -umin;
    for (int i = 0; i < n; ++i) {
      const float u = static_cast<float>(K.fx) * pts[i].x() / pts[i].z() + static_cast<float>(K.cx);
      const float v = static_cast<float>(K.fy) * pts[i].y() / pts[i].z() + static_cast<float>(K.cy);
      umin = std::min(umin, u); umax = std::max(umax, u); vmin = std::min(vmin, v); vmax = std::max(vmax, v);
    }
    const float W = static_cast<float>(K.width - 1), H = static_cast<float>(K.height - 1);
    if (umax < 0.0f || vmax < 0.0f || umin > W || vmin > H) return false;
    cp.u0 = static_cast<int>(std::floor(std::max(umin, 0.0f)));
    cp.u1 = static_cast<int>(std::ceil(std::min(umax, W)));
    cp.v0 = static_cast<int>(std::floor(std::max(vmin, 0.0f)));
    cp.v1 = static_cast<int>(std::ceil(std::min(vmax, H)));
    return cp.u0 <= cp.u1 && cp.v0 <= cp.v1;
  }

  static bool to_camera(const WorldPrim& wp, const Eigen::Isometry3d& T_cam_world, const Intrinsics& K, CamPrim& cp) {
    cp.type = wp.type;
    cp.object = wp.object;
    const Eigen::Matrix3d R = T_cam_world.linear();
    const float maxd = static_cast<float>(K.max_depth);
    Eigen::Vector3f pts[16];
    switch (wp.type) {
      case PrimType::sphere: {
        const Eigen::Vector3d c = T_cam_world * wp.a;
        cp.a = c.cast<float>();
        cp.r2 = static_cast<float>(wp.r * wp.r);
        cp.cc = static_cast<float>(c.squaredNorm() - wp.r * wp.r);
        for (int i = 0; i < 8; ++i)
          pts[i] = (c + wp.r * Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1)).cast<float>();
        return rect_of(pts, 8, K, maxd, cp);
      }
      case PrimType::cylinder: {
        const Eigen::Vector3d p0 = T_cam_world * wp.a, p1 = T_cam_world * wp.b;
        const Eigen::Vector3d w = (p1 - p0).normalized();
        const Eigen::Vector3d m = -p0;
        const Eigen::Vector3d m_perp = m - m.dot(w) * w;
        cp.a = p0.cast<float>();
        cp.w = w.cast<float>();
        cp.h = static_cast<float>((p1 - p0).norm());
        cp.r2 = static_cast<float>(wp.r * wp.r);
        cp.mw = static_cast<float>(m.dot(w));
        cp.m_perp = m_perp.cast<float>();
        cp.cc = static_cast<float>(m_perp.squaredNorm() - wp.r * wp.r);
        for (int i = 0; i < 8; ++i) {
          const Eigen::Vector3d o = wp.r * Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
          pts[i] = (p0 + o).cast<float>();
          pts[8 + i] = (p1 + o).cast<float>();
        }
        return rect_of(pts, 16, K, maxd, cp);
      }
      case PrimType::leaf: {
        const Eigen::Vector3d c0 = T_cam_world * wp.a;
        const Eigen::Vector3d e = R * wp.e, side = R * wp.side, n = R * wp.n;
        cp.a = c0.cast<float>();
        cp.e = e.cast<float>();
        cp.side = side.cast<float>();
        cp.n = n.cast<float>();
        cp.hl = static_cast<float>(wp.hl);
        cp.hw = static_cast<float>(wp.hw);
        cp.inv_hl = static_cast<float>(1.0 / wp.hl);
        cp.inv_hw = static_cast<float>(1.0 / wp.hw);
        cp.lobe = static_cast<float>(wp.lobe);
        cp.flat = wp.k == 0.0;
        cp.nd = static_cast<float>(n.dot(c0));
        cp.k = static_cast<float>(wp.k);
        double sag = 0.0;
        if (!cp.flat) {
          const double Rr = 1.0 / std::abs(wp.k);
          const Eigen::Vector3d S = c0 + n / wp.k;
          cp.S = S.cast<float>();
          cp.R2 = static_cast<float>(Rr * Rr);
          cp.cc = static_cast<float>(S.squaredNorm() - Rr * Rr);
          const double rho2 = wp.hl * wp.hl + wp.hw * wp.hw;
          sag = (Rr - std::sqrt(std::max(Rr * Rr - rho2, 0.0))) * (wp.k > 0 ? 1.0 : -1.0);
        }
        int i = 0;
        for (double sa : {-1.0, 1.0})
          for (double sb : {-1.0, 1.0})
            for (double sc : {0.0, 1.0}) pts[i++] = (c0 + sa * wp.hl * e + sb * wp.hw * side + sc * sag * n).cast<float>();
        return rect_of(pts, 8, K, maxd, cp);
      }
    }
    return false;
  }

  void prepare(const VineScene& s, const Eigen::Isometry3d& T_world_cam, const RenderParams& rp) {
    const std::string err = rp.validate();
    if (!err.empty()) throw Error("render: " + err);
    const Intrinsics& K = rp.intrinsics;
    pose_leaves(s, rp.time_s);
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    cam.clear();
    CamPrim cp;
    for (const auto* list : {&static_prims, &leaf_prims})
      for (const WorldPrim& wp : *list)
        if (to_camera(wp, T_cam_world, K, cp)) cam.push_back(cp);
    // Front to back, so that the leaves' depth early-out skips most hidden pixels.
    std::stable_sort(cam.begin(), cam.end(), [](const CamPrim& a, const CamPrim& b) { return a.zmin < b.zmin; });
    const std::size_t n = static_cast<std::size_t>(K.width) * K.height;
    zbuf.assign(n, std::numeric_limits<float>::infinity());
    ibuf.assign(n, kNoPrim);
    ax.resize(K.width);
    by.resize(K.height);
    for (int u = 0; u < K.width; ++u) ax[u] = static_cast<float>((u - K.cx) / K.fx);
    for (int v = 0; v < K.height; ++v) by[v] = static_cast<float>((v - K.cy) / K.fy);
    const int W = K.width;
    for (std::size_t pi = 0; pi < cam.size(); ++pi) {
      const CamPrim& p = cam[pi];
      const std::uint16_t id = static_cast<std::uint16_t>(pi);
      for (int v = p.v0; v <= p.v1; ++v) {
        const float b = by[v];
        float* zrow = zbuf.data() + static_cast<std::size_t>(v) * W;
        std::uint16_t* irow = ibuf.data() + static_cast<std::size_t>(v) * W;
        switch (p.type) {
          case PrimType::sphere:
            for (int u = p.u0; u <= p.u1; ++u) {
              const float t = sphere_hit(p, ax[u], b);
              if (t > kTMin && t < zrow[u]) { zrow[u] = t; irow[u] = id; }
            }
            break;
          case PrimType::cylinder:
            for (int u = p.u0; u <= p.u1; ++u) {
              const float t = cylinder_hit(p, ax[u], b);
              if (t > kTMin && t < zrow[u]) { zrow[u] = t; irow[u] = id; }
            }
            break;
          case PrimType::leaf:
            for (int u = p.u0; u <= p.u1; ++u) {
              const float t = leaf_hit(p, ax[u], b, zrow[u]);
              if (t > kTMin && t < zrow[u]) { zrow[u] = t; irow[u] = id; }
            }
            break;
        }
      }
    }
  }

  GroundTruth count_truth(const RenderParams& rp) const {
    GroundTruth g;
    const Intrinsics& K = rp.intrinsics;
    const float zmin = static_cast<float>(K.min_depth), zmax = static_cast<float>(K.max_depth);
    for (std::size_t pi = 0; pi < cam.size(); ++pi) {
      const CamPrim& p = cam[pi];
      if (objects[p.object].kind != Kind::stalk) continue;
      for (int v = p.v0; v <= p.v1; ++v) {
        for (int u = p.u0; u <= p.u1; ++u) {
          const float t = prim_hit(p, ax[u], by[v]);
          if (!(t > kTMin && t >= zmin && t <= zmax)) continue;
          ++g.stalk_pixels_unoccluded;
          const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
          if (ibuf[i] != kNoPrim && objects[cam[ibuf[i]].object].kind == Kind::stalk && zbuf[i] >= zmin && zbuf[i] <= zmax)
            ++g.stalk_pixels_visible;
        }
      }
    }
    g.visible_fraction = g.stalk_pixels_unoccluded > 0
                             ? static_cast<double>(g.stalk_pixels_visible) / static_cast<double>(g.stalk_pixels_unoccluded)
                             : 0.0;
    return g;
  }

  void fill_frame(const RenderParams& rp) {
    const Intrinsics& K = rp.intrinsics;
    const std::size_t n = static_cast<std::size_t>(K.width) * K.height;
    Cloud& cloud = frame.cloud;
    cloud.points.resize(n);
    cloud.width = static_cast<std::uint32_t>(K.width);
    cloud.height = static_cast<std::uint32_t>(K.height);
    cloud.is_dense = false;
    frame.depth.resize(n);
    frame.kind.resize(n);
    const float zmin = static_cast<float>(K.min_depth), zmax = static_cast<float>(K.max_depth);
    const float c = static_cast<float>(rp.noise_c);
    const float bad = rp.invalid == InvalidMode::nan ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    const NormalTable& gauss = normal_table();
    const float unit = static_cast<float>(K.depth_unit);
    const float inv_unit = unit > 0.0f ? 1.0f / unit : 0.0f;
    const std::uint64_t key = mix64(rp.seed * 0x9E3779B97F4A7C15ULL + 0x5851F42D4C957F2DULL);
    for (int v = 0; v < K.height; ++v) {
      const float b = by[v];
      for (int u = 0; u < K.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
        Point& pt = cloud.points[i];
        const std::uint16_t id = ibuf[i];
        pt.label = 0;
        if (id == kNoPrim) {
          frame.depth[i] = 0.0f;
          frame.kind[i] = Kind::none;
          pt.x = pt.y = pt.z = bad;
          pt.rgba = 0;
          continue;
        }
        const CamPrim& p = cam[id];
        const Object& obj = objects[p.object];
        const float z = zbuf[i];
        frame.depth[i] = z;
        frame.kind[i] = obj.kind;
        if (z < zmin || z > zmax) {
          pt.x = pt.y = pt.z = bad;
          pt.rgba = 0;
          continue;
        }
        const float a = ax[u];
        const Eigen::Vector3f q(a * z, b * z, z);
        const Eigen::Vector3f nrm = prim_normal(p, q);
        const float cosv = std::abs(nrm.dot(q)) / q.norm();
        const Rgb col = shade(obj.color, 0.45f + 0.6f * cosv);
        float zn = z;
        if (c > 0.0f) zn = z + c * z * z * gauss.sample(mix64(key + i));
        if (unit > 0.0f) zn = std::max(unit, std::round(zn * inv_unit) * unit);
        pt.x = a * zn;
        pt.y = b * zn;
        pt.z = zn;
        pt.r = col.r;
        pt.g = col.g;
        pt.b = col.b;
        pt.a = 255;
        pt.label = obj.kind == Kind::stalk ? kOoiLabel : 0u;
      }
    }
  }
};

VirtualRealSense::VirtualRealSense(VineScene scene, RenderParams params)
    : scene_(std::move(scene)), params_(params), impl_(new Impl) {
  const std::string err = scene_.validate();
  if (!err.empty()) {
    delete impl_;
    throw Error("scene: " + err);
  }
  try {
    impl_->build(scene_);
  } catch (...) {
    delete impl_;
    throw;
  }
}

VirtualRealSense::~VirtualRealSense() { delete impl_; }

const Frame& VirtualRealSense::render(const Eigen::Isometry3d& T_world_cam) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_->prepare(scene_, T_world_cam, params_);
  impl_->frame.truth = impl_->count_truth(params_);
  impl_->fill_frame(params_);
  impl_->frame.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return impl_->frame;
}

GroundTruth VirtualRealSense::truth(const Eigen::Isometry3d& T_world_cam) {
  impl_->prepare(scene_, T_world_cam, params_);
  return impl_->count_truth(params_);
}

Frame render_frame(const VineScene& scene, const Eigen::Isometry3d& T_world_cam, const RenderParams& params) {
  VirtualRealSense cam(scene, params);
  return cam.render(T_world_cam);
}

}  // namespace unveil::sim
