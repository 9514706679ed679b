// unveil bench-render: the median time of one 1280x720 virtual RealSense frame, on one thread,
// over frames along the approach from the scene's start towards the ROI (wind on, noise on).
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil::app {
namespace {

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Options {
  int frames = 30;
  bool json = false;
  std::string scene_file;
};

int run(const Options& o) {
  if (o.frames < 20 || o.frames > 100000) throw Error("--frames = " + std::to_string(o.frames) + ": must be in [20, 100000]");
  const sim::VineScene scene = o.scene_file.empty() ? sim::default_scene() : sim::load_scene_yaml(o.scene_file);
  sim::VirtualRealSense cam(scene);
  const Eigen::Isometry3d T_start = scene.T_world_cam_start();
  const Eigen::Vector3d roi = scene.roi_center_world();
  const Eigen::Vector3d eye0 = T_start.translation();
  // From the start to 0.3 m from the ROI centre, looking at the ROI centre.
  const double d0 = (roi - eye0).norm();
  std::vector<double> ms, cpu;
  long valid = 0;
  cam.render(T_start);  // warm-up: first-touch of the buffers is not part of a frame's cost
  for (int i = 0; i < o.frames; ++i) {
    const double s = static_cast<double>(i) / (o.frames - 1);
    const double d = d0 + s * (0.3 - d0);
    const Eigen::Vector3d eye = roi + d * (eye0 - roi).normalized();
    cam.params().time_s = i / 15.0;
    cam.params().seed = static_cast<std::uint64_t>(i);
    const double c0 = thread_cpu_ms();
    const sim::Frame& f = cam.render(sim::look_at(eye, roi));
    cpu.push_back(thread_cpu_ms() - c0);
    ms.push_back(f.ms);
    for (float z : f.depth) valid += (z >= 0.1f && z <= 3.0f);
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t n = sorted.size();
  const double median = median_of(ms), median_cpu = median_of(cpu);
  const double valid_fraction = static_cast<double>(valid) / (static_cast<double>(n) * 1280.0 * 720.0);
  if (o.json) {
    nlohmann::json j;
    j["frames"] = n;
    j["width"] = cam.params().intrinsics.width;
    j["height"] = cam.params().intrinsics.height;
    j["threads"] = 1;
    j["median_ms"] = median;
    j["min_ms"] = sorted.front();
    j["max_ms"] = sorted.back();
    j["median_cpu_ms"] = median_cpu;
    j["valid_fraction"] = valid_fraction;
    std::cout << j.dump() << std::endl;
  } else {
    std::printf("render 1280x720, one thread, %zu frames: median %.2f ms wall (min %.2f, max %.2f), %.2f ms CPU; "
                "%.0f %% of the pixels valid\n",
                n, median, sorted.front(), sorted.back(), median_cpu, 100.0 * valid_fraction);
  }
  return 0;
}

const Registrar reg("bench-render",
                    "Benchmark the virtual RealSense: median ms per 1280x720 frame on one thread along an approach",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("--frames", o->frames, "frames to render (at least 20)");
                      sub.add_flag("--json", o->json, "print one JSON object instead of a line of text");
                      sub.add_option("--scene", o->scene_file, "scene YAML (default: the built-in scene)");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
