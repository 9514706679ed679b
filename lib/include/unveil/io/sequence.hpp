// Frame sequences recorded by other tools: a directory of PCD files (pcl_ros' bag_to_pcd names
// them <sec>.<nsec>.pcd) and a camera trajectory in the TUM format, plus the pose arithmetic they
// share with the ROS readers (interpolation between two stamped poses).
#pragma once
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

namespace unveil {

/// "Natural" order of file names: runs of digits compare by their value ("f2" < "f10"), the rest
/// byte by byte; ties (e.g. "f01" and "f1") fall back to the plain string order.
bool natural_less(const std::string& a, const std::string& b);

/// The stamp [s] a file name stands for: its stem (the name without ".pcd") when the whole stem is
/// a decimal time such as "1700000000.033333333" or "12.5"; nullopt otherwise.
std::optional<double> stamp_from_name(const std::string& file_name);

/// One PCD file of a sequence directory.
struct SequenceFrame {
  std::string path;             ///< full path of the PCD
  std::string name;             ///< file name (the frame's "source")
  std::optional<double> stamp;  ///< from the name, see stamp_from_name
};

/// The *.pcd files of `dir` (not recursive) in natural name order. Throws Error naming the
/// directory when it is missing or holds no PCD file.
std::vector<SequenceFrame> list_pcd_sequence(const std::string& dir);

/// One pose of a TUM trajectory: the camera in the world frame at `stamp` [s].
struct StampedPose {
  double stamp = 0.0;  ///< [s]
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< the camera in the world frame
};

/// Parses a TUM trajectory ("timestamp tx ty tz qx qy qz qw" per line; '#' comments and blank
/// lines skipped). Throws Error "FILE:LINE: ..." on a malformed line, a zero quaternion or stamps
/// that are not increasing.
std::vector<StampedPose> parse_tum(const std::string& text, const std::string& name);
/// Reads the file at `path` and parses it with parse_tum.
std::vector<StampedPose> read_tum(const std::string& path);
/// The TUM text of `poses` (stamps with 9 decimals, full double precision elsewhere).
std::string format_tum(const std::vector<StampedPose>& poses);

/// Linear in the translation, slerp in the rotation, between a (t = 0) and b (t = 1).
Eigen::Isometry3d interpolate_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double t);

/// The pose at `stamp` of a trajectory sorted by stamp: interpolated between its neighbours, exact
/// at a stored stamp; nullopt outside [first stamp, last stamp].
std::optional<Eigen::Isometry3d> pose_at_stamp(const std::vector<StampedPose>& poses, double stamp);

}  // namespace unveil
