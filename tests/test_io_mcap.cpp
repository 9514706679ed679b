// The MCAP reader against the tests' writer (summary or scan, none/zstd/lz4 chunks, messages
// outside chunks), on files cut short and on lying sizes, and on the fixture written by the
// official MCAP writer (data/recordings/vine.mcap) against the PCD route of the same frames.
#include <catch2/catch.hpp>
#include <sys/resource.h>
#include <random>

#include "mcap_writer.hpp"
#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/bag.hpp"
#include "unveil/io/mcap.hpp"
#include "unveil/perception/stages.hpp"

using namespace unveil;

namespace {

std::vector<test::McapOut> some_messages(std::mt19937& rng, std::size_t n) {
  std::vector<test::McapOut> out;
  for (std::size_t i = 0; i < n; ++i) {
    test::McapOut m;
    m.channel = static_cast<std::uint16_t>(1 + i % 2);
    m.log_time = 1000 + 10 * i;
    m.data.resize(1 + rng() % 300);
    for (auto& ch : m.data) ch = static_cast<char>(rng() % 7);  // compressible
    out.push_back(m);
  }
  return out;
}

const std::vector<test::McapChannelSpec> kChannels = {{1, "/a", "sensor_msgs/msg/PointCloud2"}, {2, "/b", "tf2_msgs/msg/TFMessage"}};

std::string write_temp(const std::string& bytes) {
  const std::string path = test::temp_dir() + "/f.mcap";
  test::write_text(path, bytes);
  return path;
}

void check_messages(const McapReader& r, const std::vector<test::McapOut>& want, std::size_t count) {
  REQUIRE(r.messages().size() == count);
  for (std::size_t i = 0; i < count; ++i) {
    CHECK(r.messages()[i].log_time == want[i].log_time);
    CHECK(r.messages()[i].channel == want[i].channel);
    CHECK(r.message_data(r.messages()[i]) == want[i].data);
  }
  // The views, newest first (each chunk decompressed again as the cache moves between chunks).
  for (std::size_t i = count; i-- > 0;) CHECK(r.message_view(r.messages()[i]) == want[i].data);
}

}  // namespace

TEST_CASE("MCAP: summary and scan, every compression, read back what was written", "[io][mcap]") {
  std::mt19937 rng(3);
  const auto msgs = some_messages(rng, 7);
  for (const char* comp : {"", "zstd", "lz4"})
    for (bool summary : {true, false})
      for (bool chunked : {true, false}) {
        if (!chunked && std::string(comp) != "") continue;
        INFO("compression '" << comp << "' summary " << summary << " chunked " << chunked);
        const McapReader r(write_temp(test::write_mcap(kChannels, msgs, {comp, chunked, summary, 3})));
        CHECK(r.used_summary() == (summary && chunked));
        CHECK(r.truncation().empty());
        REQUIRE(r.channels().size() == 2);
        CHECK(r.channel(2)->topic == "/b");
        CHECK(r.channel(1)->schema_name == "sensor_msgs/msg/PointCloud2");
        check_messages(r, msgs, msgs.size());
      }
}

TEST_CASE("MCAP: message_in_place gives uncompressed messages where they lie in the file, not compressed ones", "[io][mcap]") {
  std::mt19937 rng(11);
  auto msgs = some_messages(rng, 4);
  msgs[1].data.assign(3u << 20, '\0');  // a large message: its pages are mapped at once
  for (std::size_t i = 0; i < msgs[1].data.size(); i += 4091) msgs[1].data[i] = static_cast<char>(1 + i % 199);
  for (bool chunked : {true, false}) {
    INFO("chunked " << chunked);
    const std::string bytes = test::write_mcap(kChannels, msgs, {"", chunked, true, 2});
    const McapReader file(write_temp(bytes));
    const McapReader memory(bytes, "memory.mcap");
    for (std::size_t i = 0; i < msgs.size(); ++i) {
      for (const McapReader* r : {&file, &memory}) {
        const auto v = r->message_in_place(r->messages()[i]);
        REQUIRE(v);
        CHECK(*v == msgs[i].data);
        CHECK(v->data() == r->message_view(r->messages()[i]).data());  // the file's (or reader's) own bytes
      }
    }
  }
  for (const char* comp : {"zstd", "lz4"}) {
    const McapReader r(write_temp(test::write_mcap(kChannels, msgs, {comp, true, true, 2})));
    for (const auto& ref : r.messages()) CHECK_FALSE(r.message_in_place(ref));
    CHECK(r.message_data(r.messages()[1]) == msgs[1].data);  // still read by decompressing
  }
}

