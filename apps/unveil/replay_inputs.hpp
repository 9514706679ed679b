// The inputs of `unveil replay` other than a recording of `unveil vine --out`: a directory of PCD
// files (with an optional TUM trajectory of the camera) and the ROS recordings of io/. Each frame
// goes through the shell pipeline's stages, `unveil undersample --every K | unveil segment |
// unveil velocity --roi P`, with P the ROI in that frame's camera frame.
#pragma once
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>

#include "common.hpp"
#include "unveil/io/pcd.hpp"

namespace unveil::app {

struct ReplayInputOptions {
  std::string roi, roi_world, poses, topic, world_frame = "world";
  std::string hue, sat, val, ooi_range;
  int every = 5;
  ControlOptions control;
  /// Whether any option that only these inputs take, other than `except`, was given (a vine
  /// recording refuses them).
  bool any_given(const CLI::App& sub, const std::string& except = "") const;
};

/// Declares --roi --roi-world --poses --topic --world-frame --every --hue --sat --val --ooi-range
/// and the control parameters (--config ...) on `sub`.
void add_replay_input_options(CLI::App& sub, ReplayInputOptions& o);

/// Whether `input` is a recording of `unveil vine --out` (a directory holding summary.json).
bool is_vine_recording(const std::string& input);

/// One frame of an input, before it is read.
struct InputFrame {
  std::string source;           ///< file name or topic
  std::optional<double> stamp;  ///< [s], when known
};

/// One frame as read: its cloud and what its message said of it.
struct LoadedFrame {
  PcdCloud pc;
  InputFrame info;
  std::string frame_id;  ///< the camera frame (bags), empty for PCD files
  std::int64_t stamp_ns = 0;  ///< the cloud's header stamp (bags)
  /// K when `pc` already holds only the points 0, K, 2K, ... of the message's cloud (bags: the
  /// undersampling done as the message is decoded), else 1.
  int every_done = 1;
  /// The message's points as read, when the pipeline reads them so (then `pc` holds no points):
  /// see open_frame_source(). A view into the recording's map, valid while the source lives.
  std::optional<PackedPoints> packed;
};

/// A sequence of clouds that can be read in any order from several threads at once.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::size_t size() const = 0;
  virtual InputFrame frame(std::size_t i) const = 0;
  /// Reads frame i into `out`, reusing its memory where the source can (bags: the cloud's buffer).
  virtual void load(std::size_t i, LoadedFrame& out) const = 0;
  /// Reads frame i.
  LoadedFrame load(std::size_t i) const {
    LoadedFrame f;
    load(i, f);
    return f;
  }
  /// T_world_cam of frame i; throws Error saying why when it is not known.
  virtual Eigen::Isometry3d pose(std::size_t i, const LoadedFrame& f) const = 0;
  /// A note for stderr once every frame is done (e.g. where a cut-short file ends); empty if none.
  virtual std::string trailing_error() const { return {}; }
};

/// The frame source for `input` (a PCD directory; io/ adds the bags). With `in_place`, a bag's
/// clouds that lie uncompressed in the file, in a layout the pipeline reads (packed_points), are
/// read where they lie in the file's map and not converted (LoadedFrame::packed).
std::unique_ptr<FrameSource> open_frame_source(const std::string& input, const ReplayInputOptions& o,
                                               bool in_place = false);

/// `unveil replay INPUT` for every input but a vine recording: one JSON line per frame on stdout;
/// with `views` (a directory, prepared by prepare_views_dir) also one PNG per frame (write_view).
int run_replay_input(const std::string& input, const ReplayInputOptions& o, const std::string& jobs,
                     const std::string& shard, int threads, const std::string& views = "");

}  // namespace unveil::app
