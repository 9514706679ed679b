// Basic types of the control law. Eigen only: no PCL in this part of the API.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace unveil {

/// A camera body twist [v; w]: linear velocity first, then angular, both in the camera frame.
using Twist = Eigen::Matrix<double, 6, 1>;
/// Points in the camera optical frame (z forward, x right, y down), metres.
using Points = std::vector<Eigen::Vector3d>;

/// Skew-symmetric matrix S(a), with S(a) b = a x b.
Eigen::Matrix3d skew(const Eigen::Vector3d& a);

/// The largest |coordinate| [m] of a point the controller accepts: 1 km, far beyond any depth
/// camera's range (a RealSense D435 measures to about 10 m). It makes every accepted point lie
/// within sqrt(3) km of the camera, so the twist has a bound by the parameters and point counts
/// alone (control/bounds.hpp, step 4), and keeps huge garbage coordinates out of the sums.
constexpr double kMaxPointCoordinate = 1e3;
/// A point whose coordinates are all smaller than this [m] is the camera centre: |p|^2 would be
/// below ~1e-300 and, for denormal coordinates, underflow to 0, leaving p / |p| undefined.
constexpr double kMinPointCoordinate = 1e-150;

/// A point the controller may use: each coordinate within +-kMaxPointCoordinate (so finite: NaN
/// and inf fail the comparisons) and at least one of magnitude kMinPointCoordinate or more (so not
/// (0,0,0), which is how librealsense and PCL's RealSense grabber mark invalid depth, and with a
/// ray direction p / |p|). A box, not a ball, so that the test is exact (no rounding for a vector
/// twin to disagree with). Inline: it runs once per point of every frame.
inline bool is_valid_point(const Eigen::Vector3d& p) {
  constexpr double L = kMaxPointCoordinate, e = kMinPointCoordinate;
  const double x = p.x(), y = p.y(), z = p.z();
  const bool inside = (x >= -L) & (x <= L) & (y >= -L) & (y <= L) & (z >= -L) & (z <= L);
  const bool off_centre = (x >= e) | (x <= -e) | (y >= e) | (y <= -e) | (z >= e) | (z <= -e);
  return inside & off_centre;
}

}  // namespace unveil
