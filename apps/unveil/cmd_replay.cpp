// unveil replay DIR: offline processing of a recorded vine run (see sim/recording.hpp). For each
// recorded frame: the camera pose from joints.csv at the frame's capture time, the pipeline of the
// live loop (segment, prune, v_c2 of eq. (5)-(11)), v_c1 of eq. (3) and u_c = v_c1 + v_c2, eq. (1),
// as one JSON line on stdout, in frame order. Frames are independent: --jobs processes them in
// parallel, --shard I/K takes the I-th of K contiguous blocks (the shards' outputs concatenate to
// the whole). A missing or corrupt frame is reported on stderr with its name and skipped; the exit
// code is 1 when any frame failed. A recording whose run was killed (summary.json "complete":
// false, a CSV line cut short) is processed as far as it goes, with a note on stderr: every row
// of frames.csv names a complete frame (sim/recording.hpp).
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "common.hpp"
#include "registry.hpp"
#include "replay_inputs.hpp"
#include "replay_lines.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/paper_sim.hpp"
#include "unveil/sim/recording.hpp"
#include "unveil/sim/vine_loop.hpp"

namespace fs = std::filesystem;

namespace unveil::app {
namespace {

struct Options {
  std::string dir;
  std::string jobs = "1";
  std::string shard;
  int threads = 0;
  bool clamps = false;
  std::string controller = "paper";  ///< paper, or persistent-unveil (frames in order, with its memory)
  bool input_options_but_config_given = false;
  ReplayInputOptions input;  ///< PCD directories and bags (replay_inputs.hpp)
  bool input_options_given = false;
  std::string views;  ///< --views DIR: one PNG per frame (replay_lines.hpp)
};

long parse_count(const std::string& text, const std::string& what, long lo) { return parse_integer(text, what, lo, 1e9); }

struct Outcome {
  bool ok = false;
  std::string line;  ///< JSON line, or the error message
};

/// The recorded frames of shard I of K: the contiguous block [N (I-1) / K, N I / K).
std::vector<const sim::FrameRow*> shard_frames(const sim::Recording& rec, std::size_t shard_i, std::size_t shard_k) {
  std::vector<const sim::FrameRow*> frames;
  for (const auto& f : rec.frames)
    if (!f.file.empty()) frames.push_back(&f);
  const auto [first, last] = unveil::shard_range(frames.size(), shard_i, shard_k);
  return std::vector<const sim::FrameRow*>(frames.begin() + static_cast<long>(first), frames.begin() + static_cast<long>(last));
}

/// Notes on stderr for a run that did not finish, or that ran another controller.
void note_recording(const std::string& dir, const sim::Recording& rec, const std::string& controller) {
  if (!rec.complete || rec.torn_lines > 0)
    std::cerr << "unveil replay: " << dir << ": the run did not finish (" << rec.frames.size()
              << " frames recorded" << (rec.torn_lines > 0 ? ", a cut-short last line dropped" : "")
              << "); processing what is there" << std::endl;
  if (rec.setup.controller != controller)
    std::cerr << "unveil replay: " << dir << ": recorded with the " << rec.setup.controller << " controller; replay evaluates "
              << (controller == "paper" ? std::string("the paper's law, eq. (1)-(11),") : controller) << " on its frames"
              << std::endl;
}

/// The share of v_c2 the clamps carry (--clamps), added to the frame's JSON.
void add_clamps(nlohmann::json& j, const sim::PipelineResult& pr, const ControlParams& control) {
  const sim::ClampShare c = sim::clamp_share(pr.ooi, pr.obstacles, control);
  j["clamp_v_c2_norm"] = c.v_c2.norm();
  j["clamp_r_hat_v_c2_norm"] = c.v_c2_r_hat.norm();
  j["clamp_lever_v_c2_norm"] = c.v_c2_lever.norm();
  j["clamp_either_v_c2_norm"] = c.v_c2_clamped.norm();
  j["clamp_w_sum"] = c.w_sum;
  j["clamp_w_sum_r_hat"] = c.w_sum_r_hat;
  j["clamp_w_sum_lever"] = c.w_sum_lever;
  j["clamp_w_sum_either"] = c.w_sum_clamped;
  j["clamp_either_pairs"] = c.either_clamped;
}

/// A recorded frame read and through the pipeline, with the camera pose at its capture time.
struct LoadedFrame {
  PcdCloud pcd;
  sim::PipelineResult pipeline;
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  bool pose_from_joints = false;  ///< joints.csv (else the pose logged in frames.csv)
};
/// Throws Error naming the file when it is missing or unreadable.
LoadedFrame load_frame(const Options& o, const sim::Recording& rec, const sim::VinePipelineParams& pp, const sim::FrameRow& f) {
  const std::string path = (fs::path(o.dir) / f.file).string();
  if (!fs::exists(path)) throw Error(path + ": missing");
  LoadedFrame lf;
  lf.pcd = read_pcd(path);
  lf.pipeline = sim::run_vine_pipeline(lf.pcd.cloud, pp);
  // The pose at the capture time: joints.csv, else the pose logged with the frame.
  const std::optional<Eigen::Isometry3d> T = sim::pose_at(rec.joints, f.t_capture);
  lf.pose_from_joints = T.has_value();
  lf.T_world_cam = T ? *T : sim::pose_of(f.p_world_cam, f.q_world_cam);
  return lf;
}

/// The keys of every controller's line for a frame: its number, file and time, v_c1 of eq. (3) at
/// its pose, the controller's v_c2 and u_c = v_c1 + v_c2 of eq. (1), the pipeline's counts and
/// time, where the pose came from, and the keys that make the lines mergeable.
nlohmann::json frame_line(const sim::Recording& rec, const ReplayLineKeys& line_keys, const sim::FrameRow& f,
                          const LoadedFrame& lf, const Twist& v_c2) {
  const Twist v_c1 = roi_velocity(lf.T_world_cam.inverse() * rec.setup.roi_center_world, rec.setup.control);
  nlohmann::json j;
  j["frame"] = f.index;
  j["file"] = f.file;
  j["t"] = f.t_capture;
  j["v_c1"] = vec_json(v_c1);
  j["v_c2"] = vec_json(v_c2);
  j["u_c"] = vec_json(v_c1 + v_c2);
  j["n"] = lf.pipeline.v2.n;
  j["m"] = lf.pipeline.v2.m;
  j["ms"] = lf.pipeline.ms;
  j["pose_from"] = lf.pose_from_joints ? "joints.csv" : "frames.csv";
  line_keys.put(j, f);
  return j;
}

/// One recorded frame: the pipeline, the pose at its capture time, v_c1, v_c2, u_c as a JSON line.
Outcome process_frame(const Options& o, const sim::Recording& rec, const sim::VinePipelineParams& pp,
                      const ReplayLineKeys& line_keys, const sim::FrameRow& f) {
  Outcome out;
  try {
    const LoadedFrame lf = load_frame(o, rec, pp, f);
    const sim::PipelineResult& pr = lf.pipeline;
    nlohmann::json j = frame_line(rec, line_keys, f, lf, pr.v2.v_c2);
    j["pairs"] = pr.v2.pairs;
    j["r_hat_clamped"] = pr.v2.r_hat_clamped;
    j["lever_clamped"] = pr.v2.lever_clamped;
    if (o.clamps) add_clamps(j, pr, rec.setup.control);
    if (!o.views.empty()) {
      const Eigen::Vector3d p_r = lf.T_world_cam.inverse() * rec.setup.roi_center_world;
      write_view(o.views, f.index, {&lf.pcd.cloud, 1, &pr.ooi, &pr.obstacles, combine_control(p_r, pr.v2, rec.setup.control),
                                    p_r, rec.setup.control});
    }
    out.ok = true;
    out.line = j.dump();
  } catch (const std::exception& e) {
    out.line = e.what();
  }
  return out;
}

/// process(k) for k in [0, count) on `jobs` threads, each outcome handed to emit(k, outcome) in
/// order k = 0, 1, ... as soon as it and those before it are done.
template <typename Process, typename Emit>
void in_order(std::size_t count, int jobs, Process&& process, Emit&& emit) {
  std::vector<std::optional<Outcome>> results(count);
  std::mutex mu;
  std::condition_variable cv;
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    if (jobs > 1) omp_set_num_threads(1);  // one core per frame
    for (std::size_t k; (k = next.fetch_add(1)) < count;) {
      Outcome r = process(k);
      {
        std::lock_guard<std::mutex> lock(mu);
        results[k] = std::move(r);
      }
      cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  const int n_threads = std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(count, 1)));
  if (n_threads > 1)
    for (int t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  for (std::size_t k = 0; k < count; ++k) {
    if (n_threads > 1) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return results[k].has_value(); });
      const Outcome r = std::move(*results[k]);
      lock.unlock();
      emit(k, r);
    } else {
      emit(k, process(k));
    }
  }
  for (auto& t : pool) t.join();
}

