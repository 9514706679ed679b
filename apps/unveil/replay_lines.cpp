#include "replay_lines.hpp"

#include <cstdint>
#include <cstdio>
#include <filesystem>

#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"
#include "unveil/render/frame_view.hpp"
#include "unveil/render/realsense.hpp"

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

void prepare_views_dir(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw Error("--views: " + dir + ": cannot create the directory");
  const std::string probe = (fs::path(dir) / ".unveil-views-probe").string();
  write_file_atomic(probe, "");
  fs::remove(probe, ec);
}

void write_view(const std::string& dir, long number, const ViewFrame& v) {
  FrameViewParams params;
  params.control = v.control;
  const Cloud& frame = *v.frame;
  Cloud processed;
  if (v.every > 1) {
    const bool organized = frame.height > 1 && frame.width % static_cast<std::uint32_t>(v.every) == 0;
    processed = organized ? sim::undersample_every(frame, v.every) : undersample(frame, v.every);
    params.every = v.every;
  }
  const FrameImage img = draw_frame_view(v.every > 1 ? processed : frame, *v.ooi, *v.obstacles, v.out, v.roi_cam, params);
  char name[32];
  std::snprintf(name, sizeof name, "%06ld.png", number);
  write_png((std::filesystem::path(dir) / name).string(), img);
}

}  // namespace unveil::app
