// ROS 1 bags (io/rosbag1, through RosBag): the fixture data/recordings/vine.bag (python3-rosbag)
// against its ROS 2 twin vine.mcap, the PCD route and the ROS message headers' own
// deserialization; rosbag_storage against the scan; bags cut short anywhere, without their index,
// with lying sizes and random bytes; and `unveil replay/info/extract` on them.
#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <catch2/catch.hpp>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/bag.hpp"
#include "unveil/io/rosbag1.hpp"
#include "unveil/io/sequence.hpp"
#include "unveil/perception/stages.hpp"

using namespace unveil;
namespace fs = std::filesystem;

namespace {

const char* const kTopic = "/camera/depth/color/points";        // vine.bag (the ROS 1 wrapper's name)
const char* const kMcapTopic = "/camera/camera/depth/color/points";  // vine.mcap
const char* const kFrames[] = {"frame_1_d045", "frame_2_d038", "frame_3_d032"};

std::string bag_path() { return test::source_path("data/recordings/vine.bag"); }
std::string mcap_path() { return test::source_path("data/recordings/vine.mcap"); }

std::string write_temp(const std::string& bytes, const std::string& name = "f.bag") {
  const std::string path = test::temp_dir() + "/" + name;
  test::write_text(path, bytes);
  return path;
}

std::uint32_t le32(const std::string& b, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

/// The top-level records of a bag file, walked by their two lengths: (start, end, op).
struct TopRecord {
  std::size_t start, end;
  char op;
};
std::vector<TopRecord> top_records(const std::string& b) {
  std::vector<TopRecord> out;
  for (std::size_t pos = 13; pos < b.size();) {
    const std::size_t hlen = le32(b, pos), dlen = le32(b, pos + 4 + hlen);
    const std::size_t op = b.find(std::string("op=", 3), pos + 4);
    out.push_back({pos, pos + 8 + hlen + dlen, b[op + 3]});
    pos = out.back().end;
  }
  return out;
}

/// Where a header field's value starts (the first `name=` after `from`).
std::size_t field_at(const std::string& b, const std::string& name, std::size_t from = 0) {
  const std::size_t at = b.find(name + "=", from);
  REQUIRE(at != std::string::npos);
  return at + name.size() + 1;
}

void check_same_cloud(const Cloud& a, const Cloud& b) {
  REQUIRE(a.size() == b.size());
  CHECK(a.width == b.width);
  CHECK(a.height == b.height);
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].x == b[i].x);
    CHECK(a[i].y == b[i].y);
    CHECK(a[i].z == b[i].z);
    CHECK(a[i].rgba == b[i].rgba);
  }
}

template <typename Msg>
Msg ros_deserialize(std::string bytes) {
  Msg m;
  ros::serialization::IStream s(reinterpret_cast<std::uint8_t*>(&bytes[0]), static_cast<std::uint32_t>(bytes.size()));
  ros::serialization::deserialize(s, m);
  CHECK(s.getLength() == 0);  // every byte used
  return m;
}

// The camera of make_bag.py (and make_mcap.mjs) at frame k in closed form: world -> base_link and
// camera_link -> optical static, base_link -> camera_link sampled 50 ms either side of the stamp.
Eigen::Isometry3d fixture_camera(int k) {
  const auto iso = [](const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = t;
    return T;
  };
  const auto camera_link = [&](int s) {
    const double half = 0.05 * s / 2.0;
    return iso(Eigen::Quaterniond(std::cos(half), 0, std::sin(half), 0), Eigen::Vector3d(0.4 + 0.01 * s, -0.02 * s, 0.3));
  };
  const Eigen::Isometry3d T_wb = iso(Eigen::Quaterniond(std::cos(0.15), 0, 0, std::sin(0.15)), Eigen::Vector3d(0.1, 0.2, 0.8));
  const Eigen::Isometry3d T_co = iso(Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5), Eigen::Vector3d(0, 0.015, 0));
  return T_wb * interpolate_pose(camera_link(2 * k), camera_link(2 * k + 1), 0.5) * T_co;
}

