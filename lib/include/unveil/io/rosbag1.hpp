// A reader of ROS 1 bags (format 2.0, http://wiki.ros.org/Bags/Format/2.0). A complete, indexed
// bag is read through Debian's rosbag_storage (rosbag::Bag and rosbag::View); a bag without its
// index (a crashed recorder) or cut short anywhere is read by a linear scan of its records, so that
// every complete message before the cut is there. Chunks may be uncompressed, bz2 or lz4. Every
// size read from the file is checked against the file before it is used, and the index is checked
// against the records before rosbag_storage is given the file. The ROS headers stay in the .cpp.
// The message bytes are decoded by io/ros_msgs (decode_pointcloud2 / decode_tf_message with
// RosEncoding::ros1), not by the ROS message types: the same bounds-checked, fuzzed decoders and
// the same PointCloud2 -> cloud conversion as the MCAP route, and no ROS type beyond this reader
// (tests/test_io_rosbag1.cpp checks them against sensor_msgs' own deserialization).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace unveil {

/// One connection (a topic with its message type) of a ROS 1 bag.
struct Ros1Connection {
  std::uint32_t id = 0;  ///< the connection id the messages name
  /// The topic, its message type ("sensor_msgs/PointCloud2") and the type's md5sum.
  ///@{
  std::string topic, type, md5sum;
  ///@}
};

/// One message of a ROS 1 bag.
struct Ros1Message {
  std::size_t connection = 0;  ///< index into Ros1Bag::connections()
  std::uint64_t time_ns = 0;   ///< the record's time [ns]
};

/// A ROS 1 bag, opened from a file or from bytes in memory.
class Ros1Bag {
 public:
  /// Opens `path`: rosbag_storage when its index is complete, else the scan. Throws Error with a
  /// one-line message when it is not a ROS 1 bag 2.0 or its first record is already broken.
  explicit Ros1Bag(const std::string& path);
  /// Scans bag bytes held in memory (never rosbag_storage); `name` stands for the file in messages.
  Ros1Bag(std::string bytes, const std::string& name);
  ~Ros1Bag();
  Ros1Bag(const Ros1Bag&) = delete;
  Ros1Bag& operator=(const Ros1Bag&) = delete;

  /// The file's path (or the name given for bytes in memory).
  const std::string& path() const;
  /// Every connection of the bag, in the order of their ids.
  const std::vector<Ros1Connection>& connections() const;
  /// Every message, ordered by time (file order among equal times).
  const std::vector<Ros1Message>& messages() const;
  /// The serialized bytes of message i of messages(). Thread-safe.
  std::string message_data(std::size_t i) const;
  /// Non-empty when the bag has no index, stops short or a chunk cannot be read: where and why.
  const std::string& truncation() const;
  /// Whether rosbag_storage read the bag (rather than the scan).
  bool used_index() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Whether the first bytes of `path` are those of a ROS 1 bag ("#ROSBAG V").
bool looks_like_ros1_bag(const std::string& path);

}  // namespace unveil