/// --controller persistent-unveil: every written frame in capture order through the pipeline and
/// the controller, whose memory, obstacle map, patience and search are built from the frames
/// before; the lines of the shard's frames on stdout. Returns the exit code.
int run_persistent(const Options& o, const sim::Recording& rec, const sim::VinePipelineParams& pp, std::size_t shard_i,
                   std::size_t shard_k) {
  PersistentParams params;  // --config: its `persistent:` section (the gains are the recording's)
  if (!o.input.control.config.empty()) {
    ControlParams unused = rec.setup.control;
    apply_control_yaml(o.input.control.config, unused, nullptr, &params);
  }
  if (const std::string e = params.validate(); !e.empty()) throw Error("bad parameter: persistent." + e);
  if (rec.setup.frame_every > 1)
    std::cerr << "unveil replay: " << o.dir << ": every " << rec.setup.frame_every
              << "-th frame was written; the controller's memory is built from those only" << std::endl;
  const sim::Intrinsics full;  // the D435 of the vine loop (render/realsense.hpp)
  sim::PersistentFrames ctl(params, rec.setup.control.d_c, rec.setup.roi_center_world, rec.setup.control.roi_radius,
                            rec.setup.ooi_range_m, full, rec.setup.every);
  ctl.set_shoulder(sim::arm_shoulder_world(rec.setup.T_world_base));  // the search's reach test, as live
  std::vector<const sim::FrameRow*> all = shard_frames(rec, 1, 1);
  const auto [first, last] = unveil::shard_range(all.size(), shard_i, shard_k);
  const ReplayLineKeys line_keys(rec);
  int failed = 0;
  for (std::size_t k = 0; k < last; ++k) {
    const sim::FrameRow& f = *all[k];
    try {
      const LoadedFrame lf = load_frame(o, rec, pp, f);
      // The sweep's joint margin, as live: the joints logged at the capture, the stepper's limits.
      if (const std::optional<JointVector> q = sim::joints_at(rec.joints, f.t_capture))
        ctl.set_joint_margin(sim::joint_limit_margin(*q, StepperParams{}));
      const PersistentStep ps = ctl.step(lf.pipeline, lf.pcd.cloud, lf.T_world_cam, f.t_capture, f.index);
      if (k < first) continue;  // the frames before the shard build the memory only
      nlohmann::json j = frame_line(rec, line_keys, f, lf, ps.v_c2);
      j["controller"] = "persistent-unveil";
      j["memory_voxels"] = ps.memory_size;
      j["field_norm"] = ps.field.mean_push.norm();
      j["nearest_obstacle_m"] = ps.nearest_obstacle;
      j["searching"] = ps.searching;
      j["holding"] = ps.holding;
      // With hold_servo: the held view's camera position (world frame) the loop pulls the camera to.
      j["hold_world"] = ps.p_world_hold ? vec_json(*ps.p_world_hold) : nlohmann::json();
      std::cout << j.dump() << '\n' << std::flush;
    } catch (const std::exception& e) {
      ++failed;
      std::cerr << "unveil replay: " << f.file << ": " << e.what() << " (skipped)" << std::endl;
    }
  }
  if (failed > 0) {
    std::cerr << "unveil replay: " << failed << " frames failed" << std::endl;
    return 1;
  }
  return 0;
}

