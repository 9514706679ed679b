// The best view on the ROI boundary that the arm reaches, per random vine scene: the renderer's
// truth visible fraction of the stalk at the end of a run, from camera positions at r - 0.08 m
// and r - 0.03 m from the ROI centre (inside the on-boundary band [r - 0.1 m, r + 5 mm]),
// looking at it, at azimuths about world z every 3 degrees up to 84 degrees either side of the
// approach start's direction and at elevations -0.1, 0 and 0.1 rad; a view counts when the
// stalk's centre is within the detection range and solve_camera_ik reaches it within the
// stepper's limits. A program that measures, not a test.
//
//   boundary_ceiling FIRST N [TIME]
//
// prints one CSV line per scene: the best fraction over all the views, at elevation 0 only, within
// 0.7 m of the arm's shoulder (the arc file's search_reach), both, and the number of reachable
// views of >= 0.9, and the best view's azimuth from the approach and elevation [rad]; then the
// number of scenes whose best is >= 0.9 in each of the four. TIME is the
// scene time of the wind (default 10 s, the vine bench's end).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>

#include "unveil/core/error.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"
#include "unveil/robot/stepper.hpp"
#include "unveil/sim/vine_bench.hpp"
#include "unveil/sim/vine_loop.hpp"

namespace {
using namespace unveil;

constexpr double kReach = 0.7;  ///< [m] from the shoulder: the arc file's search_reach
const double kUnveiled = sim::VineBenchThresholds{}.unveiled_fraction;  ///< the bench's unveiled flag

struct Best {
  double all = 0.0, level = 0.0, near = 0.0, level_near = 0.0;
  double azimuth = 0.0, elevation = 0.0;  ///< of the best view [rad]
  int views_ge_09 = 0;
};

Best scene_best(const sim::VineScene& scene, const sim::VineLoopConfig& cfg, double time_s) {
  const Ur5e arm(cfg.T_flange_cam);
  const Eigen::Isometry3d T_base_world = cfg.T_world_base.inverse();
  const Eigen::Vector3d shoulder = sim::arm_shoulder_world(cfg.T_world_base);
  sim::VirtualRealSense cam(scene, cfg.render);
  cam.params().time_s = time_s;
  const Eigen::Vector3d c = scene.roi_center_world();
  Eigen::Vector3d a = scene.T_world_cam_start().translation() - c;
  a.z() = 0.0;
  a.normalize();
  const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(a);
  Best b;
  for (const double rho : {scene.roi_radius - 0.08, scene.roi_radius - 0.03})
    for (const double el : {-0.1, 0.0, 0.1})
      for (int k = -28; k <= 28; ++k) {
        const double az = k * 3.0 * M_PI / 180.0;
        const Eigen::Vector3d d =
            std::cos(el) * (std::cos(az) * a + std::sin(az) * side) + std::sin(el) * Eigen::Vector3d::UnitZ();
        const Eigen::Vector3d eye = c + rho * d;
        if ((eye - scene.stalk_center_world()).norm() > cfg.ooi_range_m) continue;
        const Eigen::Isometry3d T = sim::look_at(eye, c);
        const double f = cam.truth(T).visible_fraction;
        if (f < 0.5) continue;  // skip the solve: a best below 0.5 prints as 0
        try {
          (void)solve_camera_ik(arm, T_base_world * T, cfg.loop.stepper);
        } catch (const Error&) {
          continue;
        }
        const bool near = (eye - shoulder).norm() <= kReach;
        b.views_ge_09 += f >= kUnveiled ? 1 : 0;
        if (f > b.all) {
          b.all = f;
          b.azimuth = az;
          b.elevation = el;
        }
        if (el == 0.0) b.level = std::max(b.level, f);
        if (near) b.near = std::max(b.near, f);
        if (near && el == 0.0) b.level_near = std::max(b.level_near, f);
      }
  return b;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: boundary_ceiling FIRST N [TIME]\n");
    return 2;
  }
  try {
    const long long first = std::stoll(argv[1]), n = std::stoll(argv[2]);
    const double time_s = argc > 3 ? std::stod(argv[3]) : 10.0;
    if (first < 0 || n < 1) throw std::invalid_argument("FIRST >= 0 and N >= 1");
    const sim::VineLoopConfig cfg = sim::VineBenchParams{}.loop_config();
    int all = 0, level = 0, near = 0, level_near = 0;
    std::printf("seed,best,best_level,best_near,best_level_near,views_ge_0.9,best_azimuth,best_elevation\n");
    for (long long s = first; s < first + n; ++s) {
      const Best b = scene_best(sim::random_scene(static_cast<std::uint64_t>(s)), cfg, time_s);
      std::printf("%lld,%.3f,%.3f,%.3f,%.3f,%d,%.2f,%.2f\n", s, b.all, b.level, b.near, b.level_near, b.views_ge_09,
                  b.azimuth, b.elevation);
      std::fflush(stdout);
      all += b.all >= kUnveiled, level += b.level >= kUnveiled, near += b.near >= kUnveiled, level_near += b.level_near >= kUnveiled;
    }
    std::printf("# scenes %lld: best >= %.1f in %d, at elevation 0 in %d, within %.1f m of the shoulder in %d, both in %d\n",
                n, kUnveiled, all, level, kReach, near, level_near);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "boundary_ceiling: %s\n", e.what());
    return 2;
  }
  return 0;
}
