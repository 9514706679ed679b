#include "replay_lines.hpp"

#include <cstdint>
#include <cstdio>

#include "unveil/core/error.hpp"

namespace unveil::app {

ReplayLineKeys::ReplayLineKeys(const sim::Recording& rec) {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a, 64 bits
  for (const sim::FrameRow& f : rec.frames) {
    for (const char c : sim::frames_csv_row(f)) {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
    if (!f.file.empty()) seq_.emplace(f.index, seq_.size());
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  recording_ = buf;
}

void ReplayLineKeys::put(nlohmann::json& line, const sim::FrameRow& f) const {
  const auto it = seq_.find(f.index);
  if (it == seq_.end()) throw Error("frame " + std::to_string(f.index) + ": not a written frame of the recording");
  line["recording"] = recording_;
  line["seq"] = {it->second, seq_.size()};
}

}  // namespace unveil::app
