/// @file
/// Realistic frames for `unveil bench` and the perception tests, rendered with the virtual
/// RealSense (render/realsense.hpp): a seeded vine scene, the camera `distance_m` from the stalk's
/// midpoint on the line towards the scene's approach start, looking at the stalk, so that the
/// leaves placed in front of the stalk partly occlude it. And the per-frame pipeline of the paper's
/// robot: undersample -> segment -> split -> pruned v_c2 (+ v_c1), eq. (1)-(11).
#pragma once
#include <cstdint>

#include "unveil/control/params.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/perception/cloud.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil {

/// One benchmark frame: the rendered cloud, the ROI centre and the classified points.
struct BenchFrame {
  Cloud full;                  ///< organized frame; label = the renderer's truth (1 on stalk pixels)
  Eigen::Vector3d p_r = Eigen::Vector3d::Zero();  ///< ROI centre in the camera frame [m]
  double stalk_distance_m = 0.0;  ///< camera to stalk midpoint [m]
  double visible_fraction = 0.0;  ///< stalk pixels visible / visible without occluders
  std::uint64_t seed = 0;         ///< scene seed (sim::random_scene)
};

/// One frame of sim::random_scene(seed) (seed 0: sim::default_scene()), at `scale` times the
/// D435's 1280x720 resolution per axis (intrinsics scaled with it; scale 1 = 1280x720).
BenchFrame render_bench_frame(std::uint64_t seed, double distance_m, double scale = 1.0);

/// The first frame, from seed `first_seed` on, whose stalk is partly occluded (visible fraction
/// in [0.2, 0.9]) at a distance in 0.3-0.5 m; the most occluded one seen if none qualifies.
BenchFrame render_occluded_frame(std::uint64_t first_seed = 1, double distance_m = 0.4, double scale = 1.0);

/// A plain read of every `every`-th point's xyz and colour on omp_get_max_threads() threads,
/// shared out as classify_frame()'s work is: the memory floor of a front end that looks at those
/// points. Returns a sum of what it read, so that the read cannot be optimised away.
double read_every_point(const Cloud& cloud, int every);

/// The robot's per-frame pipeline from the full frame in memory to the twist: undersample(every)
/// (skipped when every == 1: drop_invalid), segment(params), split_by_label, fused in one pass
/// (classify_frame), then u_c with the pruned v_c2 on `threads` threads.
ControlOutput frame_pipeline(const Cloud& full, const Eigen::Vector3d& p_r, int every, const SegmentParams& seg,
                             const ControlParams& control, PruneMethod method = kFastestPrune, int threads = 0);

}  // namespace unveil