std::string xyz_text(const Eigen::Vector3d& p) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", p.x(), p.y(), p.z());
  return buf;
}

/// `unveil replay A` and `unveil replay B` (shell text): both exit 0 with three frames, equal frame
/// by frame; the lines of A.
std::vector<nlohmann::json> same_replays(const std::string& a, const std::string& b) {
  const auto ra = test::run_unveil("replay " + a), rb = test::run_unveil("replay " + b);
  INFO(ra.err << rb.err);
  REQUIRE(ra.exit_code == 0);
  REQUIRE(rb.exit_code == 0);
  const auto la = test::json_lines(ra.out), lb = test::json_lines(rb.out);
  REQUIRE(la.size() == 3);
  REQUIRE(lb.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    test::check_replay_frame(la[k], lb[k]);
    CHECK(la[k].at("stamp").get<double>() == Approx(lb[k].at("stamp").get<double>()).epsilon(1e-15));
  }
  return la;
}

/// The bytes of every message of a bag, by (topic, time).
std::map<std::pair<std::string, std::uint64_t>, std::string> all_messages(const Ros1Bag& b) {
  std::map<std::pair<std::string, std::uint64_t>, std::string> out;
  for (std::size_t i = 0; i < b.messages().size(); ++i)
    out[{b.connections()[b.messages()[i].connection].topic, b.messages()[i].time_ns}] = b.message_data(i);
  return out;
}

}  // namespace

TEST_CASE("ROS 1 bag: rosbag_storage and the scan read the fixture alike", "[io][rosbag1]") {
  const Ros1Bag file(bag_path());
  const Ros1Bag mem(test::read_file(bag_path()), "vine.bag");
  CHECK(file.used_index());
  CHECK_FALSE(mem.used_index());
  CHECK(file.truncation().empty());
  CHECK(mem.truncation().empty());
  REQUIRE(file.messages().size() == 11);
  REQUIRE(mem.messages().size() == 11);
  REQUIRE(file.connections().size() == 4);
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(file.connections()[i].topic == mem.connections()[i].topic);
    CHECK(file.connections()[i].type == mem.connections()[i].type);
    CHECK(file.connections()[i].md5sum == mem.connections()[i].md5sum);
  }
  for (std::size_t i = 0; i < 11; ++i) {
    CHECK(file.messages()[i].time_ns == mem.messages()[i].time_ns);
    CHECK(file.messages()[i].connection == mem.messages()[i].connection);
    CHECK(file.message_data(i) == mem.message_data(i));
    if (i > 0) CHECK(file.messages()[i - 1].time_ns <= file.messages()[i].time_ns);
  }
  // The md5sums the ROS headers carry.
  for (const auto& c : file.connections()) {
    if (c.type == "sensor_msgs/PointCloud2") CHECK(c.md5sum == ros::message_traits::md5sum<sensor_msgs::PointCloud2>());
    if (c.type == "tf2_msgs/TFMessage") CHECK(c.md5sum == ros::message_traits::md5sum<tf2_msgs::TFMessage>());
  }
}

