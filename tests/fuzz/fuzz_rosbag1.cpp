// libFuzzer target: a ROS 1 bag as `unveil replay/info/extract` read it. The bytes are scanned in
// memory, then written to a file and opened as the commands open it (the scan, and rosbag_storage
// when the scan finds a complete index); every message is fetched from both and decoded as a
// PointCloud2 (and its cloud built) and as a TFMessage, in ROS 1 serialization. Any outcome but a
// value or unveil::Error is a finding; so is a non-Error exception, the two readings disagreeing,
// and a cloud whose size disagrees with its width and height.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "unveil/core/error.hpp"
#include "unveil/io/ros_msgs.hpp"
#include "unveil/io/rosbag1.hpp"

namespace {

void fail(const char* what) {
  std::fprintf(stderr, "fuzz_rosbag1: %s\n", what);
  std::abort();
}

void decode_all(const std::string& bytes) {
  try {
    const unveil::PointCloud2 m = unveil::decode_pointcloud2(bytes, unveil::RosEncoding::ros1);
    const unveil::PcdCloud pc = unveil::pointcloud2_to_cloud(m);
    if (pc.cloud.size() != static_cast<std::size_t>(m.width) * m.height) fail("cloud size != width * height");
  } catch (const unveil::Error&) {
  }
  try {
    unveil::decode_tf_message(bytes, unveil::RosEncoding::ros1);
  } catch (const unveil::Error&) {
  }
}

std::string data_or_error(const unveil::Ros1Bag& b, std::size_t i) {
  try {
    return b.message_data(i);
  } catch (const unveil::Error& e) {
    return std::string("error: ") + e.what();
  }
}

const std::string& temp_path() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir ? dir : "/tmp") + "/fuzz_rosbag1." + std::to_string(::getpid()) + ".bag";
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const unveil::Ros1Bag mem(bytes, "fuzz.bag");
    for (std::size_t i = 0; i < mem.messages().size(); ++i) {
      if (mem.messages()[i].connection >= mem.connections().size()) fail("a message names no connection");
      decode_all(data_or_error(mem, i));
    }
    {
      std::ofstream(temp_path(), std::ios::binary | std::ios::trunc) << bytes;
    }
    const unveil::Ros1Bag file(temp_path());
    if (file.messages().size() != mem.messages().size()) fail("the file and the bytes give different message counts");
    for (std::size_t i = 0; i < file.messages().size(); ++i)
      if (file.used_index() && data_or_error(file, i).size() != data_or_error(mem, i).size())
        fail("rosbag_storage and the scan give different message sizes");
  } catch (const unveil::Error&) {
  } catch (const std::exception& e) {
    fail(e.what());
  }
  decode_all(bytes);  // the decoders on the raw bytes as well: a message as a bag would hold it
  return 0;
}
