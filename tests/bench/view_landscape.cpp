// Where the views that unveil the stalk are: for each random vine scene (sim::random_scene), the
// renderer's truth visible fraction from camera positions on a sphere about the ROI centre,
// looking at it, by azimuth about world z (from the approach start's direction) and elevation
// above the ROI centre's height. A program that measures, not a test.
//
//   view_landscape FIRST N [DIST] [TIME] [no-wires]
//
// prints one line per scene (per elevation, the best fraction in each band of 15 degrees of
// |azimuth|, either side), then the number of scenes with a view of >= 0.9 in each band and
// elevation, and in each band at any elevation from -5 to +10 degrees. DIST is the distance from the ROI
// centre (default 0.37 m: r - search_radius), TIME the scene time of the wind (default 8 s);
// `no-wires` takes the trellis wires out of the scenes.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>

#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

namespace {
constexpr int kElevations[] = {-10, -5, 0, 5, 10, 20, 30};
constexpr int kElevationCount = sizeof(kElevations) / sizeof(kElevations[0]);
constexpr int kBands = 6;  // |azimuth| 0-15, 15-30, ..., 75-90 degrees
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: view_landscape FIRST N [DIST_M] [TIME_S] [no-wires]\n");
    return 2;
  }
  try {
    const long first = std::stol(argv[1]), n = std::stol(argv[2]);
    const double dist = argc > 3 ? std::stod(argv[3]) : 0.37, time_s = argc > 4 ? std::stod(argv[4]) : 8.0;
    const bool no_wires = argc > 5 && std::string(argv[5]) == "no-wires";
    if (n < 1 || !(dist > 0.0) || (argc > 5 && !no_wires)) throw std::invalid_argument("N must be >= 1, DIST > 0, the fifth argument no-wires");
    std::array<std::array<int, kBands>, kElevationCount> count{};
    std::array<int, kBands> level{};  // scenes with a view >= 0.9 at an elevation in [-5, 10] degrees
    for (long s = first; s < first + n; ++s) {
      unveil::sim::VineScene scene = unveil::sim::random_scene(static_cast<std::uint64_t>(s));
      if (no_wires) scene.wires.clear();
      unveil::sim::RenderParams rp;
      rp.noise_c = 0.0;
      rp.time_s = time_s;
      unveil::sim::VirtualRealSense cam(scene, rp);
      const Eigen::Vector3d c = scene.roi_center_world();
      const Eigen::Vector3d a = scene.approach_start.eye_world - c;
      const double az0 = std::atan2(a.y(), a.x());
      std::printf("%ld", s);
      std::array<double, kBands> best_level{};
      for (int e = 0; e < kElevationCount; ++e) {
        std::array<double, kBands> best{};
        for (int az = -90; az <= 90; az += 5) {
          const double A = az0 + az * M_PI / 180.0, E = kElevations[e] * M_PI / 180.0;
          const Eigen::Vector3d eye = c + dist * Eigen::Vector3d(std::cos(E) * std::cos(A), std::cos(E) * std::sin(A), std::sin(E));
          const double f = cam.truth(unveil::sim::look_at(eye, c)).visible_fraction;
          const int b = std::min(kBands - 1, std::abs(az) / 15);
          best[static_cast<std::size_t>(b)] = std::max(best[static_cast<std::size_t>(b)], f);
        }
        std::printf(" %+d:", kElevations[e]);
        for (int b = 0; b < kBands; ++b) {
          std::printf("%s%.2f", b ? "/" : "", best[static_cast<std::size_t>(b)]);
          count[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)] += best[static_cast<std::size_t>(b)] >= 0.9;
          if (kElevations[e] >= -5 && kElevations[e] <= 10)
            best_level[static_cast<std::size_t>(b)] = std::max(best_level[static_cast<std::size_t>(b)], best[static_cast<std::size_t>(b)]);
        }
      }
      std::printf("\n");
      for (int b = 0; b < kBands; ++b) level[static_cast<std::size_t>(b)] += best_level[static_cast<std::size_t>(b)] >= 0.9;
    }
    std::printf("scenes with a view >= 0.9, %ld scenes, %.2f m from the ROI centre\n", n, dist);
    std::printf("elevation | azimuth 0-15 15-30 30-45 45-60 60-75 75-90 deg\n");
    for (int e = 0; e < kElevationCount; ++e) {
      std::printf("%+9d |", kElevations[e]);
      for (int b = 0; b < kBands; ++b) std::printf(" %5d", count[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]);
      std::printf("\n");
    }
    std::printf("-5 to +10 |");
    for (int b = 0; b < kBands; ++b) std::printf(" %5d", level[static_cast<std::size_t>(b)]);
    std::printf("\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "view_landscape: %s\n", e.what());
    return 1;
  }
  return 0;
}
