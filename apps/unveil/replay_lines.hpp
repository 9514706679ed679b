// What makes `unveil replay`'s JSON lines mergeable (`unveil merge FILE...`): every line names the
// recording it comes from and its place among the recording's written frames, so that the lines
// of the shards (--shard I/K, saved to files) can be checked to be of one recording, without
// overlap or gap, and put back in the order of the whole run.
//   "recording": a 64-bit FNV-1a hash (16 hex digits) of the recording's frames.csv rows as
//                read (frames_csv_row of every row): the same on every machine that holds a copy;
//   "seq":       [k, N]: the frame is the k-th (0-based) of the N frames with a file.
// Both are the same in a shard's output and in the whole run's.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_map>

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

}  // namespace unveil::app
