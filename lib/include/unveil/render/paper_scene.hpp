/// @file
/// The random scenes of Section V (preset `paper`) and the visibility model of the benchmark.
///
/// Section V: five spherical obstacles with centres uniform in a cube of edge 0.5 m, a line-segment
/// OOI p_L(sigma) = p_0 + sigma (p_1 - p_0), sigma in [0, 1], the ROI centre p_r = (p_0 + p_1) / 2
/// with radius r = 3.262, the camera starting at 0p_c = 0 with 0R_c = [0 0 1; 1 0 0; 0 1 0].
/// The extracted paper lost minus signs; this preset reads them as documented in the paper's header:
///   p_0 = [3 -0.1 0.6], p_1 = [3 0.1 1.4] (so that r = |p_r| + 0.1 holds), and the obstacle cube is
///   centred on the line of sight to p_r, at [1.8 0 0.6] (the literal [1.8 0.7 0.1] never occludes).
/// Visibility: an OOI sample is visible when it lies in the camera's field of view (D435 colour,
/// 69 x 42 deg, a rectangular pyramid) and the segment camera -> point misses every obstacle sphere
/// of radius `visibility_radius`. That radius is calibrated (calibrate_visibility_radius) so that the
/// mean initial visible fraction is the paper's 48.09 %; the controller still sees each obstacle as
/// its centre point with d_c = 0.1, as in the paper.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "unveil/control/types.hpp"
#include "unveil/render/free_camera.hpp"

namespace unveil {

/// The scene generator's parameters. Defaults are the `paper` preset.
struct PaperPreset {
  Eigen::Vector3d p_world_ooi0{3.0, -0.1, 0.6};      ///< OOI end point p_0 (minus sign restored)
  Eigen::Vector3d p_world_ooi1{3.0, 0.1, 1.4};       ///< OOI end point p_1
  /// OOI samples p_L(sigma_i), sigma_i = i / (n - 1), i = 0..n-1: 100 points, one every ~8 mm.
  /// The paper does not say; 100 makes a visible percentage a whole number of samples and is
  /// consistent with its 48.09 % mean over 100 scenes (with n = 41, say, no mean of 100 scenes
  /// rounds to 48.09 %). Note that v_c2, eq. (11), sums over the samples, so n scales its gain.
  int ooi_points = 100;
  double roi_radius = 3.262;                          ///< r, Section V
  Eigen::Vector3d p_world_cube_centre{1.8, 0.0, 0.6}; ///< obstacle cube centre (on the line of sight to p_r)
  double cube_edge = 0.5;                             ///< obstacle centres uniform in this cube [m]
  int obstacles = 5;                                  ///< m, Section V
  /// Radius of the sphere each obstacle hides [m]. Calibrated for a mean initial visible fraction
  /// of 48.09 % over 10,000 scenes (seed 1) with the defaults above (`unveil sim --calibrate
  /// 10000` gives 0.07542); see calibrate_visibility_radius. It is below d_c = 0.1: with the
  /// 69 x 42 deg FOV cutting ~31 % of the OOI at the start pose, spheres of radius d_c would leave
  /// only ~36 % visible. (Without the FOV limit the calibrated radius is 0.1082, about d_c.)
  double visibility_radius = 0.0754;
  double fov_x_deg = 69.0;  ///< full horizontal field of view [deg] (camera x axis); <= 0: unlimited
  double fov_y_deg = 42.0;  ///< full vertical field of view [deg] (camera y axis); <= 0: unlimited
  Pose T_world_cam0 = default_start_pose();           ///< start pose, Section V

  /// 0R_c = [0 0 1; 1 0 0; 0 1 0], 0p_c = 0: the camera looks along world +x.
  static Pose default_start_pose();
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// One generated scene, in world coordinates.
struct Scene {
  /// The scene's index in the run.
  std::uint64_t index = 0;
  Points p_world_ooi;        ///< OOI samples
  Points p_world_obstacles;  ///< obstacle sphere centres
  Eigen::Vector3d p_world_roi = Eigen::Vector3d::Zero();  ///< ROI centre p_r
  /// ROI radius r [m].
  double roi_radius = 0.0;
  /// Camera pose at the start.
  Pose T_world_cam0;
  /// Obstacle radius of the visibility test [m] (PaperPreset).
  double visibility_radius = 0.0;
  double tan_half_fov_x = 0.0;  ///< tan of half the horizontal FOV (+inf: unlimited)
  /// tan of half the vertical FOV (+inf: unlimited).
  double tan_half_fov_y = 0.0;
};

/// The per-scene seed: splitmix64 of (seed, index), so that a scene depends only on the run's
/// seed and its own index, never on --jobs or --shard.
std::uint64_t scene_seed(std::uint64_t seed, std::uint64_t index);

/// A small deterministic generator (splitmix64), identical on every platform (unlike the
/// distributions of `<random>`, whose algorithms are implementation-defined).
class SplitMix64 {
 public:
  /// Starts from `state`.
  explicit SplitMix64(std::uint64_t state) : s_(state) {}
  /// The next 64 random bits.
  std::uint64_t next();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }

 private:
  std::uint64_t s_;
};

/// Scene `index` of the run with `seed`. Throws std::invalid_argument if the preset is invalid.
Scene generate_paper_scene(const PaperPreset& preset, std::uint64_t seed, std::uint64_t index);

/// Inside the rectangular field-of-view pyramid (z > 0, |x/z| <= tan_x, |y/z| <= tan_y).
inline bool in_field_of_view(const Eigen::Vector3d& p_cam, double tan_half_fov_x, double tan_half_fov_y) {
  if (!(p_cam.z() > 0.0)) return false;
  const double ax = p_cam.x() < 0.0 ? -p_cam.x() : p_cam.x(), ay = p_cam.y() < 0.0 ? -p_cam.y() : p_cam.y();
  return ax <= tan_half_fov_x * p_cam.z() && ay <= tan_half_fov_y * p_cam.z();
}

/// Distance from point o to the segment [a, b] (inline: the benchmark's innermost loop).
inline double point_segment_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& o) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (o - a).dot(ab) / len2 : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  return (a + t * ab - o).norm();
}

/// True when the segment [a, b] misses every sphere (centre c_j, radius `radius`): its distance
/// to each centre is at least `radius`.
bool segment_misses_spheres(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Points& centres,
                            double radius);

/// Visibility of one OOI sample from the camera pose: in the FOV and not hidden by any obstacle.
bool point_visible(const Pose& T_world_cam, const Eigen::Vector3d& p_world, const Scene& scene);

/// Visibility of every OOI sample; returns the number visible. `mask` is resized to the samples.
std::size_t visible_mask(const Pose& T_world_cam, const Scene& scene, std::vector<char>& mask);

/// Fraction of OOI samples visible from the pose, in [0, 1].
double visible_fraction(const Pose& T_world_cam, const Scene& scene);

/// The radius of calibrate_visibility_radius and the mean it gives.
struct Calibration {
  /// The calibrated radius [m].
  double visibility_radius = 0.0;
  double initial_visible_mean = 0.0;  ///< mean initial visible fraction with that radius
  /// Scenes the mean is taken over.
  std::size_t scenes = 0;
  /// Bisection steps taken.
  int iterations = 0;
};

/// The visibility radius at which the mean initial visible fraction over scenes 0..scenes-1 of
/// `seed` equals `target` (bisection on [0, cube_edge]; the mean does not increase with the
/// radius). The other preset fields are used as given.
Calibration calibrate_visibility_radius(const PaperPreset& preset, std::uint64_t seed, std::size_t scenes,
                                        double target = 0.4809);

}  // namespace unveil