TEST_CASE("MCAP: message_copy reads uncompressed messages into the caller's buffer, not compressed ones", "[io][mcap]") {
  std::mt19937 rng(9);
  auto msgs = some_messages(rng, 5);
  msgs[2].data.assign(3u << 20, '\0');  // a large message, across huge-page boundaries of the buffer
  for (std::size_t i = 0; i < msgs[2].data.size(); i += 4093) msgs[2].data[i] = static_cast<char>(1 + i % 200);
  for (bool chunked : {true, false}) {
    INFO("chunked " << chunked);
    const std::string bytes = test::write_mcap(kChannels, msgs, {"", chunked, true, 2});
    const McapReader file(write_temp(bytes));
    const McapReader memory(bytes, "memory.mcap");
    ReadBuffer buf;
    for (std::size_t i = 0; i < msgs.size(); ++i) {
      const auto v = file.message_copy(file.messages()[i], buf);
      REQUIRE(v);
      CHECK(*v == msgs[i].data);
      CHECK(reinterpret_cast<const unsigned char*>(v->data()) == buf.reserve(0));  // in the buffer
      CHECK(buf.capacity() >= msgs[2].data.size() * (i >= 2));  // grown once, then kept
      const auto m = memory.message_copy(memory.messages()[i], buf);
      REQUIRE(m);
      CHECK(*m == msgs[i].data);
      CHECK(m->data() == memory.message_view(memory.messages()[i]).data());  // the reader's own bytes
    }
  }
  const McapReader zstd(write_temp(test::write_mcap(kChannels, msgs, {"zstd", true, true, 2})));
  ReadBuffer buf;
  CHECK_FALSE(zstd.message_copy(zstd.messages()[0], buf));
  CHECK(buf.capacity() == 0);
  // A moved buffer keeps its memory; the one moved from has none.
  unsigned char* p = buf.reserve(5);
  ReadBuffer moved(std::move(buf));
  CHECK(moved.reserve(5) == p);
  CHECK(buf.capacity() == 0);
}

TEST_CASE("MCAP: a file cut anywhere gives the complete messages before the cut and says where", "[io][mcap]") {
  std::mt19937 rng(4);
  const auto msgs = some_messages(rng, 6);
  for (const char* comp : {"", "zstd"}) {
    const std::string full = test::write_mcap(kChannels, msgs, {comp, true, true, 1});
    const McapReader whole(write_temp(full));
    std::size_t previous = 0;
    for (std::size_t cut = 0; cut < full.size(); cut += 7) {
      try {
        const McapReader r(write_temp(full.substr(0, cut)));
        CHECK_FALSE(r.truncation().empty());
        CHECK(r.messages().size() >= previous);  // a longer prefix never gives fewer messages
        previous = r.messages().size();
        check_messages(r, msgs, r.messages().size());
      } catch (const Error&) {
        CHECK(cut < 8);  // only a file without even the magic is refused outright
      }
    }
    CHECK(previous == msgs.size());  // cut in the summary or footer: every message is there
  }
}

TEST_CASE("MCAP: lying sizes, unknown compression and random bytes give one-line errors", "[io][mcap]") {
  std::mt19937 rng(5);
  const auto msgs = some_messages(rng, 4);
  CHECK_THROWS_WITH(McapReader(write_temp("not an mcap file at all")), Catch::Contains("not an MCAP file"));
  CHECK_THROWS_AS(McapReader(test::temp_dir() + "/missing.mcap"), Error);
  // Unknown compression: the chunk is named, the rest is read.
  {
    const McapReader r(write_temp(test::write_mcap(kChannels, msgs, {"brotli", true, false, 2})));
    CHECK(r.truncation().find("'brotli' is not supported") != std::string::npos);
  }
  // A chunk whose stored uncompressed size lies (first chunk: its field right after two u64 times).
  for (const char* comp : {"zstd", "lz4", ""}) {
    std::string bytes = test::write_mcap(kChannels, msgs, {comp, true, false, 2});
    const std::size_t chunk = bytes.find(std::string("\x06", 1), 8 + 9 + 24);
    REQUIRE(chunk != std::string::npos);
    std::uint64_t lie = 12345;
    bytes.replace(chunk + 9 + 16, 8, reinterpret_cast<const char*>(&lie), 8);
    const McapReader r(write_temp(bytes));
    if (std::string(comp).empty()) continue;  // uncompressed: the size is not used
    CHECK_FALSE(r.truncation().empty());
    CHECK(r.messages().size() < msgs.size());
  }
  // Random bytes after the magic: an error or a reader that reports where it stopped; no crash.
  for (int k = 0; k < 200; ++k) {
    std::string bytes("\x89MCAP0\r\n", 8);
    bytes.resize(8 + rng() % 400);
    for (std::size_t i = 8; i < bytes.size(); ++i) bytes[i] = static_cast<char>(rng());
    try {
      const McapReader r(write_temp(bytes));
      for (const auto& m : r.messages()) {
        try {
          r.message_data(m);
        } catch (const Error&) {
        }
      }
    } catch (const Error&) {
    }
  }
}

