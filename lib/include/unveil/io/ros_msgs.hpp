// The ROS messages unveil reads from bags: sensor_msgs/msg/PointCloud2 and tf2_msgs/msg/TFMessage,
// decoded from ROS 2's CDR (XCDR1, little or big endian, with its 4-byte encapsulation header) or
// from ROS 1's serialization, and a PointCloud2 turned into unveil's Cloud.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "unveil/io/pcd.hpp"

namespace unveil {

/// A ROS time stamp.
struct RosStamp {
  std::int64_t sec = 0;    ///< whole seconds
  std::uint32_t nsec = 0;  ///< nanoseconds within the second
  /// [s], as a double.
  double seconds() const { return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec); }
  /// [ns]: exact, where a double in seconds keeps only ~0.2 us near today's epoch.
  std::int64_t nanoseconds() const { return sec * 1000000000 + static_cast<std::int64_t>(nsec); }
};

/// One field of a PointCloud2's points (sensor_msgs/msg/PointField).
struct PointField {
  std::string name;         ///< e.g. "x", "rgb", "label"
  std::uint32_t offset = 0;  ///< [bytes] from the start of a point
  std::uint8_t datatype = 0;  ///< 1 INT8 2 UINT8 3 INT16 4 UINT16 5 INT32 6 UINT32 7 FLOAT32 8 FLOAT64
  std::uint32_t count = 1;  ///< elements of the datatype in the field
};

/// A sensor_msgs/msg/PointCloud2.
struct PointCloud2 {
  RosStamp stamp;        ///< header.stamp
  std::string frame_id;  ///< header.frame_id
  /// Rows and points per row (height 1 for an unorganized cloud).
  ///@{
  std::uint32_t height = 0, width = 0;
  ///@}
  std::vector<PointField> fields;  ///< the layout of one point
  bool is_bigendian = false;       ///< byte order of `data`
  /// [bytes] of one point and of one row.
  ///@{
  std::uint32_t point_step = 0, row_step = 0;
  ///@}
  std::string data;       ///< the points, row_step * height bytes
  bool is_dense = false;  ///< true when no point is invalid
};

/// A geometry_msgs/msg/TransformStamped.
struct TransformStamped {
  RosStamp stamp;  ///< header.stamp
  /// The parent and child frames (header.frame_id, child_frame_id).
  ///@{
  std::string parent, child;
  ///@}
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< the child frame in the parent frame
};

/// Which serialization the bytes are in.
enum class RosEncoding { cdr, ros1 };

/// Decodes a sensor_msgs/PointCloud2; throws Error ("... shorter than its fields say" and the like)
/// on bytes that do not hold one. With `points`, the point data is not copied: `data` stays empty
/// and `*points` views it inside `bytes` (for pointcloud2_to_cloud(msg, *points, every)).
PointCloud2 decode_pointcloud2(std::string_view bytes, RosEncoding encoding, std::string_view* points = nullptr);
/// Decodes a tf2_msgs/TFMessage.
std::vector<TransformStamped> decode_tf_message(std::string_view bytes, RosEncoding encoding);

/// The CDR (little endian) of a PointCloud2 / TFMessage: for writing bags and for tests.
///@{
std::string encode_pointcloud2_cdr(const PointCloud2& msg);
std::string encode_tf_message_cdr(const std::vector<TransformStamped>& tfs);
///@}

/// The cloud of a PointCloud2: x y z as FLOAT32 or FLOAT64, `rgb`/`rgba` as a FLOAT32 holding the
/// packed bytes or as UINT32, `label` of any numeric type, any field order, padding and
/// point_step; organized clouds keep width x height. NaN or (0,0,0) points are kept as they are
/// (every stage drops them). Throws Error on big-endian data, missing x/y/z, fields past
/// point_step, or row_step * height not matching the data size.
PcdCloud pointcloud2_to_cloud(const PointCloud2& msg);
/// The same from the layout of `msg` and point data `data` (e.g. viewed by decode_pointcloud2),
/// keeping only the points 0, K, 2K, ... of the row-major grid for `every` = K > 1: exactly the
/// points `undersample(cloud, K)` would look at, in their order, invalid ones included. The cloud
/// stays organized (width / K x height, as `unveil render --every K`) when K divides the width of
/// an organized cloud, and is unorganized otherwise. A full frame's points are then read once, and
/// only the K-th.
PcdCloud pointcloud2_to_cloud(const PointCloud2& msg, std::string_view data, int every);
/// The same into `out`, whose memory is reused: a loop over the frames of a recording then writes
/// to memory already mapped instead of fresh pages every frame (a page fault every 4 KiB).
void pointcloud2_to_cloud(const PointCloud2& msg, std::string_view data, int every, PcdCloud& out);
/// The message's points where they are, when the pipeline can read them so: float32 x, y and z, an
/// `rgb`/`rgba` field (float32 or uint32), no `label` field, and the records back to back (one row,
/// or rows without padding). Empty otherwise (pointcloud2_to_cloud() then converts them). Throws
/// Error on what pointcloud2_to_cloud() refuses.
std::optional<PackedPoints> packed_points(const PointCloud2& msg, std::string_view data);
/// Writes a PointCloud2 as a PCD with all its fields as they are (names, types, counts; the bytes
/// between fields and at the ends of rows dropped), organized clouds as width x height, through a
/// temporary file and a rename. `data` is the point data (msg.data, or the view of
/// decode_pointcloud2). Throws Error on what pointcloud2_to_cloud() refuses (no x y z, big-endian
/// data, a layout that does not fit the data), with its messages.
void write_pointcloud2_pcd(const std::string& path, const PointCloud2& msg, std::string_view data, PcdFormat format);

/// The PointCloud2 of a cloud: x y z FLOAT32, rgb FLOAT32 packed, label UINT32 when asked.
PointCloud2 cloud_to_pointcloud2(const Cloud& cloud, bool with_rgb, bool with_label);

}  // namespace unveil