int run(const Options& o) {
  const bool persistent = o.controller == "persistent-unveil";
  if (!persistent && o.controller != "paper")
    throw Error("--controller: '" + o.controller + "' must be paper or persistent-unveil");
  if (!o.views.empty()) {
    if (persistent) throw Error("--views: only with --controller paper");
    prepare_views_dir(o.views);
  }
  if (!is_vine_recording(o.dir)) {
    if (persistent)
      throw Error(o.dir + ": --controller persistent-unveil replays recordings of unveil vine --out (it needs the "
                  "arm's camera pose and the ROI of every frame)");
    return run_replay_input(o.dir, o.input, o.jobs, o.shard, o.threads, o.views);
  }
  if (persistent ? o.input_options_but_config_given : o.input_options_given)
    throw Error(o.dir + ": a recording of unveil vine --out takes its ROI and parameters from summary.json" +
                (persistent ? std::string(" (--config: the persistent-unveil parameters only)") : std::string()));
  const int jobs = static_cast<int>(parse_count(o.jobs, "--jobs", 1));
  if (o.threads < 0) throw Error("--threads = " + std::to_string(o.threads) + ": must be >= 0 (0: all)");
  const auto [shard_i, shard_k] = parse_shard(o.shard);
  if (persistent && jobs > 1)
    throw Error("--jobs: persistent-unveil takes the frames in order (each builds on the ones before); use --shard");
  if (persistent && o.clamps) throw Error("--clamps: only with --controller paper");
  const sim::Recording rec = sim::read_recording(o.dir);
  note_recording(o.dir, rec, o.controller);

  sim::VinePipelineParams pp;
  pp.every = 1;  // the recorded frames are already undersampled
  pp.ooi_range_m = rec.setup.ooi_range_m;
  pp.control = rec.setup.control;
  pp.threads = jobs > 1 ? 1 : o.threads;
  if (persistent) return run_persistent(o, rec, pp, shard_i, shard_k);
  const std::vector<const sim::FrameRow*> frames = shard_frames(rec, shard_i, shard_k);
  const ReplayLineKeys line_keys(rec);

  int failed = 0;
  in_order(
      frames.size(), jobs, [&](std::size_t k) { return process_frame(o, rec, pp, line_keys, *frames[k]); },
      [&](std::size_t k, const Outcome& r) {
        if (r.ok) {
          std::cout << r.line << '\n' << std::flush;
        } else {
          ++failed;
          std::cerr << "unveil replay: " << frames[k]->file << ": " << r.line << " (skipped)" << std::endl;
        }
      });
  if (failed > 0) {
    std::cerr << "unveil replay: " << failed << " of " << frames.size() << " frames failed" << std::endl;
    return 1;
  }
  return 0;
}