TEST_CASE("ROS 1 bag: decode_pointcloud2/decode_tf_message agree with the ROS headers' deserialization",
          "[io][rosbag1]") {
  const RosBag bag(bag_path());
  CHECK(bag.encoding() == RosEncoding::ros1);
  std::size_t clouds = 0, tfs = 0;
  for (const auto& t : bag.topics())
    for (const auto& m : bag.messages(t.name)) {
      if (t.type == "sensor_msgs/PointCloud2") {
        const auto ros = ros_deserialize<sensor_msgs::PointCloud2>(bag.data(m));
        const PointCloud2 ours = bag.pointcloud2(m);
        CHECK(ours.stamp.sec == ros.header.stamp.sec);
        CHECK(ours.stamp.nsec == ros.header.stamp.nsec);
        CHECK(ours.frame_id == ros.header.frame_id);
        CHECK(ours.height == ros.height);
        CHECK(ours.width == ros.width);
        REQUIRE(ours.fields.size() == ros.fields.size());
        for (std::size_t f = 0; f < ours.fields.size(); ++f) {
          CHECK(ours.fields[f].name == ros.fields[f].name);
          CHECK(ours.fields[f].offset == ros.fields[f].offset);
          CHECK(ours.fields[f].datatype == ros.fields[f].datatype);
          CHECK(ours.fields[f].count == ros.fields[f].count);
        }
        CHECK(ours.is_bigendian == static_cast<bool>(ros.is_bigendian));
        CHECK(ours.point_step == ros.point_step);
        CHECK(ours.row_step == ros.row_step);
        CHECK(ours.data == std::string(ros.data.begin(), ros.data.end()));
        CHECK(ours.is_dense == static_cast<bool>(ros.is_dense));
        ++clouds;
      } else {
        const auto ros = ros_deserialize<tf2_msgs::TFMessage>(bag.data(m));
        const auto ours = decode_tf_message(bag.data(m), RosEncoding::ros1);
        REQUIRE(ours.size() == ros.transforms.size());
        for (std::size_t k = 0; k < ours.size(); ++k) {
          const auto& r = ros.transforms[k];
          CHECK(ours[k].parent == r.header.frame_id);
          CHECK(ours[k].child == r.child_frame_id);
          CHECK(ours[k].stamp.nanoseconds() == static_cast<std::int64_t>(r.header.stamp.toNSec()));
          const Eigen::Quaterniond q(r.transform.rotation.w, r.transform.rotation.x, r.transform.rotation.y,
                                     r.transform.rotation.z);
          CHECK(ours[k].T.linear().isApprox(q.normalized().toRotationMatrix(), 1e-15));
          CHECK(ours[k].T.translation().x() == r.transform.translation.x);
          CHECK(ours[k].T.translation().z() == r.transform.translation.z);
        }
        ++tfs;
      }
    }
  CHECK(clouds == 4);
  CHECK(tfs == 7);
}

TEST_CASE("ROS 1 bag fixture: the clouds and tf of vine.mcap, and the PCD route", "[io][rosbag1]") {
  const RosBag bag(bag_path()), mcap(mcap_path());
  CHECK(bag.problems().empty());
  CHECK_THROWS_WITH(bag.cloud_topic(""), Catch::Contains(kTopic) && Catch::Contains("/camera/labeled"));
  CHECK_THROWS_WITH(bag.cloud_topic("/nope"), Catch::Contains(kTopic) && Catch::Contains("/camera/labeled"));
  const auto a = bag.messages(bag.cloud_topic(kTopic)), b = mcap.messages(kMcapTopic);
  REQUIRE(a.size() == 3);
  REQUIRE(b.size() == 3);
  const TfBuffer tf_a = bag.tf(), tf_b = mcap.tf();
  for (std::size_t k = 0; k < 3; ++k) {
    const PointCloud2 ma = bag.pointcloud2(a[k]), mb = mcap.pointcloud2(b[k]);
    CHECK(ma.stamp.nanoseconds() == mb.stamp.nanoseconds());
    CHECK(ma.frame_id == mb.frame_id);
    const PcdCloud pa = pointcloud2_to_cloud(ma);
    check_same_cloud(pa.cloud, pointcloud2_to_cloud(mb).cloud);
    check_same_cloud(pa.cloud, undersample(read_pcd(test::source_path(std::string("data/vine/") + kFrames[k] + ".pcd")).cloud, 5));
    const Eigen::Isometry3d Ta = tf_a.lookup("world", ma.frame_id, ma.stamp.nanoseconds());
    CHECK(Ta.matrix().isApprox(tf_b.lookup("world", mb.frame_id, mb.stamp.nanoseconds()).matrix(), 1e-15));
    CHECK(Ta.matrix().isApprox(fixture_camera(static_cast<int>(k)).matrix(), 1e-12));
  }
  const auto la = bag.messages("/camera/labeled"), lb = mcap.messages("/camera/labeled");
  REQUIRE(la.size() == 1);
  const PcdCloud pa = pointcloud2_to_cloud(bag.pointcloud2(la[0])), pb = pointcloud2_to_cloud(mcap.pointcloud2(lb[0]));
  CHECK(pa.has_label);
  check_same_cloud(pa.cloud, pb.cloud);
  for (std::size_t i = 0; i < pa.cloud.size(); ++i) CHECK(pa.cloud[i].label == pb.cloud[i].label);
}

