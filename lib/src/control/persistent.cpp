#include "unveil/control/persistent.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "unveil/control/params.hpp"

namespace unveil {

std::string PersistentParams::validate() const {
  const auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!pos(memory_voxel)) return invalid_field("memory_voxel", memory_voxel, "finite and positive");
  if (memory_max_voxels < 1) return invalid_field("memory_max_voxels", memory_max_voxels, "at least 1");
  if (!pos(memory_see_through)) return invalid_field("memory_see_through", memory_see_through, "finite and positive");
  if (memory_contradictions < 1) return invalid_field("memory_contradictions", memory_contradictions, "at least 1");
  if (!pos(kernel)) return invalid_field("kernel", kernel, "finite and positive");
  if (!(std::isfinite(neighbour) && neighbour >= 0.0)) return invalid_field("neighbour", neighbour, "finite and >= 0");
  if (!pos(v_max)) return invalid_field("v_max", v_max, "finite and positive");
  if (!(std::isfinite(dead_zone) && dead_zone >= 0.0 && dead_zone < 1.0)) return invalid_field("dead_zone", dead_zone, "in [0, 1)");
  if (!pos(standoff_depth)) return invalid_field("standoff_depth", standoff_depth, "finite and positive");
  if (!pos(standoff_gain)) return invalid_field("standoff_gain", standoff_gain, "finite and positive");
  if (!(std::isfinite(upright_gain) && upright_gain >= 0.0)) return invalid_field("upright_gain", upright_gain, "finite and >= 0");
  if (!(std::isfinite(limit_avoid_gain) && limit_avoid_gain >= 0.0)) return invalid_field("limit_avoid_gain", limit_avoid_gain, "finite and >= 0");
  if (!(std::isfinite(limit_avoid_dead_zone) && limit_avoid_dead_zone >= 0.0))
    return invalid_field("limit_avoid_dead_zone", limit_avoid_dead_zone, "finite and >= 0");
  if (!pos(limit_avoid_park_near)) return invalid_field("limit_avoid_park_near", limit_avoid_park_near, "finite and positive");
  if (!(singular_threshold >= 1e-4 && singular_threshold <= 1.0))
    return invalid_field("singular_threshold", singular_threshold, "in [1e-4, 1]");
  if (!(limit_resolve_roll_weight >= 0.0 && limit_resolve_roll_weight <= 1.0))
    return invalid_field("limit_resolve_roll_weight", limit_resolve_roll_weight, "in [0, 1]");
  if (!pos(limit_resolve_length)) return invalid_field("limit_resolve_length", limit_resolve_length, "finite and positive");
  if (!pos(clearance)) return invalid_field("clearance", clearance, "finite and positive");
  if (!(std::isfinite(clearance_zone) && clearance_zone > clearance))
    return invalid_field("clearance_zone", clearance_zone, "finite and greater than clearance");
  if (!(std::isfinite(clearance_speed) && clearance_speed >= 0.0)) return invalid_field("clearance_speed", clearance_speed, "finite and >= 0");
  if (!(std::isfinite(budget_s) && budget_s >= 0.0)) return invalid_field("budget_s", budget_s, "finite and >= 0");
  if (!pos(hold_gain)) return invalid_field("hold_gain", hold_gain, "finite and positive");
  if (!pos(hold_servo_gain)) return invalid_field("hold_servo_gain", hold_servo_gain, "finite and positive");
  if (!(hold_bin >= 1e-5 && hold_bin <= 1.0)) return invalid_field("hold_bin", hold_bin, "in [1e-5, 1] m");
  if (!pos(hold_axis_radius)) return invalid_field("hold_axis_radius", hold_axis_radius, "finite and positive");
  if (!pos(search_voxel)) return invalid_field("search_voxel", search_voxel, "finite and positive");
  if (search_frames < 1) return invalid_field("search_frames", search_frames, "at least 1");
  if (!(std::isfinite(search_radius) && search_radius >= 0.0)) return invalid_field("search_radius", search_radius, "finite and >= 0");
  if (!(std::isfinite(search_max_angle) && search_max_angle >= 0.0 && search_max_angle < 1.5))
    return invalid_field("search_max_angle", search_max_angle, "in [0, 1.5) rad");
  if (search_rings < 1) return invalid_field("search_rings", search_rings, "at least 1");
  if (!(std::isfinite(search_band_elevation) && std::abs(search_band_elevation) < 1.5))
    return invalid_field("search_band_elevation", search_band_elevation, "in (-1.5, 1.5) rad");
  if (!(std::isfinite(search_band_min_azimuth) && search_band_min_azimuth >= 0.0 && search_band_min_azimuth <= search_max_angle))
    return invalid_field("search_band_min_azimuth", search_band_min_azimuth, "in [0, search_max_angle] rad");
  if (!(std::isfinite(search_reach) && search_reach >= 0.0)) return invalid_field("search_reach", search_reach, "finite and >= 0");
  if (!(search_band_step >= 0.01 && search_band_step <= 1.5)) return invalid_field("search_band_step", search_band_step, "in [0.01, 1.5] rad");
  if (!(std::isfinite(search_extend) && search_extend >= 0.0)) return invalid_field("search_extend", search_extend, "finite and >= 0");
  if (!(std::isfinite(search_margin) && search_margin >= 0.0)) return invalid_field("search_margin", search_margin, "finite and >= 0");
  if (!pos(search_speed)) return invalid_field("search_speed", search_speed, "finite and positive");
  if (!pos(search_gain)) return invalid_field("search_gain", search_gain, "finite and positive");
  if (!(std::isfinite(search_sweep_margin) && search_sweep_margin >= 0.0))
    return invalid_field("search_sweep_margin", search_sweep_margin, "finite and >= 0");
  if (search_sweep && !(search && search_band)) return "search_sweep = true: needs search and search_band true";
  if (hold_clear && !(search && patience)) return "hold_clear = true: needs search and patience true";
  if (!(hold_sway_fraction >= 0.0 && hold_sway_fraction <= 1.0))
    return invalid_field("hold_sway_fraction", hold_sway_fraction, "in [0, 1]");
  if (hold_sway_frames < 1) return invalid_field("hold_sway_frames", hold_sway_frames, "at least 1");
  if (!(std::isfinite(hold_sway_radius) && hold_sway_radius >= 0.0))
    return invalid_field("hold_sway_radius", hold_sway_radius, "finite and >= 0");
  if (hold_sway_max < 0) return invalid_field("hold_sway_max", hold_sway_max, "at least 0");
  if (!pos(hold_sway_near)) return invalid_field("hold_sway_near", hold_sway_near, "finite and positive");
  if (hold_servo && !patience) return "hold_servo = true: needs patience true";
  if (hold_sway && !patience) return "hold_sway = true: needs patience true";
  return {};
}

