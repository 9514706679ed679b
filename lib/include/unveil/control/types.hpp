/// @file
/// Basic types of the control law. Eigen only: no PCL in this part of the API.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <Eigen/Geometry>
#include <vector>

/// The unveil library: the control law of Papageorgiou et al. (u_c = v_c1 + v_c2, eq. (1)), the
/// perception stages that classify a camera frame, the UR5e model and loop, and their I/O.
namespace unveil {

/// A camera body twist [v; w]: linear velocity first, then angular, both in the camera frame.
using Twist = Eigen::Matrix<double, 6, 1>;
/// Points in the camera optical frame (z forward, x right, y down), metres.
using Points = std::vector<Eigen::Vector3d>;

/// pi, to double precision: the one definition every module uses (angles in radians throughout).
constexpr double kPi = 3.14159265358979323846;

/// Skew-symmetric matrix S(a), with S(a) b = a x b.
Eigen::Matrix3d skew(const Eigen::Vector3d& a);

/// |x| of a 3-vector without overflow or underflow of the squared norm (tiny or huge
/// coordinates; the fast path is the plain norm); +inf if a coordinate is not finite.
double safe_norm3(const Eigen::Vector3d& x);

/// The largest |coordinate| [m] of a point the controller accepts: 1 km, far beyond any depth
/// camera's range (a RealSense D435 measures to about 10 m). It makes every accepted point lie
/// within sqrt(3) km of the camera, so the twist has a bound by the parameters and point counts
/// alone (control/bounds.hpp, step 4), and keeps huge garbage coordinates out of the sums.
constexpr double kMaxPointCoordinate = 1e3;
/// A point whose coordinates are all smaller than this [m] is the camera centre: |p|^2 would be
/// below ~1e-300 and, for denormal coordinates, underflow to 0, leaving p / |p| undefined.
constexpr double kMinPointCoordinate = 1e-150;

/// A point the controller may use: each |coordinate| <= kMaxPointCoordinate (false for NaN and
/// inf) and the largest >= kMinPointCoordinate (so not (0,0,0), which is how librealsense and PCL's
/// RealSense grabber mark invalid depth, and with a ray direction p / |p|). A box, not a ball: abs,
/// max and comparisons are exact, so every caller decides alike. Branch-free, so that the vector
/// loops of the frustum kernel call it too. Inline: it runs once per point of every frame.
inline bool is_valid_xyz(double x, double y, double z) {
  constexpr double L = kMaxPointCoordinate, e = kMinPointCoordinate;
  const double ax = std::abs(x), ay = std::abs(y), az = std::abs(z);
  return (ax <= L) & (ay <= L) & (az <= L) & (std::max(ax, std::max(ay, az)) >= e);
}
/// is_valid_xyz() of the point's coordinates.
inline bool is_valid_point(const Eigen::Vector3d& p) { return is_valid_xyz(p.x(), p.y(), p.z()); }

}  // namespace unveil