TEST_CASE("MCAP: a chunk that claims 1.5 GiB costs what it holds, not what it claims", "[io][mcap]") {
  // The decompressed records grow with the stream's output; sized from the stored size first, a
  // 1 KB file would make the reader fill 1.5 GiB (a fuzzing finding). The peak resident size of
  // this test's process tells.
  const auto peak_kb = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<long>(u.ru_maxrss);
  };
  std::mt19937 rng(6);
  const auto msgs = some_messages(rng, 4);
  const long before = peak_kb();
  for (const char* comp : {"zstd", "lz4"})
    for (bool summary : {false, true}) {
      INFO(comp << " summary " << summary);
      std::string bytes = test::write_mcap(kChannels, msgs, {comp, true, summary, 2});
      const std::size_t chunk = bytes.find(std::string("\x06", 1), 8 + 9 + 24);
      REQUIRE(chunk != std::string::npos);
      const std::uint64_t lie = 1536ull << 20;
      bytes.replace(chunk + 9 + 16, 8, reinterpret_cast<const char*>(&lie), 8);
      std::size_t read = 0;  // messages read whole: not those of the lying chunk
      try {
        const McapReader r(write_temp(bytes));
        for (const auto& m : r.messages()) {
          try {
            r.message_view(m);
            ++read;
          } catch (const Error&) {
          }
        }
      } catch (const Error&) {
      }
      CHECK(read < msgs.size());
    }
  CHECK(peak_kb() - before < 256 * 1024);
}

TEST_CASE("MCAP fixture of the official writer: topics, tf, clouds equal to the PCD route", "[io][mcap]") {
  const RosBag bag(test::source_path("data/recordings/vine.mcap"));
  CHECK(bag.problems().empty());
  CHECK_THROWS_WITH(bag.cloud_topic(""), Catch::Contains("/camera/camera/depth/color/points") && Catch::Contains("/camera/labeled"));
  CHECK_THROWS_WITH(bag.cloud_topic("/nope"), Catch::Contains("/camera/labeled"));
  const auto msgs = bag.messages(bag.cloud_topic("/camera/camera/depth/color/points"));
  REQUIRE(msgs.size() == 3);
  const char* frames[] = {"frame_1_d045", "frame_2_d038", "frame_3_d032"};
  for (std::size_t k = 0; k < 3; ++k) {
    const PointCloud2 m = decode_pointcloud2(bag.data(msgs[k]), RosEncoding::cdr);
    CHECK(m.frame_id == "camera_color_optical_frame");
    CHECK(m.stamp.sec == 1700000000);
    CHECK(m.stamp.nsec == 100000000u + 200000000u * k);
    const PcdCloud pc = pointcloud2_to_cloud(m);
    CHECK_FALSE(pc.has_label);
    const Cloud want = undersample(read_pcd(test::source_path(std::string("data/vine/") + frames[k] + ".pcd")).cloud, 5);
    REQUIRE(pc.cloud.size() == want.size());
    for (std::size_t i = 0; i < want.size(); ++i) {
      CHECK(pc.cloud[i].x == want[i].x);
      CHECK(pc.cloud[i].z == want[i].z);
      CHECK(pc.cloud[i].rgba == want[i].rgba);
    }
  }
  const TfBuffer tf = bag.tf();
  CHECK_NOTHROW(tf.lookup("world", "camera_color_optical_frame", 1700000000300000000));
}