// ------------------------------------------------------------------------------------------------
// 1. Memory

OoiMemory::OoiMemory(const PersistentParams& params) : params_(params) {}

OoiMemory::Key OoiMemory::key_of(const Eigen::Vector3d& p) const {
  const double e = params_.memory_voxel;
  return Key{std::lround(std::floor(p.x() / e)), std::lround(std::floor(p.y() / e)), std::lround(std::floor(p.z() / e))};
}

void OoiMemory::update(const Points& ooi_cam, const Eigen::Isometry3d& T_world_cam, const DepthView* depth, long frame) {
  // Fuse this frame's OOI points.
  std::map<Key, bool> seen;
  seen_last_.clear();
  for (const Eigen::Vector3d& p : ooi_cam) {
    if (!is_valid_point(p)) continue;
    const Eigen::Vector3d w = T_world_cam * p;
    const Key k = key_of(w);
    Voxel& v = voxels_[k];
    v.sum_world += w;
    ++v.count;
    v.last_seen = frame;
    v.contradictions = 0;
    seen[k] = true;
  }
  for (const auto& kv : seen) seen_last_.push_back(kv.first);
  // Free-space test: a remembered voxel that this frame sees through is contradicted.
  if (depth && depth->width > 0 && depth->height > 0 &&
      depth->z.size() == static_cast<std::size_t>(depth->width) * static_cast<std::size_t>(depth->height)) {
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    for (auto it = voxels_.begin(); it != voxels_.end();) {
      if (seen.count(it->first)) {
        ++it;
        continue;
      }
      const Eigen::Vector3d p = T_cam_world * (it->second.sum_world / static_cast<double>(it->second.count));
      bool drop = false;
      if (p.z() > 0.0) {
        const long u = std::lround(depth->fx * p.x() / p.z() + depth->cx);
        const long v = std::lround(depth->fy * p.y() / p.z() + depth->cy);
        if (u >= 0 && v >= 0 && u < depth->width && v < depth->height) {
          const float zm = depth->z[static_cast<std::size_t>(v) * static_cast<std::size_t>(depth->width) + static_cast<std::size_t>(u)];
          if (std::isfinite(zm) && zm > 0.0f) {
            const double dz = static_cast<double>(zm) - p.z();
            if (dz > params_.memory_see_through) {
              drop = ++it->second.contradictions >= params_.memory_contradictions;
            } else if (dz > -params_.memory_see_through) {
              it->second.contradictions = 0;  // the surface is where the memory has it
            }
            // dz below: something in front hides the voxel; nothing is learnt about it.
          }
        }
      }
      it = drop ? voxels_.erase(it) : std::next(it);
    }
  }
  // The bound: drop the least recently seen voxels (ties: in voxel order).
  const std::size_t cap = static_cast<std::size_t>(params_.memory_max_voxels);
  if (voxels_.size() > cap) {
    std::vector<std::pair<long, Key>> age;
    age.reserve(voxels_.size());
    for (const auto& kv : voxels_) age.emplace_back(kv.second.last_seen, kv.first);
    std::sort(age.begin(), age.end());
    for (std::size_t i = 0; i < voxels_.size() - cap && i < age.size(); ++i) voxels_.erase(age[i].second);
  }
}

