/// @file
/// A virtual RealSense D435: colour-aligned depth at 1280x720 rendered from the analytic vine scene
/// as an organized cloud in the camera optical frame (z forward, x right, y down), with depth noise
/// sigma = c z^2 and ground truth about the stalk (the object of interest).
///
/// Pixel convention (librealsense's rs2_deproject_pixel_to_point): pixel (u, v), integers, looks
/// along (x/z, y/z) = ((u - cx)/fx, (v - cy)/fy); the organized cloud's point index is v*width + u.
///
/// Rendering is a z-buffer over analytic primitives: each sphere, capped cylinder and leaf blade is
/// bounded by a box, the box is projected to a screen rectangle, and only the pixels of that
/// rectangle are intersected with the primitive (exact ray-primitive intersection). One thread.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "unveil/perception/cloud.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil::sim {

/// Pinhole intrinsics of the colour-aligned depth stream and its valid depth range.
struct Intrinsics {
  ///@{
  double fx = 910.0, fy = 910.0;  ///< focal lengths [px]
  ///@}
  ///@{
  double cx = 640.0, cy = 360.0;  ///< principal point [px]
  ///@}
  ///@{
  /// Image size [px].
  int width = 1280, height = 720;
  ///@}
  double min_depth = 0.1;  ///< [m]; nearer surfaces still occlude but read as invalid
  double max_depth = 3.0;  ///< [m]
  /// Depth is reported in steps of this size [m], like the D435's Z16 stream with its default
  /// depth scale of 1 mm (x and y follow from the quantized z); 0 = not quantized.
  double depth_unit = 0.001;
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
  /// (u, v) of a camera-frame point with z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const;
  /// The camera-frame point at depth z on the ray of pixel (u, v).
  Eigen::Vector3d back_project(double u, double v, double z) const;
};

/// How the frame marks a pixel without valid depth.
enum class InvalidMode { zero, nan };  ///< (0,0,0) as librealsense, or NaN

/// What one frame looks like. The seed keys the noise of each pixel (a counter-based generator):
/// same seed, same pose, same time -> the same frame; give each frame of a sequence its own seed.
struct RenderParams {
  /// The camera's intrinsics.
  Intrinsics intrinsics;
  double noise_c = 0.0025;  ///< depth noise sigma = noise_c * z^2 [1/m]; 0 = none (D435-like default)
  /// Seed of the depth noise.
  std::uint64_t seed = 0;
  /// How invalid depth is written.
  InvalidMode invalid = InvalidMode::zero;
  double time_s = 0.0;  ///< scene time for the wind [s]
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// What each pixel sees (per-pixel truth; `none` = nothing within the ray).
enum class Kind : std::uint8_t { none = 0, stalk, berry, leaf, leaf_stem, cane, wire };
/// "none", "stalk", "berry", "leaf", "leaf_stem", "cane" or "wire".
const char* kind_name(Kind k);

/// How much of the stalk a frame sees.
struct GroundTruth {
  long stalk_pixels_visible = 0;     ///< pixels whose nearest surface is the stalk, depth in range
  long stalk_pixels_unoccluded = 0;  ///< the same with every other object removed
  /// visible / unoccluded; 0 when the stalk is not in view at all (unoccluded == 0).
  double visible_fraction = 0.0;
};

/// One rendered frame: the cloud the camera gives and the truth behind it.
struct Frame {
  Cloud cloud;  ///< organized width x height, is_dense false; label 1 on stalk pixels, else 0
  std::vector<float> depth;  ///< noise-free depth z of that surface [m], 0 where nothing is hit
  /// Nearest surface per pixel, also where it reads as invalid for being nearer than min_depth
  /// (surfaces wholly beyond max_depth are not rendered: `none`).
  std::vector<Kind> kind;
  /// The stalk's visibility in this frame.
  GroundTruth truth;
  double ms = 0.0;  ///< wall time of the render
};

/// The camera, bound to one scene (the static geometry is compiled once). Not thread-safe; reuse
/// one instance across frames so that its buffers are reused.
class VirtualRealSense {
 public:
  /// Binds the camera to `scene` (compiling its static geometry) with the frame parameters `params`.
  explicit VirtualRealSense(VineScene scene, RenderParams params = {});
  ~VirtualRealSense();
  VirtualRealSense(const VirtualRealSense&) = delete;
  VirtualRealSense& operator=(const VirtualRealSense&) = delete;

  /// Renders the scene as seen from T_world_cam at params().time_s. The returned reference stays
  /// valid until the next render().
  const Frame& render(const Eigen::Isometry3d& T_world_cam);
  /// Ground truth only (no cloud): cheaper, for closed loops that score every frame.
  GroundTruth truth(const Eigen::Isometry3d& T_world_cam);

  /// The frame parameters (set time_s and seed before each render()).
  RenderParams& params() { return params_; }
  /// The frame parameters.
  const RenderParams& params() const { return params_; }
  /// The scene the camera is bound to.
  const VineScene& scene() const { return scene_; }

 private:
  struct Impl;
  VineScene scene_;
  RenderParams params_;
  Impl* impl_;
};

/// Renders one frame (convenience; builds a VirtualRealSense).
Frame render_frame(const VineScene& scene, const Eigen::Isometry3d& T_world_cam, const RenderParams& params);

/// The camera at eye_world looking at target_world, image "down" (+y) as close to world -z as
/// possible (when looking straight up or down, image down is world +y or -y instead).
Eigen::Isometry3d look_at(const Eigen::Vector3d& eye_world, const Eigen::Vector3d& target_world);
/// T_world_cam from X,Y,Z (translation) and RX,RY,RZ (rotation vector, axis * angle [rad]).
Eigen::Isometry3d pose_from_vector(const Eigen::Matrix<double, 6, 1>& xyz_rxryrz);
/// Keeps every `every`-th point of an organized cloud in row-major order (the paper's uniform
/// 5x undersampling). When `every` divides the width the result stays organized
/// (width/every x height, column j = pixel u = every*j); otherwise it is unorganized.
Cloud undersample_every(const Cloud& cloud, int every);

}  // namespace unveil::sim
