#include "unveil/bench/bench.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "../core/parallel_internal.hpp"

#include "unveil/control/roi.hpp"
#include "unveil/core/error.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil {

BenchFrame render_bench_frame(std::uint64_t seed, double distance_m, double scale) {
  if (!(scale > 0.0) || !(distance_m > 0.0)) throw Error("render_bench_frame: scale and distance must be positive");
  const sim::VineScene scene = seed == 0 ? sim::default_scene() : sim::random_scene(seed);
  const Eigen::Vector3d stalk = scene.stalk_center_world();
  const Eigen::Vector3d towards = (scene.approach_start.eye_world - stalk).normalized();
  const Eigen::Isometry3d T_world_cam = sim::look_at(stalk + distance_m * towards, stalk);
  sim::RenderParams rp;
  sim::Intrinsics& in = rp.intrinsics;
  in.width = static_cast<int>(std::lround(in.width * scale));
  in.height = static_cast<int>(std::lround(in.height * scale));
  in.fx *= scale;
  in.fy *= scale;
  in.cx = 0.5 * in.width;
  in.cy = 0.5 * in.height;
  rp.seed = seed;
  const sim::Frame f = sim::render_frame(scene, T_world_cam, rp);
  BenchFrame out;
  out.full = f.cloud;
  out.p_r = T_world_cam.inverse() * scene.roi_center_world();
  out.stalk_distance_m = distance_m;
  out.visible_fraction = f.truth.visible_fraction;
  out.seed = seed;
  return out;
}

BenchFrame render_occluded_frame(std::uint64_t first_seed, double distance_m, double scale) {
  BenchFrame best;
  best.visible_fraction = 2.0;
  for (std::uint64_t s = first_seed; s < first_seed + 40; ++s) {
    BenchFrame f = render_bench_frame(s, distance_m, scale);
    if (f.visible_fraction >= 0.2 && f.visible_fraction <= 0.9) return f;
    if (f.visible_fraction > 0.05 && f.visible_fraction < best.visible_fraction) best = std::move(f);
  }
  if (best.visible_fraction > 1.0) return render_bench_frame(first_seed, distance_m, scale);
  return best;
}

double read_every_point(const Cloud& cloud, int every) {
  if (every < 1) throw Error("read_every_point: every must be >= 1");
  const std::size_t step = static_cast<std::size_t>(every);
  const long count = static_cast<long>(cloud.size() / step);
  const Point* src = cloud.points.data();
  constexpr long kChunk = 8192;  // as classify_frame
  const long chunks = (count + kChunk - 1) / kChunk;
  const int threads = count < 8192 ? 1 : std::max(1, omp_get_max_threads());
  std::vector<float> part(static_cast<std::size_t>(chunks), 0.0f);
  parallel_detail::parallel_chunks(chunks, 1, threads, [&](long c0, long c1) {
    for (long c = c0; c < c1; ++c) {
      float acc = 0.0f;
      for (long q = c * kChunk; q < std::min(count, (c + 1) * kChunk); ++q) {
        const Point& p = src[static_cast<std::size_t>(q) * step];
        acc += p.x + p.y + p.z + static_cast<float>(p.r);
      }
      part[static_cast<std::size_t>(c)] = acc;
    }
  });
  double sum = 0.0;
  for (float a : part) sum += a;
  return sum;
}

ControlOutput frame_pipeline(const Cloud& full, const Eigen::Vector3d& p_r, int every, const SegmentParams& seg,
                             const ControlParams& control, PruneMethod method, int threads) {
  const int saved = omp_get_max_threads();
  if (threads > 0) omp_set_num_threads(threads);
  const LabeledPoints pts = classify_frame(full, every, seg);  // = split_by_label(segment(undersample(...)))
  ControlOutput out = control_law_pruned(p_r, pts.ooi, pts.obstacles, control, method, threads);
  if (threads > 0) omp_set_num_threads(saved);
  return out;
}

}  // namespace unveil