Points OoiMemory::points_in(const Eigen::Isometry3d& T_world_cam) const {
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  Points out;
  out.reserve(voxels_.size());
  for (const auto& kv : voxels_) out.push_back(T_cam_world * (kv.second.sum_world / static_cast<double>(kv.second.count)));
  return out;
}

// ------------------------------------------------------------------------------------------------
// 2. Normalised field

OcclusionField occlusion_field(const Points& ooi, const Points& obstacles, double d_c, double samples_per_sr,
                               const PersistentParams& params) {
  OcclusionField f;
  const double reach = d_c + params.kernel;  // distance to the ray below which a pair counts
  const double reach_sq = reach * reach;
  const double d_c_sq = d_c * d_c;
  const double norm = 6.0 / (params.kernel * params.kernel);
  // Only obstacle points that can be within `reach` of some ray take part. With image coordinates
  // a = (x/z, y/z) of p_o and b of p_i, the distance of p_o from the ray of p_i is at least
  // z_o |a - b| / sqrt(1 + |b|^2), so a point outside the box of the b's widened by
  // sqrt(1 + |b|max^2) reach / z_o (or behind all of them) cannot count. Exact: no pair is lost.
  double bx0 = std::numeric_limits<double>::infinity(), bx1 = -bx0, by0 = bx0, by1 = -bx0, b_sq = 0.0, z_max = 0.0;
  bool boxed = true;
  for (const Eigen::Vector3d& p_i : ooi) {
    if (!is_valid_point(p_i)) continue;
    if (!(p_i.z() > 0.1 * p_i.norm())) {
      boxed = false;  // a ray far off the optical axis: no box
      break;
    }
    const double bx = p_i.x() / p_i.z(), by = p_i.y() / p_i.z();
    bx0 = std::min(bx0, bx);
    bx1 = std::max(bx1, bx);
    by0 = std::min(by0, by);
    by1 = std::max(by1, by);
    b_sq = std::max(b_sq, bx * bx + by * by);
    z_max = std::max(z_max, p_i.norm());
  }
  const double widen = std::sqrt(1.0 + b_sq) * reach;
  std::vector<Eigen::Vector3d> obs;
  obs.reserve(obstacles.size());
  for (const Eigen::Vector3d& p : obstacles) {
    if (!is_valid_point(p)) continue;
    ++f.m;
    if (boxed) {
      // behind the camera, or so far that s >= sqrt(|p_o|^2 - reach^2) >= every |p_i|
      if (!(p.z() > 0.0) || p.squaredNorm() >= z_max * z_max + reach_sq) continue;
      const double w = widen / p.z(), ax = p.x() / p.z(), ay = p.y() / p.z();
      if (ax < bx0 - w || ax > bx1 + w || ay < by0 - w || ay > by1 + w) continue;
    }
    obs.push_back(p);
  }
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  std::size_t pushed = 0;  // OOI points with an obstacle inside their kernel
  for (const Eigen::Vector3d& p_i : ooi) {
    if (!is_valid_point(p_i)) continue;
    ++f.n;
    const std::size_t pairs_before = f.pairs;
    const double len = p_i.norm();
    const Eigen::Vector3d d = p_i / len;
    const double s_max = len - params.neighbour;
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    bool hidden = false;
    for (const Eigen::Vector3d& p_o : obs) {
      const double s = d.dot(p_o);                        // eq. (5): projection on the ray
      if (!(s > 0.0 && s < s_max)) continue;
      const Eigen::Vector3d diff = s * d - p_o;           // p_hat - p_o
      const double dist_sq = diff.squaredNorm();
      if (dist_sq >= reach_sq) continue;
      const double dist = std::sqrt(dist_sq);
      hidden = hidden || dist_sq <= d_c_sq;
      if (!(dist > 0.0)) continue;                        // on the ray: no direction, eq. (8)
      const double rho = std::max(0.0, dist - d_c);       // eq. (6)'s r_hat, at least 0
      const double b = 1.0 - rho / params.kernel;
      const double area = p_o.squaredNorm() / samples_per_sr;
      a += (area * b * b / dist) * diff;                  // weight times e_hat, eq. (8)
      ++f.pairs;
    }
    total += norm * a;
    f.occluded += hidden ? 1 : 0;
    pushed += f.pairs > pairs_before ? 1 : 0;
  }
  const std::size_t over = params.mean_over_pushed ? pushed : f.n;
  if (over > 0) f.mean_push = total / static_cast<double>(over);
  return f;
}

// ------------------------------------------------------------------------------------------------
// 3. Stand-off and clearance

Twist standoff_velocity(const Eigen::Vector3d& p_cam_roi, double roi_radius, double depth, double gain) {
  Twist v = Twist::Zero();
  if (!(depth > 0.0)) return v;
  const double dist = p_cam_roi.norm();
  const double inner = roi_radius - depth;
  if (!(dist > 0.0) || dist >= inner) return v;
  v.head<3>() = -gain * (inner - dist) * (p_cam_roi / dist);
  return v;
}