TEST_CASE("ROS 1 bag: a file cut anywhere gives the complete messages before the cut and says where", "[io][rosbag1]") {
  const std::string full = test::read_file(bag_path());
  const auto want = all_messages(Ros1Bag(full, "full"));
  // Each chunk's span in the file, and how many messages the bag holds up to its end.
  std::vector<std::array<std::size_t, 3>> chunks;
  for (const auto& rec : top_records(full))
    if (rec.op == 0x05) chunks.push_back({rec.start, rec.end, Ros1Bag(full.substr(0, rec.end), "c").messages().size()});
  REQUIRE(chunks.size() == 4);
  std::size_t previous = 0, cuts = 0;
  for (std::size_t cut = 0; cut < full.size(); cut += 1 + full.size() / 150, ++cuts) {
    const std::string path = write_temp(full.substr(0, cut));
    if (cut < 13) {
      CHECK_THROWS_AS(Ros1Bag(path), Error);  // not even the version line: not a bag
      continue;
    }
    const RosBag bag(path);  // as the commands open it
    const Ros1Bag r(path);
    CHECK_FALSE(r.used_index());
    CHECK(bag.problems() == r.truncation());
    CHECK(r.truncation().find(path) == 0);
    CHECK(r.truncation().find('\n') == std::string::npos);
    CHECK(r.truncation().find("ends at byte") != std::string::npos);
    // Every message of a chunk wholly before the cut is there; at most one more chunk's are.
    std::size_t lo = 0, hi = 0;
    for (const auto& [start, end, n] : chunks) {
      if (end <= cut) lo = n;
      if (start < cut) hi = n;
    }
    const auto got = all_messages(r);
    CHECK(got.size() >= lo);
    CHECK(got.size() <= hi);
    CHECK(got.size() >= previous);  // a longer prefix never gives fewer messages
    previous = got.size();
    for (const auto& [key, bytes] : got) {
      REQUIRE(want.count(key) == 1);
      CHECK(want.at(key) == bytes);
    }
  }
  CHECK(cuts > 100);
  CHECK(previous == want.size());  // cut in the index: every message is there
}

TEST_CASE("ROS 1 bag: a crashed recorder's bag (no index, the last chunk still open)", "[io][rosbag1]") {
  std::string b = test::read_file(bag_path());
  const auto records = top_records(b);
  const std::size_t index_pos = field_at(b, "index_pos");
  std::uint64_t end = 0;
  std::memcpy(&end, b.data() + index_pos, 8);
  std::memset(&b[index_pos], 0, 8);  // the recorder writes the index position when it closes the bag
  std::size_t last = 0;
  for (const auto& r : records)
    if (r.op == 0x05) last = r.start;
  // The chunk being written: its header says 0 bytes (compressed and not), its lz4 stream follows.
  std::memset(&b[field_at(b, "size", last)], 0, 4);
  const std::size_t hlen = le32(b, last);
  std::memset(&b[last + 4 + hlen], 0, 4);
  const std::string crashed = b.substr(0, static_cast<std::size_t>(end));
  const Ros1Bag whole(test::read_file(bag_path()), "whole");
  {
    const Ros1Bag r(write_temp(crashed));
    CHECK_FALSE(r.used_index());
    CHECK(r.truncation().find("being written") != std::string::npos);
    CHECK(r.messages().size() == whole.messages().size());  // the open chunk's stream is whole
    for (std::size_t i = 0; i < r.messages().size(); ++i) CHECK(r.message_data(i) == whole.message_data(i));
  }
  {  // cut inside the open chunk: the messages of the closed chunks, and no more than all
    const Ros1Bag r(write_temp(crashed.substr(0, last + (crashed.size() - last) / 2)));
    const std::size_t closed = Ros1Bag(test::read_file(bag_path()).substr(0, last), "closed").messages().size();
    CHECK(r.messages().size() >= closed);
    CHECK(r.messages().size() < whole.messages().size());
    CHECK_FALSE(r.truncation().empty());
  }
}

