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

/// A point the controller may use: finite coordinates and not exactly (0,0,0), which is how
/// librealsense and PCL's RealSense grabber mark invalid depth. Inline: it runs once per point
/// of every frame.
inline bool is_valid_point(const Eigen::Vector3d& p) {
  return p.allFinite() && !(p.x() == 0.0 && p.y() == 0.0 && p.z() == 0.0);
}

}  // namespace unveil
