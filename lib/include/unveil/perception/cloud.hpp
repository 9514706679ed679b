/// @file
/// The one point type of the project: pcl::PointXYZRGBL (x y z rgb label), camera optical frame.
/// Label 1 marks an object-of-interest (OOI) point; any other value an obstacle point.
#pragma once
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>

#include "unveil/control/types.hpp"

namespace unveil {

/// A point: x y z [m] in the camera optical frame, packed rgb, label.
using Point = pcl::PointXYZRGBL;
/// A cloud of such points (organized as the camera gives it, or not).
using Cloud = pcl::PointCloud<Point>;

/// The label of an object-of-interest point.
constexpr std::uint32_t kOoiLabel = 1;

/// Finite coordinates and not exactly (0,0,0) (librealsense's mark for invalid depth).
inline bool is_valid(const Point& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && !(p.x == 0.0f && p.y == 0.0f && p.z == 0.0f);
}

/// The valid points of a labeled cloud, split into OOI (label 1) and obstacle points.
struct LabeledPoints {
  /// OOI points (label kOoiLabel) [m].
  Points ooi;
  /// Obstacle points (every other label) [m].
  Points obstacles;
};
/// The valid points of `cloud`, in order, split by label.
LabeledPoints split_by_label(const Cloud& cloud);

}  // namespace unveil