Eigen::Vector3d clearance_velocity(const Points& obstacles, double samples_per_sr, const PersistentParams& params,
                                   double* nearest) {
  Eigen::Vector3d push = Eigen::Vector3d::Zero();
  double near = std::numeric_limits<double>::infinity();
  const double zone = params.clearance_zone, span = params.clearance_zone - params.clearance;
  // A surface patch of this area at the clearance distance pushes at full speed.
  const double full_area = kPi * params.clearance * params.clearance * 0.25;
  for (const Eigen::Vector3d& p : obstacles) {
    if (!is_valid_point(p)) continue;
    const double r = p.norm();
    near = std::min(near, r);
    if (r >= zone) continue;
    const double depth_in = std::min(1.0, (zone - r) / span);
    const double area = r * r / samples_per_sr;
    push -= (area * depth_in * depth_in / (full_area * r)) * p;
  }
  if (nearest) *nearest = near;
  const double n = push.norm();
  if (n > 1.0) push /= n;
  return params.clearance_speed * push;
}

double upright_roll_error(const Eigen::Matrix3d& R_base_cam) {
  const Eigen::Vector3d down_cam = R_base_cam.transpose() * Eigen::Vector3d(0, 0, -1);  // base -z, camera frame
  const double x = down_cam.x(), y = down_cam.y();
  if (!(x * x + y * y > 1e-12)) return 0.0;
  // angle from +y to (x, y) about +z: positive when (x, y) is turned from y towards -x
  return std::atan2(-x, y);
}

Eigen::Vector3d tangential(const Eigen::Vector3d& v, const Eigen::Vector3d& p_cam_roi) {
  const double n = p_cam_roi.norm();
  if (!(n > 0.0)) return v;
  const Eigen::Vector3d u = p_cam_roi / n;
  return v - v.dot(u) * u;
}

// ------------------------------------------------------------------------------------------------
// 4. Patience

namespace {
// Share of the targets a camera at `eye` looking at `look` would see: within range, within
// 20 degrees of the optical axis, and no occupied voxel on the segment (but near the target).
double visible_share(const Points& targets, const ObstacleMap& map, const Eigen::Vector3d& eye, const Eigen::Vector3d& look,
                     double range, const PersistentParams& params) {
  if (targets.empty()) return 0.0;
  const Eigen::Vector3d axis = (look - eye).normalized();
  const double cos_fov = std::cos(20.0 * kPi / 180.0);
  const double step = 0.8 * params.search_voxel;
  std::size_t seen = 0;
  for (const Eigen::Vector3d& q : targets) {
    const Eigen::Vector3d v = q - eye;
    const double dist = v.norm();
    if (!(dist > 0.0) || dist > range) continue;
    const Eigen::Vector3d dir = v / dist;
    if (dir.dot(axis) < cos_fov) continue;
    bool free = true;
    for (double s = step; s < dist - params.neighbour && free; s += step) free = !map.occupied(eye + s * dir);
    seen += free ? 1 : 0;
  }
  return static_cast<double>(seen) / static_cast<double>(targets.size());
}

/// The principal line of `pts` (at least one): their centroid and the unit eigenvector of their
/// scatter matrix with the largest eigenvalue.
void principal_line(const Points& pts, Eigen::Vector3d& centre, Eigen::Vector3d& axis) {
  centre = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centre += p;
  centre /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - centre) * (p - centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  axis = eig.eigenvectors().col(2);
}
}  // namespace

void PatienceState::observe(double t, std::size_t n, std::vector<std::tuple<long, long, long>> seen,
                            const Eigen::Vector3d& p_world_cam, bool on_boundary, Points ooi_world, double area) {
  if (n == 0) return;
  if (t_detect < 0.0) t_detect = t;
  if (on_boundary && !chosen) views.push_back(View{p_world_cam, std::move(seen), n, std::move(ooi_world), area});
}

