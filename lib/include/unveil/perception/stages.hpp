/// @file
/// The perception stages of the design card, each a function from a cloud to a cloud:
///
///   recorded or rendered frame -> undersample | voxel | crop | segment -> labeled cloud (label 1 = OOI)
///
/// Every stage drops invalid points (NaN, infinite, exactly (0,0,0), see is_valid) and keeps the
/// rgb and label of the points it keeps. The output of every stage is an unorganized cloud
/// (height 1), in the input's point order (voxel: in voxel order). Stages that only keep or relabel
/// points take the cloud by value and work in place, so a caller that moves its cloud in pays no
/// copy. A Pipeline is a list of such callables. OpenMP splits the work over omp_get_max_threads().
#pragma once
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "unveil/perception/cloud.hpp"

namespace unveil {

/// The valid points of `in`, in order (every stage ends with this).
Cloud drop_invalid(Cloud in);

/// The paper's uniform undersampling (Section VI, "under-sampled 5 times"): keeps the points whose
/// index in the input (row-major over an organized frame) is a multiple of `every`, then drops the
/// invalid ones. `every` = 1 keeps every valid point. Throws Error unless every >= 1.
Cloud undersample(const Cloud& in, int every);

/// Voxel-grid undersampling with PCL's VoxelGrid: one point per occupied cubic voxel of edge
/// `leaf_m` [m], at the centroid of its points, with the mean colour and the majority label.
/// Throws Error when leaf_m is not finite and positive, or too small for the cloud's extent
/// (PCL would silently return the input when its integer voxel indices overflow).
Cloud voxel(const Cloud& in, double leaf_m);

/// Drops the points farther than `max_range_m` [m] (Euclidean distance from the camera origin);
/// points at exactly max_range_m are kept. Throws Error unless max_range_m is finite and > 0.
Cloud crop(Cloud in, double max_range_m);

/// HSV thresholds in OpenCV's 8-bit convention: H in [0, 180], S and V in [0, 255]. A colour is
/// selected when all three channels are inside their ranges (inclusive); when hue_lo > hue_hi the
/// hue range wraps through red: H >= hue_lo or H <= hue_hi.
struct HsvThresholds {
  ///@{
  int hue_lo = 170, hue_hi = 10;  ///< red, wrapping through 0 (brown cane sits at H ~ 10-20)
  ///@}
  ///@{
  /// Saturation range, inclusive.
  int sat_lo = 120, sat_hi = 255;
  ///@}
  ///@{
  /// Value (brightness) range, inclusive.
  int val_lo = 60, val_hi = 255;
  ///@}
  /// Empty when usable; else one line naming the field and the bad value.
  std::string validate() const;
  /// Whether an OpenCV HSV triple (H 0-180) passes. Inline: it is called once per point.
  bool selects(int h, int s, int v) const {
    const bool hue_ok = hue_lo <= hue_hi ? (h >= hue_lo && h <= hue_hi) : (h >= hue_lo || h <= hue_hi);
    return hue_ok && s >= sat_lo && s <= sat_hi && v >= val_lo && v <= val_hi;
  }
};

/// The parameters of segment() and classify_frame().
struct SegmentParams {
  /// The colour of the object of interest.
  HsvThresholds hsv;
  /// The OOI detection range [m] (Section VI: 0.5 m): OOI-coloured points farther than this from
  /// the camera are not reported as OOI; they are dropped from the output. <= 0 or +inf: no limit.
  double ooi_range_m = 0.5;
  /// Empty when usable; else one line naming the field and the bad value.
  std::string validate() const;
};

/// What segment() did, for the caller's diagnostics.
struct SegmentStats {
  std::size_t ooi = 0;                 ///< points labeled 1 in the output
  std::size_t obstacles = 0;           ///< points labeled 0 in the output
  std::size_t dropped_beyond_range = 0;  ///< OOI-coloured points beyond ooi_range_m (dropped)
};

/// Labels each valid point by its colour: converted to HSV with OpenCV's cvtColor (COLOR_BGR2HSV,
/// 8-bit), label 1 (kOoiLabel) when `params.hsv` selects it, else 0. OOI-coloured points beyond
/// params.ooi_range_m are dropped. Parallel over points with OpenMP. Throws Error on bad params.
Cloud segment(Cloud in, const SegmentParams& params = {}, SegmentStats* stats = nullptr);

/// The robot's per-frame front end in one pass over the frame: the same points, in the same order,
/// as split_by_label(segment(undersample(frame, every), params)) (every == 1: no undersampling),
/// without the intermediate clouds. Parallel over chunks with OpenMP. Throws Error on bad params.
LabeledPoints classify_frame(const Cloud& frame, int every, const SegmentParams& params = {},
                             SegmentStats* stats = nullptr);

/// classify_frame() of points read in place from the caller's buffer (a recorded PointCloud2
/// message): the same points, in the same order, as classify_frame() of the cloud of those records,
/// without building it. Throws Error on bad params, and when records are given (count > 0) with no
/// data, a zero stride, or a field that does not fit in the stride.
LabeledPoints classify_frame(const PackedPoints& frame, int every, const SegmentParams& params = {},
                             SegmentStats* stats = nullptr);

/// The OpenCV HSV (8-bit, H 0-180) of one packed PCL colour, through cvtColor: for tests and tools.
void rgb_to_hsv(std::uint8_t r, std::uint8_t g, std::uint8_t b, int& h, int& s, int& v);

/// One stage of a pipeline: a named function from cloud to cloud.
struct Stage {
  /// The stage's name: "undersample", "voxel", "crop" and "segment" for the built-in stages.
  std::string name;
  /// The stage itself.
  std::function<Cloud(Cloud)> run;
};

/// A list of stages applied in order: Pipeline{}.then(...).then(...).run(frame).
class Pipeline {
 public:
  /// Appends a stage `f` named `name`; returns *this.
  Pipeline& then(std::string name, std::function<Cloud(Cloud)> f) {
    stages_.push_back({std::move(name), std::move(f)});
    return *this;
  }
  /// Appends undersample(every); throws Error now unless every >= 1.
  Pipeline& then_undersample(int every);
  /// Appends voxel(leaf_m).
  Pipeline& then_voxel(double leaf_m);
  /// Appends crop(max_range_m).
  Pipeline& then_crop(double max_range_m);
  /// Appends segment(params); throws Error now on bad params.
  Pipeline& then_segment(const SegmentParams& params = {});
  /// Applies the stages in order to `in`.
  Cloud run(Cloud in) const;
  /// The stages, in order.
  const std::vector<Stage>& stages() const { return stages_; }

 private:
  std::vector<Stage> stages_;
};

}  // namespace unveil