TEST_CASE("ROS 1 bag: lying sizes, unknown compression and random bytes give one-line errors", "[io][rosbag1]") {
  const std::string full = test::read_file(bag_path());
  CHECK_THROWS_WITH(Ros1Bag(write_temp("not a bag at all, not at all")), Catch::Contains("not a ROS 1 bag"));
  CHECK_THROWS_WITH(Ros1Bag(write_temp("#ROSBAG V1.2\nxxxxxxxxxxxxxxxx")), Catch::Contains("other than 2.0"));
  CHECK_THROWS_AS(Ros1Bag(test::temp_dir() + "/missing.bag"), Error);
  const std::size_t first_chunk = field_at(full, "compression");
  {  // unknown compression: named, the chunks before are kept
    std::string b = full;
    b.replace(first_chunk, 3, "zst");
    const Ros1Bag r(write_temp(b));
    CHECK(r.truncation().find("'zst' is not supported") != std::string::npos);
    CHECK_FALSE(r.used_index());
  }
  {  // a chunk whose uncompressed size lies: where it stops, never rosbag_storage
    std::string b = full;
    const std::size_t at = field_at(full, "size", first_chunk - 20);
    const std::uint32_t lie = 0xfffffff0u;
    std::memcpy(&b[at], &lie, 4);
    const Ros1Bag r(write_temp(b));
    CHECK_FALSE(r.truncation().empty());
    CHECK_FALSE(r.used_index());
  }
  {  // an index entry pointing inside a chunk's message: the index is not trusted, the scan reads
    std::string b = full;
    const std::size_t idx = b.find(std::string("op=\x04", 4));
    REQUIRE(idx != std::string::npos);
    const std::size_t entry = b.find(std::string("count=", 6), idx);
    const std::size_t data = entry + 6 + 4 + 4;  // count value, then the data length
    std::uint32_t off = le32(b, data + 8) + 3;
    std::memcpy(&b[data + 8], &off, 4);
    const Ros1Bag r(write_temp(b));
    CHECK_FALSE(r.used_index());
    CHECK(r.messages().size() == 11);
  }
  std::mt19937 rng(11);
  for (int k = 0; k < 300; ++k) {  // random bytes after the version line, and random cuts of random edits
    std::string b;
    if (k % 2 == 0) {
      b = "#ROSBAG V2.0\n";
      b.resize(13 + rng() % 600);
      for (std::size_t i = 13; i < b.size(); ++i) b[i] = static_cast<char>(rng());
    } else {
      b = full.substr(0, 4200 + rng() % 60000);
      for (int e = 0; e < 4; ++e) b[4109 + rng() % (b.size() - 4109)] = static_cast<char>(rng());
    }
    try {
      const Ros1Bag r(write_temp(b));
      CHECK(r.truncation().find('\n') == std::string::npos);
      for (std::size_t i = 0; i < r.messages().size(); ++i) {
        try {
          r.message_data(i);
        } catch (const Error&) {
        }
      }
    } catch (const Error& e) {
      CHECK(std::string(e.what()).find('\n') == std::string::npos);
    }
  }
}

