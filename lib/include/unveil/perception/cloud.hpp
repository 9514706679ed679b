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
inline bool is_valid_xyz(float x, float y, float z) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && !(x == 0.0f && y == 0.0f && z == 0.0f);
}
/// is_valid_xyz() of the point's coordinates.
inline bool is_valid(const Point& p) { return is_valid_xyz(p.x, p.y, p.z); }

/// Points held in a buffer the caller owns, record by record as a sensor_msgs/PointCloud2 holds
/// them: `count` records of `stride` bytes, x, y and z little-endian float32 at byte offsets `x`,
/// `y` and `z` of each record, and the colour as packed 0x00RRGGBB (little-endian, float32 or uint32
/// bits) at `rgb`. A view: the buffer must outlive it.
struct PackedPoints {
  const unsigned char* data = nullptr;  ///< the first record
  std::size_t count = 0;                ///< records
  std::size_t stride = 16;              ///< bytes from one record to the next
  std::size_t x = 0;    ///< byte offset of x in a record
  std::size_t y = 4;    ///< byte offset of y
  std::size_t z = 8;    ///< byte offset of z
  std::size_t rgb = 12;  ///< byte offset of the packed colour
};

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
