#include "replay_inputs.hpp"
#include "replay_lines.hpp"

#include <omp.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>
#include <tuple>

#include "unveil/control/prune.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/bag.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/sequence.hpp"
#include "unveil/perception/stages.hpp"

#include "unveil/sim/paper_sim.hpp"

namespace fs = std::filesystem;

namespace unveil::app {
namespace {

const char* const kInputOnlyOptions[] = {"--roi", "--roi-world", "--poses", "--topic", "--world-frame", "--every",
                                         "--hue", "--sat", "--val", "--ooi-range", "--dc", "--d0", "--k", "--kp",
                                         "--ko", "--radius", "--r-hat-min", "--lever-min", "--config"};

/// A directory of PCD files, with the camera poses of an optional TUM trajectory.
class PcdDirectorySource : public FrameSource {
 public:
  PcdDirectorySource(const std::string& dir, const std::string& poses_path) : frames_(list_pcd_sequence(dir)) {
    if (poses_path.empty()) return;
    poses_ = read_tum(poses_path);
    poses_name_ = poses_path;
    for (const auto& f : frames_) by_stamp_ = by_stamp_ && f.stamp.has_value();
    if (!by_stamp_ && poses_.size() < frames_.size())
      throw Error(poses_path + ": " + std::to_string(poses_.size()) + " poses for " + std::to_string(frames_.size()) +
                  " frames without stamps in their names (matched by order, so one pose per frame is needed)");
  }
  std::size_t size() const override { return frames_.size(); }
  InputFrame frame(std::size_t i) const override { return {frames_[i].name, frames_[i].stamp}; }
  void load(std::size_t i, LoadedFrame& out) const override {
    out.pc = read_pcd(frames_[i].path);
    out.info = frame(i);
    out.frame_id.clear();
    out.stamp_ns = 0;
    out.every_done = 1;
    out.packed.reset();
  }
  Eigen::Isometry3d pose(std::size_t i, const LoadedFrame&) const override {
    if (poses_name_.empty()) throw Error("--roi-world needs the camera poses: --poses FILE (TUM trajectory)");
    if (!by_stamp_) return poses_[i].T;
    const auto T = pose_at_stamp(poses_, *frames_[i].stamp);
    if (!T) {
      std::ostringstream msg;
      msg.precision(17);
      msg << "stamp " << *frames_[i].stamp << " is outside the trajectory " << poses_name_ << " ["
          << poses_.front().stamp << ", " << poses_.back().stamp << "]";
      throw Error(msg.str());
    }
    return *T;
  }

 private:
  std::vector<SequenceFrame> frames_;
  std::vector<StampedPose> poses_;
  std::string poses_name_;
  bool by_stamp_ = true;
};

/// The PointCloud2 messages of one topic of a ROS recording (ROS 2 or ROS 1), the camera poses from its tf.
class BagSource : public FrameSource {
 public:
  BagSource(const std::string& input, const ReplayInputOptions& o, bool need_tf, bool in_place)
      : bag_(input), topic_(bag_.cloud_topic(o.topic)), messages_(bag_.messages(topic_)), world_(o.world_frame),
        every_(o.every), in_place_(in_place) {
    if (!o.poses.empty()) throw Error("--poses: " + input + " is a bag; the camera poses come from its /tf and /tf_static");
    if (need_tf) tf_ = bag_.tf();
  }
  std::size_t size() const override { return messages_.size(); }
  InputFrame frame(std::size_t) const override { return {topic_, std::nullopt}; }
  void load(std::size_t i, LoadedFrame& out) const override {
    // The pipeline reads the points of an uncompressed message where they lie in the file's map,
    // its pages mapped by this thread. Otherwise (a decompressed chunk is this thread's, and the
    // next message replaces it) the points are read where they lie and only every K-th is
    // converted, into the cloud of the last frame: a full frame is read once, and only where
    // undersample() would look.
    std::string_view points;
    std::optional<std::string_view> kept;
    if (in_place_) kept = bag_.data_in_place(messages_[i]);
    const PointCloud2 msg = decode_pointcloud2(kept ? *kept : bag_.data_view(messages_[i]), bag_.encoding(), &points);
    out.packed.reset();
    if (kept) out.packed = packed_points(msg, points);
    if (out.packed) {
      out.every_done = 1;
      out.pc.cloud.clear();
      out.pc.has_rgb = true;
      out.pc.has_label = false;
    } else {
      out.every_done = std::max(1, every_);
      pointcloud2_to_cloud(msg, points, out.every_done, out.pc);
    }
    out.info = {topic_, msg.stamp.seconds()};
    out.frame_id = msg.frame_id;
    out.stamp_ns = msg.stamp.nanoseconds();
  }
  Eigen::Isometry3d pose(std::size_t, const LoadedFrame& f) const override {
    return tf_.lookup(world_, f.frame_id, f.stamp_ns);
  }
  std::string trailing_error() const override { return bag_.problems(); }

