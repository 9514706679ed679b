/// @file
/// A picture of one classified frame, to look through a recording: the camera image rebuilt from
/// the cloud, the object-of-interest (OOI) points highlighted, the obstacle points that push
/// (r_hat < d_0 on some ray of eq. (5)-(9)) tinted by how close they come to the ray, and v_c2 of
/// eq. (11) as an arrow from the image centre with a legend. `unveil view` and `unveil replay
/// --views` draw it.
///
/// Layout. An organized cloud (height > 1) is drawn pixel for pixel: cloud point (j, v) covers the
/// `every` image pixels (every*j .. every*j + every-1, v), so a cloud undersampled by columns (the
/// vine loop's recorded frames, sim::undersample_every) is drawn at the camera's width. An
/// unorganized cloud is projected with the intrinsics (render/realsense.hpp: pixel (u, v) =
/// round(fx x/z + cx), round(fy y/z + cy)), each point filling the every x every square around its
/// pixel (its undersampling footprint), the nearest point (smallest z) winning each pixel.
///
/// Colours. Points the controller used as OOI: kOoiColour, with a one-pixel kOutlineColour outline
/// around them (not over pushing obstacles). Obstacle points of a contributing pair: push_colour of
/// 1 - max(0, r_hat_min)/d_0, with r_hat_min the smallest r_hat of eq. (6) over the OOI rays, so 1
/// (red) at the ray and near 0 (yellow) at the edge of the barrier. Every other point: its own rgb.
/// Pixels no point covers: black. The arrow (kArrowColour) is v_c2's translation (v_x, v_y) on
/// the image plane (x right, y down), of length arrow_length() (logarithmic: v_c2 spans decades,
/// the clamps of eq. (6) and (9) make it large), a dot when shorter than a pixel; the ROI centre, when given and in front of the camera, is a kRoiColour cross.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "unveil/control/params.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/perception/cloud.hpp"
#include "unveil/render/realsense.hpp"

namespace unveil {

/// An 8-bit RGB colour.
using Rgb = std::array<std::uint8_t, 3>;

/// The fill of the OOI points (magenta: no leaf, cane or fruit has it).
constexpr Rgb kOoiColour{255, 0, 255};
/// The outline around the OOI points (white).
constexpr Rgb kOutlineColour{255, 255, 255};
/// The v_c2 arrow (cyan).
constexpr Rgb kArrowColour{0, 255, 255};
/// The ROI centre's cross (blue).
constexpr Rgb kRoiColour{40, 80, 255};
/// The speed of the arrow's scale [m/s]: |(v_x, v_y)| = kArrowRefMps (10^k - 1) is drawn k /
/// kArrowDecades of the full length.
constexpr double kArrowRefMps = 1e-3;
/// Decades of speed above kArrowRefMps the arrow spans before it reaches its full length.
constexpr double kArrowDecades = 9.0;

/// The arrow's length [px] for a speed |(v_x, v_y)| = `speed` [m/s] in a width x height image:
/// 0.45 min(width, height) min(1, log10(1 + speed / kArrowRefMps) / kArrowDecades).
double arrow_length(double speed, int width, int height);

/// The tint of a pushing obstacle point: strength in [0, 1] (clamped) from yellow (0) to red (1).
Rgb push_colour(double strength);

/// How to draw a frame.
struct FrameViewParams {
  /// Projects an unorganized cloud and gives its image size.
  sim::Intrinsics intrinsics;
  /// The cloud's undersampling stride (see the file comment); 0 = auto_every().
  int every = 0;
  /// d_c and d_0 of the pushing test (eq. (6)); the rest of the controller does not matter here.
  ControlParams control;
  /// Draw the legend (text in the top-left corner).
  bool legend = true;
};

/// The stride `every` = 0 stands for: for an organized cloud whose height is the intrinsics' height
/// and whose width divides theirs, intrinsics.width / width; else 1 (organized) or 5 (unorganized,
/// the paper's uniform 5x undersampling and `unveil replay --every`'s default).
int auto_every(const Cloud& cloud, const sim::Intrinsics& intrinsics);

/// An 8-bit RGB image, row-major.
struct FrameImage {
  ///@{
  /// Size [px].
  int width = 0, height = 0;
  ///@}
  /// r g b of pixel (u, v) at 3 (v width + u).
  std::vector<std::uint8_t> rgb;
  /// The stride the frame was drawn with (FrameViewParams::every, or auto_every()).
  int every = 1;
  /// Obstacle points that push on some ray (a finite obstacle_min_r_hat()).
  std::size_t pushing = 0;
  /// The colour of pixel (u, v) (no bounds check beyond the vector's).
  Rgb at(int u, int v) const;
};

/// For each obstacle point: the smallest r_hat of eq. (6) over the pairs it forms with the OOI
/// points that contribute (pair_terms().contributes), or +inf when it pushes on no ray. Every pair
/// of an obstacle inside the box around the camera and the OOI points grown by d_c + d_0 (where
/// every contributing obstacle lies) goes through pair_terms(); parallel over the obstacles.
std::vector<double> obstacle_min_r_hat(const Points& ooi, const Points& obstacles, const ControlParams& control);

/// The picture of `frame` classified as `ooi` and `obstacles` (the points the controller used, each
/// list in the frame's order, as split_by_label, segment and classify_frame give them: a frame point
/// is matched to the next of them with its coordinates; a valid point matched by neither is drawn
/// with its own colour), with the controller's output `out` (v_c2 and its n, m, pairs; v_c1 when
/// `roi`, the ROI centre in the camera frame, is given). Throws Error (one line) on bad params or an
/// empty frame.
FrameImage draw_frame_view(const Cloud& frame, const Points& ooi, const Points& obstacles, const ControlOutput& out,
                           const std::optional<Eigen::Vector3d>& roi, const FrameViewParams& params);

/// Writes `image` as PNG to `path` under a temporary name and renames it into place. Throws Error
/// (one line naming the file) when it cannot.
void write_png(const std::string& path, const FrameImage& image);

}  // namespace unveil
