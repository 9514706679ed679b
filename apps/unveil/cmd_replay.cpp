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
#include "replay_lines.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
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
};

long parse_count(const std::string& text, const std::string& what, long lo) { return parse_integer(text, what, lo, 1e9); }

struct Outcome {
  bool ok = false;
  std::string line;  ///< JSON line, or the error message
};

int run(const Options& o) {
  const int jobs = static_cast<int>(parse_count(o.jobs, "--jobs", 1));
  if (o.threads < 0) throw Error("--threads = " + std::to_string(o.threads) + ": must be >= 0 (0: all)");
  long shard_i = 1, shard_k = 1;
  if (!o.shard.empty()) {
    const auto slash = o.shard.find('/');
    if (slash == std::string::npos) throw Error("--shard '" + o.shard + "': must be I/K, e.g. 2/8");
    shard_i = parse_count(o.shard.substr(0, slash), "--shard I", 1);
    shard_k = parse_count(o.shard.substr(slash + 1), "--shard K", 1);
    if (shard_i > shard_k) throw Error("--shard '" + o.shard + "': I must be between 1 and K");
  }
  const sim::Recording rec = sim::read_recording(o.dir);
  if (!rec.complete || rec.torn_lines > 0)
    std::cerr << "unveil replay: " << o.dir << ": the run did not finish (" << rec.frames.size()
              << " frames recorded" << (rec.torn_lines > 0 ? ", a cut-short last line dropped" : "")
              << "); processing what is there" << std::endl;
  if (rec.setup.controller != "paper")
    std::cerr << "unveil replay: " << o.dir << ": recorded with the " << rec.setup.controller
              << " controller; replay evaluates the paper's law, eq. (1)-(11), on its frames" << std::endl;
  std::vector<const sim::FrameRow*> frames;
  for (const auto& f : rec.frames)
    if (!f.file.empty()) frames.push_back(&f);
  // Shard I of K: the contiguous block [N (I-1) / K, N I / K) of the recorded frames.
  const std::size_t n_all = frames.size();
  const std::size_t first = n_all * static_cast<std::size_t>(shard_i - 1) / static_cast<std::size_t>(shard_k);
  const std::size_t last = n_all * static_cast<std::size_t>(shard_i) / static_cast<std::size_t>(shard_k);
  frames = std::vector<const sim::FrameRow*>(frames.begin() + static_cast<long>(first), frames.begin() + static_cast<long>(last));

  sim::VinePipelineParams pp;
  pp.every = 1;  // the recorded frames are already undersampled
  pp.ooi_range_m = rec.setup.ooi_range_m;
  pp.control = rec.setup.control;
  pp.threads = jobs > 1 ? 1 : o.threads;
  const ReplayLineKeys line_keys(rec);

  const auto process = [&](const sim::FrameRow& f) -> Outcome {
    Outcome out;
    const std::string path = (fs::path(o.dir) / f.file).string();
    try {
      if (!fs::exists(path)) throw Error(path + ": missing");
      const PcdCloud pc = read_pcd(path);
      const sim::PipelineResult pr = sim::run_vine_pipeline(pc.cloud, pp);
      // The pose at the capture time: joints.csv, else the pose logged with the frame.
      const std::optional<Eigen::Isometry3d> T = sim::pose_at(rec.joints, f.t_capture);
      const Eigen::Isometry3d T_world_cam = T ? *T : sim::pose_of(f.p_world_cam, f.q_world_cam);
      const Eigen::Vector3d p_cam_roi = T_world_cam.inverse() * rec.setup.roi_center_world;
      const Twist v_c1 = roi_velocity(p_cam_roi, rec.setup.control);  // eq. (3)
      nlohmann::json j;
      j["frame"] = f.index;
      j["file"] = f.file;
      j["t"] = f.t_capture;
      j["v_c1"] = vec_json(v_c1);
      j["v_c2"] = vec_json(pr.v2.v_c2);
      j["u_c"] = vec_json(v_c1 + pr.v2.v_c2);  // eq. (1)
      j["n"] = pr.v2.n;
      j["m"] = pr.v2.m;
      j["pairs"] = pr.v2.pairs;
      j["r_hat_clamped"] = pr.v2.r_hat_clamped;
      j["lever_clamped"] = pr.v2.lever_clamped;
      j["ms"] = pr.ms;
      j["pose_from"] = T ? "joints.csv" : "frames.csv";
      line_keys.put(j, f);
      if (o.clamps) {
        const sim::ClampShare c = sim::clamp_share(pr.ooi, pr.obstacles, rec.setup.control);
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
      out.ok = true;
      out.line = j.dump();
    } catch (const std::exception& e) {
      out.line = e.what();
    }
    return out;
  };

  std::vector<std::optional<Outcome>> results(frames.size());
  std::mutex mu;
  std::condition_variable cv;
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    if (jobs > 1) omp_set_num_threads(1);  // one core per frame
    for (std::size_t k; (k = next.fetch_add(1)) < frames.size();) {
      Outcome r = process(*frames[k]);
      {
        std::lock_guard<std::mutex> lock(mu);
        results[k] = std::move(r);
      }
      cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  const int n_threads = std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(frames.size(), 1)));
  if (n_threads > 1) {
    for (int t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  }
  int failed = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    Outcome r;
    if (n_threads > 1) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return results[k].has_value(); });
      r = std::move(*results[k]);
    } else {
      r = process(*frames[k]);
    }
    if (r.ok) {
      std::cout << r.line << '\n' << std::flush;
    } else {
      ++failed;
      std::cerr << "unveil replay: " << frames[k]->file << ": " << r.line << " (skipped)" << std::endl;
    }
  }
  for (auto& t : pool) t.join();
  if (failed > 0) {
    std::cerr << "unveil replay: " << failed << " of " << frames.size() << " frames failed" << std::endl;
    return 1;
  }
  return 0;
}

const Registrar reg("replay",
                    "Offline processing of a recorded vine run: per frame the pipeline, v_c1, v_c2 and u_c as one JSON "
                    "line (frame order); --jobs, --shard I/K",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("dir", o->dir, "the recording (unveil vine --out DIR)")->required();
                      sub.add_option("--jobs", o->jobs, "frames processed in parallel (default 1)");
                      sub.add_option("--shard", o->shard,
                                     "I/K: process only the I-th (1..K) of K contiguous blocks of frames; the K outputs "
                                     "concatenate to the whole");
                      sub.add_option("--threads", o->threads, "pipeline threads with --jobs 1 (0: all)");
                      sub.add_flag("--clamps", o->clamps,
                                   "add the share of v_c2 carried by the r_hat_min / lever_min clamps (slow: every pair)");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
