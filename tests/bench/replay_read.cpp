// The reading half of `unveil replay` on a large ROS 2 recording, for tests/bench/replay_read.sh:
//   replay_read write FRAME.pcd OUT.mcap N [zstd|lz4]   N copies of one cloud as PointCloud2
//       messages (the RealSense wrapper's layout: x y z rgb, 16 bytes a point), one a chunk;
//   replay_read floor FILE.mcap K                       the memory floor of reading it: the median
//       time [ms] of a plain read of every K-th point's 16 bytes of each message, from the map;
//   replay_read copy FILE.mcap                          the median time [ms] of McapReader::message_copy
//       of each message into one reused buffer (a copy of an uncompressed message, which replay
//       reads in place instead; a compressed one gives no copy, and -1 is printed).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "../mcap_writer.hpp"
#include "unveil/io/mcap.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/io/ros_msgs.hpp"

namespace {

int write(const char* pcd, const char* out, int n, const std::string& compression) {
  const unveil::PcdCloud pc = unveil::read_pcd(pcd);
  unveil::PointCloud2 m = unveil::cloud_to_pointcloud2(pc.cloud, true, false);
  m.frame_id = "camera_color_optical_frame";
  std::vector<test::McapOut> msgs;
  for (int k = 0; k < n; ++k) {
    m.stamp = {1700000000 + k / 15, static_cast<std::uint32_t>((k % 15) * 66666666)};  // 15 fps
    msgs.push_back({1, static_cast<std::uint64_t>(m.stamp.nanoseconds()), unveil::encode_pointcloud2_cdr(m)});
  }
  const std::vector<test::McapChannelSpec> ch = {{1, "/camera/camera/depth/color/points", "sensor_msgs/msg/PointCloud2"}};
  const std::string bytes = test::write_mcap(ch, msgs, {compression, true, true, 1});
  const std::string tmp = std::string(out) + ".tmp";
  std::ofstream(tmp, std::ios::binary) << bytes;
  if (std::rename(tmp.c_str(), out) != 0) return std::perror(out), 1;
  std::printf("%s: %d frames of %u x %u points, %zu bytes\n", out, n, m.width, m.height, bytes.size());
  return 0;
}

int floor(const char* path, int every) {
  const unveil::McapReader r(path);
  std::vector<double> ms;
  volatile float sink = 0.0f;
  for (const auto& ref : r.messages()) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string_view bytes = r.message_view(ref);
    float acc = 0.0f;
    for (std::size_t at = 0; at + 16 <= bytes.size(); at += 16 * static_cast<std::size_t>(every)) {
      float v[4];
      std::memcpy(v, bytes.data() + at, 16);
      acc += v[0] + v[1] + v[2] + v[3];
    }
    sink = sink + acc;
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  if (ms.empty()) return std::fprintf(stderr, "%s: no messages\n", path), 1;
  std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
  std::printf("%.3f\n", ms[ms.size() / 2]);
  return 0;
}

int copy(const char* path) {
  const unveil::McapReader r(path);
  unveil::ReadBuffer buf;
  std::vector<double> ms;
  for (const auto& ref : r.messages()) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!r.message_copy(ref, buf)) return std::printf("-1\n"), 0;
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  if (ms.empty()) return std::fprintf(stderr, "%s: no messages\n", path), 1;
  std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
  std::printf("%.3f\n", ms[ms.size() / 2]);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string verb = argc > 1 ? argv[1] : "";
  try {
    if (verb == "write" && (argc == 5 || argc == 6)) return write(argv[2], argv[3], std::atoi(argv[4]), argc == 6 ? argv[5] : "");
    if (verb == "floor" && argc == 4) return floor(argv[2], std::atoi(argv[3]));
    if (verb == "copy" && argc == 3) return copy(argv[2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay_read: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: replay_read write FRAME.pcd OUT.mcap N [zstd|lz4] | replay_read floor FILE.mcap K | "
                       "replay_read copy FILE.mcap\n");
  return 2;
}