void PatienceState::choose(const OoiMemory* memory, const PersistentParams& params, const ObstacleMap* map,
                           const Eigen::Vector3d& p_world_roi, double range) {
  if (chosen) return;
  chosen = true;
  // hold_clear: the memory's voxels in the world frame, the targets each view is tested against.
  const bool clear = params.hold_clear && map && memory && memory->size() > 0;
  const Points targets = clear ? memory->points_in(Eigen::Isometry3d::Identity()) : Points{};
  // By area: the view's own sum of z^2, whatever the memory holds. By length: the memory's
  // principal axis through its centroid; a view scores the bins of hold_bin along it that its OOI
  // points near the axis fall in.
  const bool area = params.hold_by_area;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::UnitZ();
  const bool length = !area && memory && params.hold_by_length && memory->size() > 1;
  if (length) principal_line(memory->points_in(Eigen::Isometry3d::Identity()), mean, axis);
  double best = -1.0;
  const double r2_covered = params.hold_sway_radius * params.hold_sway_radius;
  for (const View& v : views) {
    if (std::any_of(covered.begin(), covered.end(),
                    [&](const Eigen::Vector3d& c) { return (c - v.p_world_cam).squaredNorm() <= r2_covered; }))
      continue;
    double score = area ? v.area : static_cast<double>(v.n);
    if (memory && !area) {
      std::size_t still = 0;  // voxels of this view the memory still holds
      for (const auto& k : v.seen) still += memory->contains(k) ? 1 : 0;
      score = memory->size() ? static_cast<double>(still) / static_cast<double>(memory->size()) : 0.0;
    }
    if (length) {
      std::set<long> bins;
      const double r2 = params.hold_axis_radius * params.hold_axis_radius;
      for (const auto& p : v.ooi_world) {
        const double s = axis.dot(p - mean);
        if ((p - mean - s * axis).squaredNorm() > r2) continue;
        bins.insert(std::lround(std::floor(s / params.hold_bin)));
      }
      score = static_cast<double>(bins.size()) + 1e-3 * score;  // the voxels' share breaks ties
    }
    if (clear) score *= visible_share(targets, *map, v.p_world_cam, p_world_roi, range, params);
    if (score > best) {  // the first of equal views
      best = score;
      p_world_best = v.p_world_cam;
      n_best = v.n;
    }
  }
  if (best < 0.0) chosen = false;  // no view on the boundary yet: choose later
}

bool PatienceState::leave_if_covered(std::size_t n, const Eigen::Vector3d& p_world_cam, const OoiMemory* memory,
                                     const PersistentParams& params, const ObstacleMap* map,
                                     const Eigen::Vector3d& p_world_roi, double range) {
  if (!chosen || static_cast<int>(covered.size()) >= params.hold_sway_max) return false;
  // At the view: the angle between the two lines of sight to the ROI centre, as an arc length.
  const Eigen::Vector3d a = p_world_cam - p_world_roi, b = p_world_best - p_world_roi;
  const double along = std::atan2(a.cross(b).norm(), a.dot(b)) * b.norm();
  if (!(along <= params.hold_sway_near)) {
    covered_run = 0;  // on the way: what the frames see is not the view's
    return false;
  }
  covered_run = static_cast<double>(n) < params.hold_sway_fraction * static_cast<double>(n_best) ? covered_run + 1 : 0;
  if (covered_run < params.hold_sway_frames) return false;
  covered_run = 0;
  covered.push_back(p_world_best);
  chosen = false;
  choose(memory, params, map, p_world_roi, range);  // leaves p_world_best and n_best when no view is left
  if (!chosen) {  // no candidate away from the covered views: stay (the attempt counts)
    chosen = true;
    return false;
  }
  return true;
}

bool PatienceState::holding(double t, const PersistentParams& params) const {
  return params.patience && t_detect >= 0.0 && t - t_detect >= params.budget_s;
}

// ------------------------------------------------------------------------------------------------
// 5. Search along the ROI sphere

namespace {
constexpr long kKeyBias = 1L << 20;  // voxel indices in [-2^20, 2^20): 5 km at 5 mm
std::int64_t pack(long i, long j, long k) {
  return (static_cast<std::int64_t>(i + kKeyBias) << 42) | (static_cast<std::int64_t>(j + kKeyBias) << 21) |
         static_cast<std::int64_t>(k + kKeyBias);
}
long cell(double x, double e) { return std::lround(std::floor(x / e)); }
}  // namespace

ObstacleMap::ObstacleMap(const PersistentParams& params) : params_(params) {}

std::int64_t ObstacleMap::key_of(long i, long j, long k) const { return pack(i, j, k); }
std::int64_t ObstacleMap::key_of(const Eigen::Vector3d& p) const {
  const double e = params_.search_voxel;
  return pack(cell(p.x(), e), cell(p.y(), e), cell(p.z(), e));
}

void ObstacleMap::add_frame(const Points& obstacles_cam, const Eigen::Isometry3d& T_world_cam) {
  std::vector<std::int64_t> keys;
  keys.reserve(obstacles_cam.size());
  for (const Eigen::Vector3d& p : obstacles_cam)
    if (is_valid_point(p)) keys.push_back(key_of(T_world_cam * p));
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  for (std::int64_t k : keys) ++count_[k];
  frames_.push_back(std::move(keys));
  while (frames_.size() > static_cast<std::size_t>(params_.search_frames)) {
    for (std::int64_t k : frames_.front()) {
      auto it = count_.find(k);
      if (it != count_.end() && --it->second <= 0) count_.erase(it);
    }
    frames_.erase(frames_.begin());
  }
}

bool ObstacleMap::occupied(const Eigen::Vector3d& p_world) const { return count_.count(key_of(p_world)) > 0; }