const Registrar reg("replay",
                    "Offline processing of a recording (unveil vine --out, a directory of PCD files, FILE.mcap, a "
                    "rosbag2 directory or a ROS 1 FILE.bag): per frame the pipeline, v_c1, v_c2 and u_c as one JSON line (frame order); --jobs, --shard I/K",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("dir", o->dir, "the recording: unveil vine --out DIR, a directory of PCD files, FILE.mcap, a rosbag2 directory or FILE.bag (ROS 1)")->required();
                      sub.add_option("--jobs", o->jobs,
                                     "frames processed in parallel (default 1; a PCD directory or a bag with 1: a second "
                                     "thread reads the next frame meanwhile, and each line's wait_ms is how long the "
                                     "pipeline waited for its frame, read_ms how long reading it took)")
                          ->type_name("INT");
                      sub.add_option("--shard", o->shard,
                                     "I/K: process only the I-th (1..K) of K contiguous blocks of frames; the K outputs "
                                     "concatenate to the whole");
                      sub.add_option("--threads", o->threads, "pipeline threads with --jobs 1 (0: all)");
                      sub.add_option("--controller", o->controller,
                                     "paper (eq. (1)-(11) on each frame alone; default) or persistent-unveil (its v_c2 "
                                     "with the memory, obstacle map, patience and search built from the frames before, "
                                     "in order; recordings of unveil vine --out only; a shard replays the frames before "
                                     "it without printing them; --config FILE sets its parameters from the file's "
                                     "`persistent:` section)");
                      sub.add_flag("--clamps", o->clamps,
                                   "add the share of v_c2 carried by the r_hat_min / lever_min clamps (slow: every pair)");
                      sub.add_option("--views", o->views,
                                     "DIR: also write one PNG per frame, DIR/NNNNNN.png (NNNNNN: the recording's frame "
                                     "number, else the frame's index in the input), the picture unveil view draws of "
                                     "the frame's processed cloud (PCD directory or bag: undersampled by --every) and ROI; "
                                     "unorganized clouds projected with the D435 intrinsics; written by whichever job "
                                     "processes the frame; --controller paper only");
                      add_replay_input_options(sub, o->input);
                      return [o, &sub] {
                        o->input_options_given = o->input.any_given(sub);
                        o->input_options_but_config_given = o->input.any_given(sub, "--config");
                        return run(*o);
                      };
                    });

}  // namespace
}  // namespace unveil::app