TEST_CASE("replay FILE.bag: every frame equals replay FILE.mcap and the shell pipeline on its PCD", "[replay][rosbag1]") {
  const Eigen::Vector3d roi_world(0.5, 0.2, 1.0);
  const std::string args = " --every 1 --jobs 2 --roi-world " + xyz_text(roi_world);
  const auto la = same_replays("'" + bag_path() + "' --topic " + kTopic + args, "'" + mcap_path() + "' --topic " + kMcapTopic + args);
  const std::string dir = test::temp_dir();
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(la[k].at("source") == kTopic);
    CHECK(la[k].at("n").get<long>() > 0);
    // The PCD route: the same undersampled frame, the ROI through the closed-form camera.
    const std::string pcd = dir + "/" + kFrames[k] + ".pcd";
    write_pcd(pcd, undersample(read_pcd(test::source_path(std::string("data/vine/") + kFrames[k] + ".pcd")).cloud, 5), true, false);
    const Eigen::Vector3d p = fixture_camera(static_cast<int>(k)).inverse() * roi_world;
    const auto r = test::run_shell("\"$UNVEIL\" undersample --every 1 '" + pcd + "' | \"$UNVEIL\" segment 2>/dev/null | \"$UNVEIL\" velocity --roi " + xyz_text(p));
    REQUIRE(r.exit_code == 0);
    test::check_replay_frame(la[k], test::json_lines(r.out).at(0));
  }
  // The labeled topic.
  const auto lab = test::run_unveil("replay '" + bag_path() + "' --topic /camera/labeled --roi 0,0,0.5");
  const auto labm = test::run_unveil("replay '" + mcap_path() + "' --topic /camera/labeled --roi 0,0,0.5");
  REQUIRE(lab.exit_code == 0);
  test::check_replay_frame(test::json_lines(lab.out).at(0), test::json_lines(labm.out).at(0));
}

TEST_CASE("extract FILE.bag then replay OUT --poses gives the same lines; info counts", "[replay][rosbag1]") {
  const std::string out = test::temp_dir() + "/x";
  const auto e = test::run_unveil("extract '" + bag_path() + "' --topic " + kTopic + " '" + out + "'");
  INFO(e.err);
  REQUIRE(e.exit_code == 0);
  REQUIRE(fs::exists(out + "/1700000000.300000000.pcd"));
  REQUIRE(fs::exists(out + "/poses.tum"));
  const std::string args = " --every 2 --roi-world 0.5,0.2,1.0";
  same_replays("'" + out + "' --poses '" + out + "/poses.tum'" + args, "'" + bag_path() + "' --topic " + kTopic + args);
  // The same files as extracting vine.mcap.
  const std::string out2 = test::temp_dir() + "/m";
  REQUIRE(test::run_unveil("extract '" + mcap_path() + "' --topic " + kMcapTopic + " '" + out2 + "'").exit_code == 0);
  // (The two writers' sin and cos may differ in the last bit.)
  const auto pa = read_tum(out + "/poses.tum"), pb = read_tum(out2 + "/poses.tum");
  REQUIRE(pa.size() == 3);
  REQUIRE(pb.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(pa[k].stamp == pb[k].stamp);
    CHECK(pa[k].T.matrix().isApprox(pb[k].T.matrix(), 1e-14));
  }
  for (const char* f : {"1700000000.100000000.pcd", "1700000000.300000000.pcd", "1700000000.500000000.pcd"})
    check_same_cloud(read_pcd(out + "/" + f).cloud, read_pcd(out2 + "/" + f).cloud);
  const auto info = test::run_unveil("info '" + bag_path() + "'");
  REQUIRE(info.exit_code == 0);
  const auto j = nlohmann::json::parse(info.out);
  const auto jm = nlohmann::json::parse(test::run_unveil("info '" + mcap_path() + "'").out);
  CHECK(j.at("messages") == 11);
  CHECK(j.at("start") == jm.at("start"));
  CHECK(j.at("end") == jm.at("end"));
  std::map<std::string, int> counts;
  for (const auto& t : j.at("topics")) {
    counts[t.at("name").get<std::string>()] = t.at("count").get<int>();
    if (t.at("name") == kTopic) CHECK(t.at("type") == "sensor_msgs/PointCloud2");
    if (t.at("name") == "/tf") CHECK(t.at("type") == "tf2_msgs/TFMessage");
  }
  CHECK(counts == std::map<std::string, int>{{kTopic, 3}, {"/camera/labeled", 1}, {"/tf", 6}, {"/tf_static", 1}});
}