double ObstacleMap::nearest(const Eigen::Vector3d& p, double radius) const {
  const double e = params_.search_voxel;
  const long n = static_cast<long>(std::ceil(radius / e));
  const long ci = cell(p.x(), e), cj = cell(p.y(), e), ck = cell(p.z(), e);
  double best = std::numeric_limits<double>::infinity();
  for (long i = ci - n; i <= ci + n; ++i)
    for (long j = cj - n; j <= cj + n; ++j)
      for (long k = ck - n; k <= ck + n; ++k) {
        if (!count_.count(key_of(i, j, k))) continue;
        const Eigen::Vector3d c((static_cast<double>(i) + 0.5) * e, (static_cast<double>(j) + 0.5) * e,
                                (static_cast<double>(k) + 0.5) * e);
        best = std::min(best, (c - p).norm());
      }
  return best <= radius ? best : std::numeric_limits<double>::infinity();
}

namespace {
// The OOI voxels and the points of their principal line extended past them by `extend`.
Points targets_of(const Points& ooi_world, double extend, double step) {
  Points t = ooi_world;
  if (ooi_world.size() < 3 || !(extend > 0.0)) return t;
  Eigen::Vector3d c, axis;
  principal_line(ooi_world, c, axis);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : ooi_world) {
    lo = std::min(lo, axis.dot(p - c));
    hi = std::max(hi, axis.dot(p - c));
  }
  for (double s = step; s <= extend + 1e-12; s += step) {
    t.push_back(c + (lo - s) * axis);
    t.push_back(c + (hi + s) * axis);
  }
  return t;
}

}  // namespace

ViewPlan plan_view(const Points& ooi_world, const ObstacleMap& map, const Eigen::Vector3d& p_world_roi,
                   const Eigen::Vector3d& approach_dir_world, const Eigen::Vector3d& p_world_cam, double roi_radius,
                   double range, const PersistentParams& params, const Eigen::Vector3d* p_world_shoulder) {
  ViewPlan plan;
  if (ooi_world.empty() || !(approach_dir_world.norm() > 0.0)) return plan;
  const Points targets = targets_of(ooi_world, params.search_extend, params.memory_voxel);
  const Eigen::Vector3d a0 = approach_dir_world.normalized();
  const double rad = roi_radius - params.search_radius;
  std::vector<Eigen::Vector3d> dirs;  // candidate directions from the ROI centre
  bool current_competes = true;
  if (params.search_band) {
    const double az0 = std::atan2(a0.y(), a0.x()), el = params.search_band_elevation;
    for (double az = params.search_band_min_azimuth; az <= params.search_max_angle + 1e-9; az += params.search_band_step)
      for (double side : {1.0, -1.0}) {
        if (az == 0.0 && side < 0.0) continue;
        const double a = az0 + side * az;
        dirs.emplace_back(std::cos(el) * std::cos(a), std::cos(el) * std::sin(a), std::sin(el));
      }
    // In the band's mode the current view competes only when it is on the arc (within 0.1 rad).
    constexpr double kOnArc = 0.1;
    const Eigen::Vector3d c = (p_world_cam - p_world_roi).normalized();
    const double az_c = std::abs(std::remainder(std::atan2(c.y(), c.x()) - az0, 2.0 * kPi));
    current_competes = std::abs(std::asin(std::clamp(c.z(), -1.0, 1.0)) - el) < kOnArc &&
                       az_c >= params.search_band_min_azimuth - kOnArc && az_c <= params.search_max_angle + kOnArc;
  } else {
    Eigen::Vector3d e1 = a0.cross(Eigen::Vector3d::UnitZ());
    if (e1.norm() < 1e-6) e1 = a0.cross(Eigen::Vector3d::UnitX());
    e1.normalize();
    const Eigen::Vector3d e2 = a0.cross(e1);
    for (int ring = 0; ring <= params.search_rings; ++ring) {
      const double alpha = params.search_max_angle * ring / params.search_rings;
      const int around = ring == 0 ? 1 : 8;
      for (int k = 0; k < around; ++k) {
        const double beta = 2.0 * kPi * k / around;
        dirs.push_back(std::cos(alpha) * a0 + std::sin(alpha) * (std::cos(beta) * e1 + std::sin(beta) * e2));
      }
    }
  }
  plan.score_current = current_competes ? visible_share(targets, map, p_world_cam, p_world_roi, range, params) : 0.0;
  double best = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& d : dirs) {
    const Eigen::Vector3d eye = p_world_roi + rad * d;
    if (std::isfinite(map.nearest(eye, params.clearance))) continue;  // too near a leaf
    if (p_world_shoulder && params.search_reach > 0.0 && (eye - *p_world_shoulder).norm() > params.search_reach) continue;
    ++plan.candidates;
    const double score = visible_share(targets, map, eye, p_world_roi, range, params);
    // Prefer the nearer of two views (10 cm of travel cost 5 % of the voxels): far views are
    // scored against obstacles seen from here only, and are the likelier to disappoint.
    const double value = score - 0.5 * (eye - p_world_cam).norm();
    if (value > best) {
      best = value;
      plan.valid = true;
      plan.p_world_target = eye;
      plan.score_target = score;
    }
  }
  return plan;
}