 private:
  RosBag bag_;
  std::string topic_;
  std::vector<RosBag::Message> messages_;
  std::string world_;
  int every_ = 1;
  bool in_place_ = false;
  TfBuffer tf_;
};

std::pair<int, int> int_range(const std::string& text, const char* what) {
  const auto v = parse_number_list(text, 2, what);
  const long lo = parse_integer(CLI::detail::to_string(v[0]), what, -1000000, 1e6);
  const long hi = parse_integer(CLI::detail::to_string(v[1]), what, -1000000, 1e6);
  return {static_cast<int>(lo), static_cast<int>(hi)};
}

SegmentParams segment_params(const ReplayInputOptions& o) {
  SegmentParams p;
  if (!o.hue.empty()) std::tie(p.hsv.hue_lo, p.hsv.hue_hi) = int_range(o.hue, "--hue");
  if (!o.sat.empty()) std::tie(p.hsv.sat_lo, p.hsv.sat_hi) = int_range(o.sat, "--sat");
  if (!o.val.empty()) std::tie(p.hsv.val_lo, p.hsv.val_hi) = int_range(o.val, "--val");
  if (!o.ooi_range.empty()) p.ooi_range_m = parse_number(o.ooi_range, "--ooi-range");
  const std::string err = p.validate();
  if (!err.empty()) throw Error("bad threshold: " + err);
  return p;
}

/// What one frame needs besides its cloud: the stages' parameters and where the ROI is.
struct FrameJob {
  int every = 5;
  SegmentParams segment;
  ControlParams control;
  std::optional<Eigen::Vector3d> roi_cam, roi_world;
  int threads = 0;
  std::string views;  ///< --views DIR, or empty
};

FrameJob frame_job(const ReplayInputOptions& o, int threads) {
  FrameJob job;
  if (o.every < 1) throw Error("--every = " + std::to_string(o.every) + ": must be an integer >= 1");
  job.every = o.every;
  job.segment = segment_params(o);
  std::optional<Eigen::Vector3d> roi_file;
  job.control = o.control.resolve(&roi_file);
  if (!o.roi.empty() && !o.roi_world.empty()) throw Error("--roi and --roi-world: give one of them");
  const auto xyz = [](const std::string& text, const char* what) {
    const auto v = parse_number_list(text, 3, what);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  if (!o.roi.empty()) job.roi_cam = xyz(o.roi, "--roi");
  else if (!o.roi_world.empty()) job.roi_world = xyz(o.roi_world, "--roi-world");
  else if (roi_file) job.roi_cam = *roi_file;
  else throw Error("the ROI is required: --roi X,Y,Z (camera frame), --roi-world X,Y,Z, or roi: [x, y, z] in --config");
  job.threads = threads;
  return job;
}

/// The frame's JSON line: the stages of the shell pipeline on its cloud, loaded in `read_ms`, after
/// the pipeline waited `wait_ms` for it (read ahead; 0 when the pipeline's thread read it). Throws
/// Error on a bad frame.
std::string frame_line(const FrameSource& src, std::size_t i, const LoadedFrame& lf, const FrameJob& job,
                       double read_ms, double wait_ms) {
  const PcdCloud& pc = lf.pc;
  const InputFrame& f = lf.info;
  const auto t2 = std::chrono::steady_clock::now();
  const Eigen::Vector3d p_r = job.roi_cam ? *job.roi_cam : Eigen::Vector3d(src.pose(i, lf).inverse() * *job.roi_world);
  LabeledPoints pts;
  const int every = lf.every_done == job.every ? 1 : job.every;  // what the reader left to do
  if (lf.packed) {
    pts = classify_frame(*lf.packed, every, job.segment);
  } else if (pc.has_label) {
    pts = split_by_label(undersample(pc.cloud, every));
  } else {
    if (!pc.has_rgb) throw Error("the cloud has neither a label nor an rgb field (segmentation needs colour)");
    pts = classify_frame(pc.cloud, every, job.segment);
  }
  const ControlOutput out = control_law_pruned(p_r, pts.ooi, pts.obstacles, job.control, kFastestPrune, job.threads);
  const auto t3 = std::chrono::steady_clock::now();
  if (!job.views.empty())
    write_view(job.views, static_cast<long>(i), {&pc.cloud, every, &pts.ooi, &pts.obstacles, out, p_r, job.control});
  nlohmann::json j;
  j["index"] = i;
  j["stamp"] = f.stamp ? nlohmann::json(*f.stamp) : nlohmann::json(nullptr);
  j["source"] = f.source;
  j["n"] = out.n;
  j["m"] = out.m;
  j["pairs"] = out.pairs;
  j["v_c1"] = vec_json(out.v_c1);
  j["v_c2"] = vec_json(out.v_c2);
  j["u_c"] = vec_json(out.u_c);
  j["ms"] = std::chrono::duration<double, std::milli>(t3 - t2).count();
  j["read_ms"] = read_ms;
  j["wait_ms"] = wait_ms;
  return j.dump();
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Loads frame i on the calling thread and gives its line (the --jobs path).
std::string process_frame(const FrameSource& src, std::size_t i, const FrameJob& job) {
  static thread_local LoadedFrame lf;  // its cloud's memory is reused from frame to frame
  const auto t0 = std::chrono::steady_clock::now();
  src.load(i, lf);
  return frame_line(src, i, lf, job, ms_since(t0), 0.0);
}

/// The frames [first, last) read one ahead on a thread of its own: frame k+1 is read and decoded
/// while the pipeline works on frame k, so that reading costs the pipeline only what it takes
/// beyond the pipeline's time. Two slots, taken in turn; a slot is refilled once released.
class ReadAhead {
 public:
  struct Slot {
    LoadedFrame frame;
    std::string error;  ///< why load() failed, or empty
    double read_ms = 0.0;
    bool full = false;
  };

  ReadAhead(const FrameSource& src, std::size_t first, std::size_t last)
      : src_(src), first_(first), last_(last), reader_([this] { run(); }) {}
  ReadAhead(const ReadAhead&) = delete;
  ReadAhead& operator=(const ReadAhead&) = delete;
  ~ReadAhead() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    reader_.join();
  }

  /// Waits for frame `first + k` (k = 0, 1, ... in turn) and gives its slot; `wait_ms` is the time waited.
  Slot& take(std::size_t k, double& wait_ms) {
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(mutex_);
    Slot& s = slots_[k % kSlots];
    changed_.wait(lock, [&] { return s.full; });
    wait_ms = ms_since(t0);
    return s;
  }
  /// Gives the slot of frame `first + k` back to the reader.
  void release(std::size_t k) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      slots_[k % kSlots].full = false;
    }
    changed_.notify_all();
  }