TEST_CASE("replay/info/extract FILE.bag: missing topic, cut-short and random files", "[replay][rosbag1]") {
  const auto none = test::run_unveil("replay '" + bag_path() + "' --roi 0,0,0.5");
  CHECK(none.exit_code == 1);
  CHECK(none.err.find(kTopic) != std::string::npos);
  CHECK(none.err.find("/camera/labeled") != std::string::npos);
  const auto wrong = test::run_unveil("replay '" + bag_path() + "' --topic /tf --roi 0,0,0.5");
  CHECK(wrong.exit_code == 1);
  CHECK(wrong.err.find(kTopic) != std::string::npos);
  CHECK(wrong.err.find('\n') == wrong.err.size() - 1);
  const auto ext = test::run_unveil("extract '" + bag_path() + "' '" + test::temp_dir() + "/e'");
  CHECK(ext.exit_code == 1);
  CHECK(ext.err.find("/camera/labeled") != std::string::npos);
  // Cut at a few places: the complete clouds before, one line naming the file, exit 1.
  const std::string bytes = test::read_file(bag_path());
  const auto full = test::json_lines(test::run_unveil("replay '" + bag_path() + "' --topic " + kTopic + " --roi 0,0,0.5").out);
  REQUIRE(full.size() == 3);
  for (const double f : {0.3, 0.6, 0.75, 0.9, 0.999}) {
    const std::string cut = write_temp(bytes.substr(0, static_cast<std::size_t>(static_cast<double>(bytes.size()) * f)), "cut.bag");
    const auto r = test::run_unveil("replay '" + cut + "' --topic " + kTopic + " --roi 0,0,0.5");
    INFO(f << ": " << r.err);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find(cut) != std::string::npos);
    CHECK(r.err.find('\n') == r.err.size() - 1);
    const auto lines = test::json_lines(r.out);
    for (std::size_t k = 0; k < lines.size(); ++k) test::check_replay_frame(lines[k], full[k]);
    if (f > 0.9) CHECK(lines.size() == 3);
    const auto info = test::run_unveil("info '" + cut + "'");
    CHECK(info.exit_code == 1);
    CHECK(info.err.find(cut) != std::string::npos);
  }
  std::mt19937 rng(3);
  std::string junk(5000, '\0');
  for (auto& c : junk) c = static_cast<char>(rng());
  const std::string rnd = write_temp(junk, "random.bag");
  for (const std::string& cmd : {"info '" + rnd + "'", "replay '" + rnd + "' --roi 0,0,0.5"}) {
    const auto r = test::run_unveil(cmd);
    CHECK(r.exit_code == 1);
    CHECK(r.err.find("not a ROS 1 bag") != std::string::npos);
    CHECK(r.err.find('\n') == r.err.size() - 1);
  }
}