// The sweep of search_sweep: the level arc of search_band, as signed azimuths from the approach.
namespace {
constexpr double kSweepLead = 0.45;  ///< [rad] ahead of the camera on the arc: search_gain at the lead ~ 0.3 m/s
constexpr double kSweepArrive = 0.05;  ///< [rad] from the sweep's end that ends it

struct Arc {
  Eigen::Vector3d centre;
  double radius, az0, elevation;
  Eigen::Vector3d at(double az) const {
    const double a = az0 + az;
    return centre + radius * Eigen::Vector3d(std::cos(elevation) * std::cos(a), std::cos(elevation) * std::sin(a),
                                             std::sin(elevation));
  }
  double azimuth_of(const Eigen::Vector3d& p_world) const {
    const Eigen::Vector3d c = p_world - centre;
    return std::remainder(std::atan2(c.y(), c.x()) - az0, 2.0 * kPi);
  }
};

Arc arc_of(const Eigen::Vector3d& p_world_roi, const Eigen::Vector3d& approach_dir_world, double roi_radius,
           const PersistentParams& params) {
  const Eigen::Vector3d a0 = approach_dir_world.normalized();
  return Arc{p_world_roi, roi_radius - params.search_radius, std::atan2(a0.y(), a0.x()), params.search_band_elevation};
}

// The farthest azimuth on one side (side = +1 or -1), in steps of search_band_step up to
// search_max_angle, that the arc reaches without leaving search_reach of the shoulder.
double sweep_end(const Arc& arc, double side, const PersistentParams& params, const Eigen::Vector3d* p_world_shoulder) {
  double end = 0.0;
  for (double az = params.search_band_step; az <= params.search_max_angle + 1e-9; az += params.search_band_step) {
    if (p_world_shoulder && params.search_reach > 0.0 && (arc.at(side * az) - *p_world_shoulder).norm() > params.search_reach)
      break;
    end = side * az;
  }
  return end;
}
}  // namespace

// ------------------------------------------------------------------------------------------------
// One frame

Eigen::Vector3d field_velocity(const OcclusionField& field, const PersistentParams& params) {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  const Eigen::Vector3d& a = field.mean_push;
  const double na = a.norm();
  if (na > params.dead_zone) v = params.v_max * ((na - params.dead_zone) / na) * a;
  if (v.norm() > params.v_max) v *= params.v_max / v.norm();
  return v;
}

namespace {
// Addition 4's record of a frame: its OOI count, the memory voxels it saw, and for the candidates
// (frames on the boundary before the hold) the OOI points of the length score or the surface of
// the area score.
void observe_view(const Points& ooi_cam, const Eigen::Isometry3d& T_world_cam, bool on_boundary, double t,
                  const PersistentParams& params, PersistentState& state) {
  const bool candidate = on_boundary && !state.patience.chosen;
  Points view_ooi;  // the frame's OOI points in the world frame, for the hold's length score
  if (params.hold_by_length && candidate) {
    view_ooi.reserve(ooi_cam.size());
    for (const auto& p : ooi_cam) view_ooi.push_back(T_world_cam * p);
  }
  double area = 0.0;  // the hold's area score
  if (params.hold_by_area && candidate)
    for (const auto& p : ooi_cam) area += p.z() * p.z();
  state.patience.observe(t, ooi_cam.size(), params.memory ? state.memory.seen_keys() : std::vector<std::tuple<long, long, long>>{},
                         T_world_cam.translation(), on_boundary, std::move(view_ooi), area);
}
}  // namespace