 private:
  void run() {
    for (std::size_t i = first_; i < last_; ++i) {
      Slot& s = slots_[(i - first_) % kSlots];
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return stop_ || !s.full; });
        if (stop_) return;
      }
      // The slot is the reader's until it is marked full: the pipeline does not touch it.
      s.error.clear();
      const auto t0 = std::chrono::steady_clock::now();
      try {
        src_.load(i, s.frame);
      } catch (const std::exception& e) {
        s.error = e.what();
      }
      s.read_ms = ms_since(t0);
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        s.full = true;
      }
      changed_.notify_all();
    }
  }

  const FrameSource& src_;
  const std::size_t first_, last_;
  static constexpr std::size_t kSlots = 2;
  Slot slots_[kSlots];
  std::mutex mutex_;
  std::condition_variable changed_;
  bool stop_ = false;
  std::thread reader_;  // last: starts once the rest is built
};

/// The frames [first, last) of shard I/K ("" is the whole).
std::pair<std::size_t, std::size_t> shard_range(const std::string& shard, std::size_t n) {
  const auto [i, k] = parse_shard(shard);
  return unveil::shard_range(n, i, k);
}

}  // namespace

bool ReplayInputOptions::any_given(const CLI::App& sub, const std::string& except) const {
  for (const char* name : kInputOnlyOptions)
    if (name != except && sub.count(name) > 0) return true;
  return false;
}

