// What makes `unveil replay`'s JSON lines mergeable (`unveil merge FILE...`): every line names the
// recording it comes from and its place among the recording's written frames, so that the lines
// of the shards (--shard I/K, saved to files) can be checked to be of one recording, without
// overlap or gap, and put back in the order of the whole run.
//   "recording": a 64-bit FNV-1a hash (16 hex digits) of the recording's frames.csv rows as
//                read (frames_csv_row of every row): the same on every machine that holds a copy;
//   "seq":       [k, N]: the frame is the k-th (0-based) of the N frames with a file.
// Both are the same in a shard's output and in the whole run's.
//
// The pictures of `unveil replay --views DIR` (render/frame_view.hpp): DIR/NNNNNN.png per frame,
// NNNNNN its number (a vine recording's frame index, else the frame's index in the input).
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_map>

#include "unveil/control/unveil.hpp"
#include "unveil/perception/cloud.hpp"
#include "unveil/sim/recording.hpp"

namespace unveil::app {

class ReplayLineKeys {
 public:
  explicit ReplayLineKeys(const sim::Recording& rec);
  /// Sets "recording" and "seq" of the line of frame `f` (a frame of the recording with a file).
  void put(nlohmann::json& line, const sim::FrameRow& f) const;

 private:
  std::string recording_;
  std::unordered_map<int, std::size_t> seq_;  ///< frame index -> place among the written frames
};

/// Creates the directory of --views (and its parents) and checks that a file can be made in it;
/// throws Error (one line) when it cannot.
void prepare_views_dir(const std::string& dir);

/// One frame of --views: the frame as read, how it was undersampled for the pipeline (keep every
/// `every`-th point; 1: as it is), the points the controller classified, its output and the ROI
/// centre in the camera frame.
struct ViewFrame {
  const Cloud* frame = nullptr;
  int every = 1;
  const Points* ooi = nullptr;
  const Points* obstacles = nullptr;
  ControlOutput out;
  Eigen::Vector3d roi_cam = Eigen::Vector3d::Zero();
  ControlParams control;
};

/// Draws the frame as `unveil view` draws its processed cloud and writes DIR/NNNNNN.png (temporary
/// name + rename). The processed cloud is the frame undersampled by `every`: organized (columns
/// every*j, drawn `every` pixels wide) when the frame is organized and `every` divides its width,
/// else unorganized (projected with the D435 intrinsics, every x every footprints); with every = 1
/// the frame itself, drawn with auto_every(). Throws Error naming the file.
void write_view(const std::string& dir, long number, const ViewFrame& v);

}  // namespace unveil::app