PersistentStep persistent_v_c2(const Points& ooi_cam, const Points& obstacles_cam, const Eigen::Isometry3d& T_world_cam,
                               const Eigen::Vector3d& p_world_roi, double roi_radius, double range, double t, long frame,
                               const DepthView* depth, double d_c, double samples_per_sr, const PersistentParams& params,
                               PersistentState& state) {
  PersistentStep out;
  Points pts;
  if (params.memory) {
    state.memory.update(ooi_cam, T_world_cam, depth, frame);
    pts = state.memory.points_in(T_world_cam);
  } else {
    pts = ooi_cam;
  }
  out.memory_size = state.memory.size();
  const Eigen::Vector3d p_world_cam = T_world_cam.translation();
  if (!ooi_cam.empty() && !(state.approach_dir_world.norm() > 0.0))
    state.approach_dir_world = (p_world_cam - p_world_roi).normalized();
  const Eigen::Vector3d p_cam_roi = T_world_cam.inverse() * p_world_roi;
  const double dist = p_cam_roi.norm();
  const bool on_boundary = dist <= roi_radius + 0.005 && dist >= roi_radius - (params.standoff ? params.standoff_depth : 0.1) - 0.01;
  observe_view(ooi_cam, T_world_cam, on_boundary, t, params, state);
  out.field = occlusion_field(pts, obstacles_cam, d_c, samples_per_sr, params);
  out.holding = state.patience.holding(t, params);
  if (out.holding) {
    state.patience.choose(params.memory ? &state.memory : nullptr, params, params.search ? &state.obstacles : nullptr,
                          p_world_roi, range);
    out.holding = state.patience.chosen;
    if (out.holding && params.hold_sway)
      state.patience.leave_if_covered(ooi_cam.size(), p_world_cam, params.memory ? &state.memory : nullptr, params,
                                      params.search ? &state.obstacles : nullptr, p_world_roi, range);
  }

  // 5. The search: re-planned every third frame from the remembered OOI and the obstacle map.
  if (params.search) {
    state.obstacles.add_frame(obstacles_cam, T_world_cam);
    const bool inside = p_cam_roi.norm() <= roi_radius + 0.01;  // on the ROI boundary or in it
    if (params.search_sweep) {
      if (inside && !state.sweep.planned && state.approach_dir_world.norm() > 0.0) {
        const Arc arc = arc_of(p_world_roi, state.approach_dir_world, roi_radius, params);
        const Eigen::Vector3d* sh = state.p_world_shoulder ? &*state.p_world_shoulder : nullptr;
        const double plus = sweep_end(arc, 1.0, params, sh), minus = sweep_end(arc, -1.0, params, sh);
        state.sweep.planned = true;
        state.sweep.end = std::abs(plus) > std::abs(minus) ? plus : minus;  // the side the arm reaches farther
        state.sweep.start_margin = state.joint_margin.value_or(0.0);
      }
    } else if (inside && frame % 3 == 0) {
      Points ooi_world;
      ooi_world.reserve(pts.size());
      for (const auto& p : pts) ooi_world.push_back(T_world_cam * p);
      const ViewPlan plan = plan_view(ooi_world, state.obstacles, p_world_roi, state.approach_dir_world, p_world_cam,
                                      roi_radius, range, params, state.p_world_shoulder ? &*state.p_world_shoulder : nullptr);
      // Hysteresis: a new target only when it is clearly better than the one being approached.
      if (plan.valid && (!state.plan.valid || plan.score_target > state.plan.score_target + 0.5 * params.search_margin ||
                         (state.plan.p_world_target - plan.p_world_target).norm() < 1e-9))
        state.plan = plan;
      else if (plan.valid)
        state.plan.score_current = plan.score_current;
    }
  }
  out.plan = state.plan;

  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  bool radial = false;  // the motion keeps its radial part (the sweep holds the arc's radius)
  const Eigen::Matrix3d R_cam_world = T_world_cam.linear().transpose();
  const double to_target = state.plan.valid ? (state.plan.p_world_target - p_world_cam).norm() : 0.0;
  if (out.holding && params.hold_servo) {
    out.p_world_hold = state.patience.p_world_best;  // the loop pulls the camera there (hold_servo)
  } else if (out.holding) {
    // Back to the best view, tangentially; eq. (3) and the stand-off keep the distance and aim.
    v = params.hold_gain * (R_cam_world * (state.patience.p_world_best - p_world_cam));
    if (v.norm() > params.search_speed) v *= params.search_speed / v.norm();
  } else if (params.search_sweep && state.sweep.planned && !state.sweep.done) {
    // Along the arc towards the sweep's end, kSweepLead ahead of the camera. It ends there, or
    // where it has brought a joint near its limit (not where it began near one).
    const Arc arc = arc_of(p_world_roi, state.approach_dir_world, roi_radius, params);
    const double az = arc.azimuth_of(p_world_cam), to_end = state.sweep.end - az;
    state.sweep.done = std::abs(to_end) < kSweepArrive ||
                       (state.joint_margin && *state.joint_margin < params.search_sweep_margin &&
                        *state.joint_margin < state.sweep.start_margin);
    if (!state.sweep.done) {
      out.searching = true;
      radial = true;
      const double step = std::copysign(std::min(kSweepLead, std::abs(to_end)), to_end);
      v = params.search_gain * (R_cam_world * (arc.at(az + step) - p_world_cam));
      if (v.norm() > params.search_speed) v *= params.search_speed / v.norm();
    } else {
      v = field_velocity(out.field, params);
    }
  } else if (params.search && state.plan.valid && to_target > 0.01 &&
             state.plan.score_target > state.plan.score_current + params.search_margin) {
    out.searching = true;
    v = params.search_gain * (R_cam_world * (state.plan.p_world_target - p_world_cam));
    if (v.norm() > params.search_speed) v *= params.search_speed / v.norm();
  } else {
    v = field_velocity(out.field, params);
  }
  if (params.standoff && !radial) v = tangential(v, p_cam_roi);
  v += clearance_velocity(obstacles_cam, samples_per_sr, params, &out.nearest_obstacle);
  out.v_c2.head<3>() = v;
  return out;
}

}  // namespace unveil