void add_replay_input_options(CLI::App& sub, ReplayInputOptions& o) {
  const SegmentParams d;
  const auto pair = [](int a, int b) { return std::to_string(a) + "," + std::to_string(b); };
  sub.add_option("--roi", o.roi, "PCD directory or bag: ROI centre X,Y,Z [m] in the camera frame of every frame");
  sub.add_option("--roi-world", o.roi_world,
                 "PCD directory or bag: ROI centre X,Y,Z [m] in the world frame (needs the camera poses: --poses, or tf)");
  sub.add_option("--poses", o.poses,
                 "PCD directory: the camera in the world frame, TUM trajectory (timestamp tx ty tz qx qy qz qw), "
                 "matched by stamp when every file name is a time in seconds, else by order");
  sub.add_option("--topic", o.topic, "bag: the PointCloud2 topic (needed when the bag holds several)");
  sub.add_option("--world-frame", o.world_frame, "bag: the tf frame of --roi-world (default world)");
  sub.add_option("--every", o.every, "PCD directory or bag: keep every K-th point, as unveil undersample (default 5)");
  sub.add_option("--hue", o.hue, "segmentation of clouds without label: hue LO,HI (default " + pair(d.hsv.hue_lo, d.hsv.hue_hi) + ")");
  sub.add_option("--sat", o.sat, "... saturation LO,HI (default " + pair(d.hsv.sat_lo, d.hsv.sat_hi) + ")");
  sub.add_option("--val", o.val, "... value LO,HI (default " + pair(d.hsv.val_lo, d.hsv.val_hi) + ")");
  sub.add_option("--ooi-range", o.ooi_range, "... OOI detection range [m] (default " + CLI::detail::to_string(d.ooi_range_m) + ")");
  o.control.add_to(sub);
}

bool is_vine_recording(const std::string& input) {
  std::error_code ec;
  return fs::is_directory(input, ec) && fs::exists(fs::path(input) / "summary.json", ec);
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& input, const ReplayInputOptions& o, bool in_place) {
  std::error_code ec;
  if (RosBag::is_bag(input)) return std::make_unique<BagSource>(input, o, !o.roi_world.empty(), in_place);
  if (fs::is_directory(input, ec)) {
    if (!o.topic.empty()) throw Error("--topic: " + input + " is a directory of PCD files, not a bag");
    return std::make_unique<PcdDirectorySource>(input, o.poses);
  }
  if (!fs::exists(input, ec)) throw Error(input + ": no such file or directory");
  throw Error(input + ": not a recording unveil reads (.mcap, a rosbag2 directory, a ROS 1 .bag, a directory of PCD files or of "
                      "`unveil vine --out`)");
}

int run_replay_input(const std::string& input, const ReplayInputOptions& o, const std::string& jobs_text,
                     const std::string& shard, int threads, const std::string& views) {
  std::error_code ec;
  if (!fs::exists(input, ec)) throw Error(input + ": no such file or directory");
  const int jobs = static_cast<int>(parse_integer(jobs_text, "--jobs", 1, 1e9));
  if (threads < 0) throw Error("--threads = " + std::to_string(threads) + ": must be >= 0 (0: all)");
  FrameJob job = frame_job(o, jobs > 1 ? 1 : threads);
  job.views = views;
  // --views draws each frame's cloud: the frames are then converted.
  const std::unique_ptr<FrameSource> src = open_frame_source(input, o, views.empty());
  const auto [first, last] = shard_range(shard, src->size());
  const long n = static_cast<long>(last - first);
  int failed = 0;
  const auto emit = [&](std::size_t i, const std::string& line, const std::string& error) {
    if (error.empty()) {
      std::cout << line << '\n' << std::flush;
    } else {
      ++failed;
      std::cerr << "unveil replay: " << src->frame(i).source << " (frame " << i << "): " << error << " (skipped)" << std::endl;
    }
  };
  if (jobs == 1) {
    ReadAhead ahead(*src, first, last);
    for (long k = 0; k < n; ++k) {
      const std::size_t i = first + static_cast<std::size_t>(k);
      double wait_ms = 0.0;
      ReadAhead::Slot& s = ahead.take(static_cast<std::size_t>(k), wait_ms);
      std::string line, error = s.error;
      if (error.empty()) {
        try {
          line = frame_line(*src, i, s.frame, job, s.read_ms, wait_ms);
        } catch (const std::exception& e) {
          error = e.what();
        }
      }
      ahead.release(static_cast<std::size_t>(k));
      emit(i, line, error);
    }
  } else {
    // Frames in parallel, lines in frame order: each thread waits in the ordered block for its
    // turn, and emit() (which counts the failures) runs in that block only.
#pragma omp parallel for ordered schedule(dynamic, 1) num_threads(jobs)
    for (long k = 0; k < n; ++k) {
      const std::size_t i = first + static_cast<std::size_t>(k);
      std::string line, error;
      try {
        line = process_frame(*src, i, job);
      } catch (const std::exception& e) {
        error = e.what();
      }
#pragma omp ordered
      emit(i, line, error);
    }
  }
  const std::string trailing = src->trailing_error();
  if (!trailing.empty()) std::cerr << "unveil replay: " << trailing << std::endl;
  if (failed > 0) std::cerr << "unveil replay: " << failed << " of " << n << " frames failed" << std::endl;
  return failed > 0 || !trailing.empty() ? 1 : 0;
}

}  // namespace unveil::app
