#include "unveil/control/params.hpp"
#include "unveil/render/paper_scene.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace unveil {

namespace {

double tan_half(double full_deg) {
  if (!(full_deg > 0.0)) return std::numeric_limits<double>::infinity();
  return std::tan(0.5 * full_deg * kPi / 180.0);
}

}  // namespace

Pose PaperPreset::default_start_pose() {
  Pose T;
  T.R << 0, 0, 1,  //
      1, 0, 0,     //
      0, 1, 0;     // 0R_c of Section V: camera z = world x, camera x = world y, camera y = world z
  T.p.setZero();   // 0p_c = 0_3
  return T;
}

std::string PaperPreset::validate() const {
  if (ooi_points < 2) return invalid_field("ooi_points", ooi_points, "at least 2");
  if (obstacles < 0) return invalid_field("obstacles", obstacles, "non-negative");
  if (!std::isfinite(roi_radius) || roi_radius <= 0.0) return invalid_field("roi_radius", roi_radius, "positive");
  if (!std::isfinite(cube_edge) || cube_edge < 0.0) return invalid_field("cube_edge", cube_edge, "non-negative");
  if (!std::isfinite(visibility_radius) || visibility_radius < 0.0)
    return invalid_field("visibility_radius", visibility_radius, "non-negative");
  if (!std::isfinite(fov_x_deg) || fov_x_deg >= 180.0) return invalid_field("fov_x_deg", fov_x_deg, "below 180");
  if (!std::isfinite(fov_y_deg) || fov_y_deg >= 180.0) return invalid_field("fov_y_deg", fov_y_deg, "below 180");
  if (!p_world_ooi0.allFinite() || !p_world_ooi1.allFinite() || !p_world_cube_centre.allFinite())
    return "p_world_ooi0, p_world_ooi1 and p_world_cube_centre must be finite";
  return {};
}

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t scene_seed(std::uint64_t seed, std::uint64_t index) {
  SplitMix64 a(seed);
  const std::uint64_t s = a.next();
  SplitMix64 b(s ^ (index * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull));
  return b.next();
}

Scene generate_paper_scene(const PaperPreset& preset, std::uint64_t seed, std::uint64_t index) {
  const std::string err = preset.validate();
  if (!err.empty()) throw std::invalid_argument("paper preset: " + err);
  Scene s;
  s.index = index;
  s.roi_radius = preset.roi_radius;
  s.T_world_cam0 = preset.T_world_cam0;
  s.visibility_radius = preset.visibility_radius;
  s.tan_half_fov_x = tan_half(preset.fov_x_deg);
  s.tan_half_fov_y = tan_half(preset.fov_y_deg);
  // OOI: p_L(sigma) = p_0 + sigma (p_1 - p_0), Section V, at evenly spaced sigma.
  const int n = preset.ooi_points;
  s.p_world_ooi.reserve(n);
  for (int i = 0; i < n; ++i) {
    const double sigma = static_cast<double>(i) / (n - 1);
    s.p_world_ooi.push_back(preset.p_world_ooi0 + sigma * (preset.p_world_ooi1 - preset.p_world_ooi0));
  }
  s.p_world_roi = 0.5 * (preset.p_world_ooi0 + preset.p_world_ooi1);  // p_r = (p_0 + p_1) / 2
  // Obstacles: 0p_o,j = U_3(-0.5, 0.5) * edge + cube centre (Section V, edge 0.5 m).
  SplitMix64 rng(scene_seed(seed, index));
  const double h = 0.5 * preset.cube_edge;
  for (int j = 0; j < preset.obstacles; ++j) {
    const double x = rng.uniform(-h, h), y = rng.uniform(-h, h), z = rng.uniform(-h, h);
    s.p_world_obstacles.push_back(preset.p_world_cube_centre + Eigen::Vector3d(x, y, z));
  }
  return s;
}

bool segment_misses_spheres(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Points& centres,
                            double radius) {
  for (const auto& c : centres)
    if (point_segment_distance(a, b, c) < radius) return false;
  return true;
}

bool point_visible(const Pose& T_world_cam, const Eigen::Vector3d& p_world, const Scene& scene) {
  if (!in_field_of_view(T_world_cam.to_cam(p_world), scene.tan_half_fov_x, scene.tan_half_fov_y)) return false;
  return segment_misses_spheres(T_world_cam.p, p_world, scene.p_world_obstacles, scene.visibility_radius);
}

std::size_t visible_mask(const Pose& T_world_cam, const Scene& scene, std::vector<char>& mask) {
  mask.assign(scene.p_world_ooi.size(), 0);
  std::size_t count = 0;
  for (std::size_t i = 0; i < scene.p_world_ooi.size(); ++i) {
    mask[i] = point_visible(T_world_cam, scene.p_world_ooi[i], scene) ? 1 : 0;
    count += mask[i];
  }
  return count;
}

double visible_fraction(const Pose& T_world_cam, const Scene& scene) {
  std::vector<char> mask;
  const std::size_t n = visible_mask(T_world_cam, scene, mask);
  return scene.p_world_ooi.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(scene.p_world_ooi.size());
}

Calibration calibrate_visibility_radius(const PaperPreset& preset, std::uint64_t seed, std::size_t scenes,
                                        double target) {
  if (scenes == 0) throw std::invalid_argument("calibration needs at least one scene");
  std::vector<Scene> all;
  all.reserve(scenes);
  for (std::size_t i = 0; i < scenes; ++i) all.push_back(generate_paper_scene(preset, seed, i));
  auto mean_at = [&](double radius) {
    double sum = 0.0;
    for (Scene& s : all) {
      s.visibility_radius = radius;
      sum += visible_fraction(s.T_world_cam0, s);
    }
    return sum / static_cast<double>(all.size());
  };
  Calibration c;
  c.scenes = scenes;
  double lo = 0.0, hi = std::max(preset.cube_edge, 1e-3);  // mean(lo) >= target >= mean(hi), if attainable
  for (c.iterations = 0; c.iterations < 40 && hi - lo > 1e-6; ++c.iterations) {
    const double mid = 0.5 * (lo + hi);
    if (mean_at(mid) > target) lo = mid; else hi = mid;
  }
  c.visibility_radius = 0.5 * (lo + hi);
  c.initial_visible_mean = mean_at(c.visibility_radius);
  return c;
}

}  // namespace unveil
