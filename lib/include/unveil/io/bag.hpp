// ROS recordings (a ROS 2 .mcap file or rosbag2 directory holding metadata.yaml and its .mcap
// files, or a ROS 1 .bag file) as unveil uses them: the topics, the PointCloud2 messages of one
// topic, and the tf tree of /tf and /tf_static to find the camera in the world frame at a cloud's
// stamp. One interface for both kinds: the commands need no per-kind code.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "unveil/io/mcap.hpp"
#include "unveil/io/ros_msgs.hpp"
#include "unveil/io/rosbag1.hpp"

namespace unveil {

/// One topic of a recording, over all its files.
struct BagTopic {
  /// The topic name and its message type (the channel's schema name).
  ///@{
  std::string name, type;
  ///@}
  std::size_t count = 0;  ///< messages on the topic
  /// Log times [ns] of the first and last message.
  ///@{
  std::uint64_t first_ns = 0, last_ns = 0;
  ///@}
};

/// The transforms of /tf and /tf_static: a tree, each child frame with its parent.
class TfBuffer {
 public:
  /// Adds one transform of `t.child` (a new parent drops the child's earlier samples; a sample at
  /// the same stamp is replaced).
  void add(const TransformStamped& t, bool is_static);
  /// T_target_source at `stamp_ns` [ns]: chained through the common ancestor, each dynamic link
  /// interpolated between its two neighbouring samples. Throws Error naming both frames when no
  /// chain connects them, or the link and the span when the stamp is outside a link's samples.
  Eigen::Isometry3d lookup(const std::string& target, const std::string& source, std::int64_t stamp_ns) const;
  /// Whether no transform was added.
  bool empty() const { return links_.empty(); }

 private:
  struct Link {
    std::string parent;
    bool is_static = false;
    std::vector<std::pair<std::int64_t, Eigen::Isometry3d>> samples;  ///< by stamp [ns]
  };
  Eigen::Isometry3d link_at(const std::string& child, const Link& l, std::int64_t stamp_ns) const;
  std::map<std::string, Link> links_;  ///< by child frame
};

/// A ROS recording: one .mcap file, a rosbag2 directory of them, or a ROS 1 .bag file.
class RosBag {
 public:
  /// Whether `input` is a file ending in .mcap or .bag, or a directory holding metadata.yaml.
  static bool is_bag(const std::string& input);
  /// Opens and indexes the recording; throws Error with a one-line message.
  explicit RosBag(const std::string& input);

  /// One message of the recording.
  struct Message {
    std::size_t file = 0;   ///< index of its .mcap file in the recording (0 for a ROS 1 bag)
    std::size_t index = 0;  ///< index into that file's messages
  };
  /// The path the recording was opened from.
  const std::string& input() const { return input_; }
  /// Every topic of the recording, by name, with its message count and time span.
  std::vector<BagTopic> topics() const;
  /// The topic to read clouds from: `requested`, or the only PointCloud2 topic when empty. Throws
  /// Error listing the PointCloud2 topics present otherwise.
  std::string cloud_topic(const std::string& requested) const;
  /// The messages of `topic`, in log-time order (over all files).
  std::vector<Message> messages(const std::string& topic) const;
  /// The serialized bytes of one message (CDR for ROS 2, ROS 1 serialization for a .bag).
  std::string data(const Message& m) const;
  /// The serialization of the recording's messages.
  RosEncoding encoding() const { return ros1_ ? RosEncoding::ros1 : RosEncoding::cdr; }
  /// One message decoded as a PointCloud2 (Error when it is not one).
  PointCloud2 pointcloud2(const Message& m) const { return decode_pointcloud2(data(m), encoding()); }
  /// The same without a copy where the recording allows it (an MCAP file: McapReader::message_view,
  /// valid until this thread reads another chunk of a compressed file); a ROS 1 bag's bytes are
  /// copied into this thread's buffer, valid until its next call.
  std::string_view data_view(const Message& m) const;
  /// The bytes of one message kept where the caller owns them: read into `buf` (an MCAP message
  /// outside a chunk or in an uncompressed one: McapReader::message_copy), valid while `buf` and
  /// the bag live. Empty for a message in a compressed chunk and for a ROS 1 bag (data_view()).
  std::optional<std::string_view> data_copy(const Message& m, ReadBuffer& buf) const;
  /// The bytes of one message where they lie in the recording's file (an MCAP message outside a
  /// chunk or in an uncompressed one: McapReader::message_in_place), valid while the bag lives.
  /// Empty for a message in a compressed chunk and for a ROS 1 bag (data_view()).
  std::optional<std::string_view> data_in_place(const Message& m) const;
  /// /tf and /tf_static of the whole recording.
  TfBuffer tf() const;
  /// Where a file of the recording stops short or could not be read (one line each); empty if none.
  std::string problems() const;

 private:
  std::string input_;
  std::vector<std::unique_ptr<McapReader>> files_;  ///< a ROS 2 recording
  std::unique_ptr<Ros1Bag> ros1_;                    ///< or a ROS 1 bag
};

}  // namespace unveil
