// libFuzzer target: an MCAP file as `unveil replay/info/extract` read it. The reader indexes it
// (summary or scan), every message is fetched (viewed in place), and each is decoded as a PointCloud2 (and its cloud
// built, and its in-place view checked where replay would read it so), and as a TFMessage;
// uncompressed messages are also copied as replay copies them. Any outcome but a value or unveil::Error is a finding; so is a
// non-Error exception, and a cloud whose size disagrees with its width and height.
#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "unveil/core/error.hpp"
#include "unveil/io/mcap.hpp"
#include "unveil/io/ros_msgs.hpp"

namespace {

void fail(const char* what) {
  std::fprintf(stderr, "fuzz_mcap: %s\n", what);
  std::abort();
}

void decode_all(std::string_view bytes) {
  try {
    const unveil::PointCloud2 m = unveil::decode_pointcloud2(bytes, unveil::RosEncoding::cdr);
    const unveil::PcdCloud pc = unveil::pointcloud2_to_cloud(m);
    if (pc.cloud.size() != static_cast<std::size_t>(m.width) * m.height) fail("cloud size != width * height");
  } catch (const unveil::Error&) {
  }
  try {  // the in-place route of replay: the point data viewed, every 3rd point converted
    std::string_view points;
    const unveil::PointCloud2 m = unveil::decode_pointcloud2(bytes, unveil::RosEncoding::cdr, &points);
    const unveil::PcdCloud pc = unveil::pointcloud2_to_cloud(m, points, 3);
    if (pc.cloud.size() != (static_cast<std::size_t>(m.width) * m.height + 2) / 3) fail("every-3rd cloud size");
    // Where the layout allows it, the pipeline reads the records in place (classify_frame of
    // PackedPoints, checked against the converted cloud by the unit tests): every field of every
    // record must lie inside the point data.
    if (const auto packed = unveil::packed_points(m, points)) {
      const std::size_t last = std::max({packed->x, packed->y, packed->z, packed->rgb}) + 4;
      if (packed->count != static_cast<std::size_t>(m.width) * m.height) fail("packed record count != width * height");
      if (packed->count > 0 && (last > packed->stride || (packed->count - 1) * packed->stride + last > points.size()))
        fail("packed records reach past the point data");
      if (packed->count > 0 && packed->data != reinterpret_cast<const unsigned char*>(points.data()))
        fail("packed records do not start at the point data");
    }
  } catch (const unveil::Error&) {
  }
  try {
    unveil::decode_tf_message(bytes, unveil::RosEncoding::cdr);
  } catch (const unveil::Error&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const unveil::McapReader r(std::string(reinterpret_cast<const char*>(data), size), "fuzz.mcap");
    unveil::ReadBuffer buf;
    for (const auto& ref : r.messages()) {
      try {
        const std::string_view v = r.message_view(ref);
        const auto copy = r.message_copy(ref, buf);
        if (copy && *copy != v) fail("message_copy differs from message_view");
        const auto in_place = r.message_in_place(ref);  // replay's route for uncompressed messages
        if (in_place && (in_place->data() != v.data() || in_place->size() != v.size()))
          fail("message_in_place differs from message_view");
        if (in_place.has_value() != copy.has_value()) fail("message_in_place and message_copy disagree on where it lies");
        decode_all(v);
      } catch (const unveil::Error&) {
      }
    }
  } catch (const unveil::Error&) {
  } catch (const std::exception& e) {
    fail(e.what());
  }
  // The CDR decoders on the raw bytes as well: a message as a bag would hold it.
  decode_all(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