TEST_CASE("replay FILE.bag written by rosbag_storage's writer, one PointCloud2 topic: --topic may be omitted",
          "[replay][rosbag1]") {
  // vine.mcap's clouds and tf, through the ROS message types, into a bag of the C++ writer.
  const RosBag mcap(mcap_path());
  const std::string path = test::temp_dir() + "/cpp.bag";
  {
    rosbag::Bag out(path, rosbag::bagmode::Write);
    out.setCompression(rosbag::compression::BZ2);
    for (const char* topic : {"/tf_static", "/tf", kMcapTopic})
      for (const auto& m : mcap.messages(topic)) {
        if (topic == kMcapTopic) {
          const PointCloud2 c = mcap.pointcloud2(m);
          sensor_msgs::PointCloud2 r;
          r.header.stamp = ros::Time(static_cast<std::uint32_t>(c.stamp.sec), c.stamp.nsec);
          r.header.frame_id = c.frame_id;
          r.height = c.height;
          r.width = c.width;
          for (const auto& f : c.fields) {
            sensor_msgs::PointField pf;
            pf.name = f.name;
            pf.offset = f.offset;
            pf.datatype = f.datatype;
            pf.count = f.count;
            r.fields.push_back(pf);
          }
          r.point_step = c.point_step;
          r.row_step = c.row_step;
          r.data.assign(c.data.begin(), c.data.end());
          out.write("/points", r.header.stamp, r);
          continue;
        }
        tf2_msgs::TFMessage tf;
        for (const auto& t : decode_tf_message(mcap.data(m), RosEncoding::cdr)) {
          geometry_msgs::TransformStamped g;
          g.header.stamp = ros::Time(static_cast<std::uint32_t>(t.stamp.sec), t.stamp.nsec);
          g.header.frame_id = t.parent;
          g.child_frame_id = t.child;
          const Eigen::Quaterniond q(t.T.linear());
          g.transform.rotation.x = q.x();
          g.transform.rotation.y = q.y();
          g.transform.rotation.z = q.z();
          g.transform.rotation.w = q.w();
          g.transform.translation.x = t.T.translation().x();
          g.transform.translation.y = t.T.translation().y();
          g.transform.translation.z = t.T.translation().z();
          tf.transforms.push_back(g);
        }
        out.write(topic, tf.transforms.at(0).header.stamp, tf);
      }
  }
  CHECK(Ros1Bag(path).used_index());
  const std::string args = " --every 1 --roi-world 0.5,0.2,1.0";
  for (const auto& line : same_replays("'" + path + "'" + args, "'" + mcap_path() + "' --topic " + kMcapTopic + args))
    CHECK(line.at("source") == "/points");
}

TEST_CASE("ROS 1 bag: the fuzz seeds of python3-rosbag, every chunk compression, whole and cut", "[io][rosbag1]") {
  std::size_t whole = 0, cut = 0;
  for (const auto& e : fs::directory_iterator(test::source_path("tests/fuzz/corpus/fuzz_rosbag1"))) {
    const std::string name = e.path().filename().string();
    INFO(name);
    if (name == "header_only.bag") {
      const Ros1Bag r(e.path().string());
      CHECK(r.messages().empty());
      CHECK_FALSE(r.truncation().empty());
      continue;
    }
    const Ros1Bag file(e.path().string()), mem(test::read_file(e.path().string()), name);
    REQUIRE(file.messages().size() == mem.messages().size());
    for (std::size_t i = 0; i < file.messages().size(); ++i) CHECK(file.message_data(i) == mem.message_data(i));
    const bool killed = name.find("_killed") != std::string::npos;
    if (name.find("_cut_") == std::string::npos && name.find("_no_index") == std::string::npos && !killed) {
      ++whole;
      CHECK(file.used_index());
      CHECK(file.truncation().empty());
      REQUIRE(file.messages().size() == 3);  // /tf, /points, /tf
      const PointCloud2 c = decode_pointcloud2(file.message_data(1), RosEncoding::ros1);
      CHECK(c.width == 3);
      CHECK(c.data == std::string("\x00\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x0c\x0d\x0e\x0f"
                                  "\x10\x11\x12\x13\x14\x15\x16\x17\x18\x19\x1a\x1b\x1c\x1d\x1e\x1f"
                                  "\x20\x21\x22\x23\x24\x25\x26\x27\x28\x29\x2a\x2b\x2c\x2d\x2e\x2f", 48));
      CHECK(decode_tf_message(file.message_data(0), RosEncoding::ros1).at(0).T.translation() == Eigen::Vector3d(1, 2, 3));
    } else {
      ++cut;
      CHECK_FALSE(file.used_index());
      CHECK_FALSE(file.truncation().empty());
      if (name.find("_no_index") != std::string::npos || killed) CHECK(file.messages().size() == 3);  // every chunk is whole
      if (killed) CHECK(file.truncation().find("no index") != std::string::npos);
    }
  }
  CHECK(whole == 6);  // none, lz4, bz2; one chunk and many
  CHECK(cut == 16);  // cut mid, no index (each of the six), killed (lz4, bz2)
}
