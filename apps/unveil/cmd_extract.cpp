// unveil extract INPUT --topic T OUT_DIR: the clouds of one PointCloud2 topic of a ROS recording (ROS 2 or 1)
// as OUT_DIR/<sec>.<nsec>.pcd (binary_compressed; every field of the message as it is, names,
// types and counts; organized clouds stay organized) and, when tf gives the camera in the world frame, the camera
// trajectory as OUT_DIR/poses.tum, matched to the files by their stamps: `unveil replay OUT_DIR
// --poses OUT_DIR/poses.tum` then gives what `unveil replay INPUT` gives.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "registry.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/bag.hpp"
#include "unveil/io/sequence.hpp"

namespace fs = std::filesystem;

namespace unveil::app {
namespace {

struct Options {
  std::string input, out_dir, topic, world_frame = "world";
};

int run(const Options& o) {
  const RosBag bag(o.input);
  const std::string topic = bag.cloud_topic(o.topic);
  const auto messages = bag.messages(topic);
  const TfBuffer tf = bag.tf();
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (!fs::is_directory(o.out_dir)) throw Error(o.out_dir + ": cannot create the directory");
  std::vector<StampedPose> poses;
  std::size_t failed = 0, no_pose = 0;
  std::string pose_error;
  for (std::size_t i = 0; i < messages.size(); ++i) {
    try {
      std::string_view points;
      const PointCloud2 msg = decode_pointcloud2(bag.data_view(messages[i]), bag.encoding(), &points);
      char name[64];
      std::snprintf(name, sizeof name, "%lld.%09u.pcd", static_cast<long long>(msg.stamp.sec), msg.stamp.nsec);
      write_pointcloud2_pcd((fs::path(o.out_dir) / name).string(), msg, points, PcdFormat::binary_compressed);
      if (tf.empty()) continue;
      // The stamp exactly as replay reads it back from the file name.
      const double stamp = *stamp_from_name(name);
      try {
        poses.push_back({stamp, tf.lookup(o.world_frame, msg.frame_id, msg.stamp.nanoseconds())});
      } catch (const Error& e) {
        ++no_pose;
        if (pose_error.empty()) pose_error = e.what();
      }
    } catch (const Error& e) {
      ++failed;
      std::cerr << "unveil extract: " << topic << " message " << i << ": " << e.what() << " (skipped)" << std::endl;
    }
  }
  if (!poses.empty()) write_file_atomic((fs::path(o.out_dir) / "poses.tum").string(), format_tum(poses));
  if (no_pose > 0)
    std::cerr << "unveil extract: " << no_pose << " clouds without a camera pose in poses.tum: " << pose_error << std::endl;
  std::cerr << "unveil extract: " << messages.size() - failed << " clouds of " << topic << " to " << o.out_dir
            << (poses.empty() ? " (no camera poses: tf does not reach the world frame)" : ", with poses.tum") << std::endl;
  const std::string problems = bag.problems();
  if (!problems.empty()) std::cerr << "unveil extract: " << problems << std::endl;
  return failed > 0 || !problems.empty() ? 1 : 0;
}

const Registrar reg("extract",
                    "The clouds of one PointCloud2 topic of a ROS recording (.mcap, rosbag2 directory or ROS 1 .bag) as OUT_DIR/<sec>.<nsec>.pcd, and the camera "
                    "poses from tf as OUT_DIR/poses.tum",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("input", o->input, "the recording: FILE.mcap, a rosbag2 directory or FILE.bag (ROS 1)")->required();
                      sub.add_option("out_dir", o->out_dir, "the directory to write")->required();
                      sub.add_option("--topic", o->topic, "the PointCloud2 topic (needed when the recording holds several)");
                      sub.add_option("--world-frame", o->world_frame, "the tf frame of poses.tum (default world)");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
