// The one point type of the project: pcl::PointXYZRGBL (x y z rgb label), camera optical frame.
// Label 1 marks an object-of-interest (OOI) point; any other value an obstacle point.
#pragma once
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>

#include "unveil/control/types.hpp"

namespace unveil {

using Point = pcl::PointXYZRGBL;
using Cloud = pcl::PointCloud<Point>;

constexpr std::uint32_t kOoiLabel = 1;

/// Finite coordinates and not exactly (0,0,0) (librealsense's mark for invalid depth).
inline bool is_valid(const Point& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && !(p.x == 0.0f && p.y == 0.0f && p.z == 0.0f);
}

/// The valid points of a labeled cloud, split into OOI (label 1) and obstacle points.
struct LabeledPoints {
  Points ooi;
  Points obstacles;
};
LabeledPoints split_by_label(const Cloud& cloud);

}  // namespace unveil
