// `unveil replay` on recordings of other tools, against the shell pipeline on the same clouds:
// `unveil undersample --every K | unveil segment | unveil velocity --roi P` (no segment when the
// cloud has a label), with P the ROI in the frame's camera frame.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "mcap_writer.hpp"
#include "support.hpp"
#include "unveil/io/ros_msgs.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/io/sequence.hpp"
#include "unveil/perception/stages.hpp"

using namespace unveil;
namespace fs = std::filesystem;

namespace {

const char* const kVineFrames[] = {"frame_0_start", "frame_1_d045", "frame_2_d038", "frame_3_d032", "frame_4_unveiled"};

std::string xyz_text(const Eigen::Vector3d& p) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", p.x(), p.y(), p.z());
  return buf;
}

// The shell pipeline on one PCD; `labeled`: the cloud carries its classification (no segment).
nlohmann::json shell_pipeline(const std::string& pcd, const Eigen::Vector3d& p_r, int every, bool labeled) {
  const std::string seg = labeled ? "" : " | \"$UNVEIL\" segment 2>/dev/null";
  const auto r = test::run_shell("\"$UNVEIL\" undersample --every " + std::to_string(every) + " '" + pcd + "'" + seg +
                                 " | \"$UNVEIL\" velocity --roi " + xyz_text(p_r));
  REQUIRE(r.exit_code == 0);
  const auto lines = test::json_lines(r.out);
  REQUIRE(lines.size() == 1);
  return lines[0];
}

// The shipped vine frames as a bag_to_pcd-style directory <sec>.<nsec>.pcd, with or without labels.
std::vector<std::string> write_sequence(const std::string& dir, bool with_label, double t0) {
  fs::create_directories(dir);
  std::vector<std::string> paths;
  int k = 0;
  for (const char* f : kVineFrames) {
    const PcdCloud pc = read_pcd(test::source_path(std::string("data/vine/") + f + ".pcd"));
    char name[64];
    std::snprintf(name, sizeof name, "%d.%09d.pcd", static_cast<int>(t0), 100000000 * k++);
    paths.push_back(dir + "/" + name);
    write_pcd(paths.back(), pc.cloud, true, with_label, PcdFormat::binary_compressed);
  }
  return paths;
}

Cloud undersample_for_test(const Cloud& c) { return undersample(c, 5); }

Eigen::Isometry3d camera_pose(int k) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.05 * k, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.02 * k, -0.01 * k, 0.3 - 0.03 * k);
  return T;
}

}  // namespace

TEST_CASE("replay DIR of PCDs: every frame equals the shell pipeline (labeled and HSV)", "[replay][inputs]") {
  const Eigen::Vector3d roi(0.02, -0.01, 0.45);
  for (const bool labeled : {true, false}) {
    const std::string dir = test::temp_dir() + "/seq";
    const auto paths = write_sequence(dir, labeled, 1700000000.0);
    const auto r = test::run_unveil("replay '" + dir + "' --roi " + xyz_text(roi));
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto lines = test::json_lines(r.out);
    REQUIRE(lines.size() == paths.size());
    for (std::size_t k = 0; k < paths.size(); ++k) {
      CHECK(lines[k].at("index") == k);
      CHECK(lines[k].at("source") == fs::path(paths[k]).filename().string());
      CHECK(lines[k].at("stamp").get<double>() == Approx(1700000000.0 + 0.1 * static_cast<double>(k)).epsilon(1e-15));
      test::check_replay_frame(lines[k], shell_pipeline(paths[k], roi, 5, labeled));
    }
    CHECK(lines.back().at("n").get<long>() > 0);
  }
}

TEST_CASE("replay DIR --poses --roi-world: by stamp and by order equal the pipeline at T^-1 p", "[replay][inputs]") {
  const Eigen::Vector3d roi_world(0.05, 0.02, 0.75);
  const std::string base = test::temp_dir();
  const auto paths = write_sequence(base + "/stamped", true, 100.0);
  std::vector<StampedPose> poses;
  for (int k = 0; k < 5; ++k) poses.push_back({100.0 + 0.1 * k, camera_pose(k)});
  test::write_text(base + "/poses.tum", format_tum(poses));
  // Unstamped names: the same clouds, poses taken in order.
  fs::create_directories(base + "/plain");
  for (std::size_t k = 0; k < paths.size(); ++k) fs::copy_file(paths[k], base + "/plain/cloud" + std::to_string(k) + ".pcd");
  for (const char* sub : {"stamped", "plain"}) {
    const auto r = test::run_unveil("replay '" + base + "/" + sub + "' --poses '" + base + "/poses.tum' --roi-world " +
                                    xyz_text(roi_world) + " --every 3 --jobs 2");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const auto lines = test::json_lines(r.out);
    REQUIRE(lines.size() == paths.size());
    for (std::size_t k = 0; k < paths.size(); ++k)
      test::check_replay_frame(lines[k], shell_pipeline(paths[k], poses[k].T.inverse() * roi_world, 3, true));
  }
  // A stamp between two poses takes the interpolated pose; one past the end is reported and skipped.
  std::vector<StampedPose> sparse = {{100.0, camera_pose(0)}, {100.35, camera_pose(4)}};
  test::write_text(base + "/sparse.tum", format_tum(sparse));
  const auto r = test::run_unveil("replay '" + base + "/stamped' --poses '" + base + "/sparse.tum' --roi-world " + xyz_text(roi_world));
  CHECK(r.exit_code == 1);
  CHECK(r.err.find(fs::path(paths[4]).filename().string()) != std::string::npos);
  CHECK(r.err.find("outside the trajectory") != std::string::npos);
  const auto lines = test::json_lines(r.out);
  REQUIRE(lines.size() == 4);
  const Eigen::Isometry3d T2 = interpolate_pose(sparse[0].T, sparse[1].T, 0.2 / 0.35);
  test::check_replay_frame(lines[2], shell_pipeline(paths[2], T2.inverse() * roi_world, 5, true));
}

TEST_CASE("replay DIR: --shard outputs concatenate to the whole, --jobs keeps frame order", "[replay][inputs]") {
  const std::string dir = test::temp_dir() + "/seq";
  write_sequence(dir, false, 5.0);
  const auto strip = test::replay_lines_untimed;
  const std::string args = "replay '" + dir + "' --roi 0,0,0.5";
  const auto whole = test::run_unveil(args);
  REQUIRE(whole.exit_code == 0);
  std::string parts;
  for (int i = 1; i <= 3; ++i) parts += strip(test::run_unveil(args + " --shard " + std::to_string(i) + "/3").out);
  CHECK(parts == strip(whole.out));
  CHECK(strip(test::run_unveil(args + " --jobs 3").out) == strip(whole.out));
}

TEST_CASE("replay DIR: bad input gives one-line errors", "[replay][inputs]") {
  const std::string dir = test::temp_dir() + "/seq";
  const auto paths = write_sequence(dir, true, 1.0);
  const auto one_line = [](const test::RunResult& r) {
    return r.exit_code != 0 && !r.err.empty() && r.err.find('\n') == r.err.size() - 1;
  };
  CHECK(one_line(test::run_unveil("replay '" + dir + "'")));  // no ROI
  CHECK(one_line(test::run_unveil("replay '" + dir + "' --roi 1,2")));
  CHECK(one_line(test::run_unveil("replay '" + dir + "' --roi 0,0,1 --roi-world 0,0,1")));
  CHECK(one_line(test::run_unveil("replay '" + dir + "' --roi 0,0,1 --every 0")));
  CHECK(one_line(test::run_unveil("replay '" + dir + "' --roi 0,0,1 --poses '" + dir + "/none.tum'")));
  CHECK(one_line(test::run_unveil("replay '" + test::temp_dir() + "' --roi 0,0,1")));  // no PCD
  CHECK(one_line(test::run_unveil("replay '" + test::source_path("data/vine_run") + "' --roi 0,0,1")));
  const auto no_poses = test::run_unveil("replay '" + dir + "' --roi-world 0,0,1");
  CHECK(no_poses.exit_code == 1);
  CHECK(no_poses.err.find("--poses") != std::string::npos);
  // A corrupt frame is named and skipped, the others are processed.
  test::write_text(paths[1], "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n");
  const auto r = test::run_unveil("replay '" + dir + "' --roi 0,0,0.5 --jobs 2");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find(fs::path(paths[1]).filename().string()) != std::string::npos);
  CHECK(test::json_lines(r.out).size() == paths.size() - 1);
}

namespace {

const char* const kMcapTopic = "/camera/camera/depth/color/points";

Eigen::Isometry3d iso(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

// The camera of data/recordings/make_mcap.mjs at frame k, in closed form: world -> base_link and
// camera_link -> optical are static, base_link -> camera_link is sampled 50 ms before and after
// the cloud's stamp, so the stamp takes the midpoint of the two samples.
Eigen::Isometry3d fixture_camera(int k) {
  const auto camera_link = [](int s) {
    const double half = 0.05 * s / 2.0;
    return iso(Eigen::Quaterniond(std::cos(half), 0, std::sin(half), 0), Eigen::Vector3d(0.4 + 0.01 * s, -0.02 * s, 0.3));
  };
  const Eigen::Isometry3d T_wb = iso(Eigen::Quaterniond(std::cos(0.15), 0, 0, std::sin(0.15)), Eigen::Vector3d(0.1, 0.2, 0.8));
  const Eigen::Isometry3d T_co = iso(Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5), Eigen::Vector3d(0, 0.015, 0));
  return T_wb * interpolate_pose(camera_link(2 * k), camera_link(2 * k + 1), 0.5) * T_co;
}

}  // namespace

TEST_CASE("replay FILE.mcap: tf-chained ROI, every frame equals the shell pipeline on its PCD", "[replay][inputs][mcap]") {
  const std::string mcap = test::source_path("data/recordings/vine.mcap");
  const char* frames[] = {"frame_1_d045", "frame_2_d038", "frame_3_d032"};
  const Eigen::Vector3d roi_world(0.5, 0.2, 1.0);
  const auto r = test::run_unveil("replay '" + mcap + "' --topic " + kMcapTopic + " --every 1 --jobs 2 --roi-world " +
                                  xyz_text(roi_world));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = test::json_lines(r.out);
  REQUIRE(lines.size() == 3);
  const std::string dir = test::temp_dir();
  for (int k = 0; k < 3; ++k) {
    // The PCD route: the same 5x-undersampled frame, without its label (the bag has none).
    const std::string pcd = dir + "/" + frames[k] + ".pcd";
    const PcdCloud pc = read_pcd(test::source_path(std::string("data/vine/") + frames[k] + ".pcd"));
    write_pcd(pcd, undersample_for_test(pc.cloud), true, false);
    CHECK(lines[static_cast<std::size_t>(k)].at("source") == kMcapTopic);
    CHECK(lines[static_cast<std::size_t>(k)].at("stamp").get<double>() == Approx(1700000000.1 + 0.2 * k).epsilon(1e-15));
    test::check_replay_frame(lines[static_cast<std::size_t>(k)], shell_pipeline(pcd, fixture_camera(k).inverse() * roi_world, 1, false));
    CHECK(lines[static_cast<std::size_t>(k)].at("n").get<long>() > 0);
  }
}

TEST_CASE("extract then replay OUT_DIR --poses gives the lines of replay FILE.mcap; info", "[replay][inputs][mcap]") {
  const std::string mcap = test::source_path("data/recordings/vine.mcap");
  const std::string out = test::temp_dir() + "/x";
  const auto e = test::run_unveil("extract '" + mcap + "' --topic " + kMcapTopic + " '" + out + "'");
  INFO(e.err);
  REQUIRE(e.exit_code == 0);
  REQUIRE(fs::exists(out + "/1700000000.300000000.pcd"));
  REQUIRE(fs::exists(out + "/poses.tum"));
  CHECK(test::read_file(out + "/1700000000.300000000.pcd").find("DATA binary_compressed") != std::string::npos);
  const std::string args = " --every 2 --roi-world 0.5,0.2,1.0";
  const auto a = test::run_unveil("replay '" + mcap + "' --topic " + kMcapTopic + args);
  const auto b = test::run_unveil("replay '" + out + "' --poses '" + out + "/poses.tum'" + args);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  const auto la = test::json_lines(a.out), lb = test::json_lines(b.out);
  REQUIRE(la.size() == 3);
  REQUIRE(lb.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    test::check_replay_frame(lb[k], la[k]);
    CHECK(lb[k].at("stamp").get<double>() == Approx(la[k].at("stamp").get<double>()).epsilon(1e-15));
  }
  // The organized labeled cloud keeps its rows.
  const std::string out2 = test::temp_dir() + "/y";
  REQUIRE(test::run_unveil("extract '" + mcap + "' --topic /camera/labeled '" + out2 + "'").exit_code == 0);
  const PcdCloud lab = read_pcd(out2 + "/1700000000.100000000.pcd");
  CHECK(lab.has_label);
  CHECK(lab.cloud.height == 2);
  const auto info = test::run_unveil("info '" + mcap + "'");
  REQUIRE(info.exit_code == 0);
  const auto j = nlohmann::json::parse(info.out);
  CHECK(j.at("messages") == 11);
  bool found = false;
  for (const auto& t : j.at("topics"))
    if (t.at("name") == kMcapTopic) {
      found = true;
      CHECK(t.at("count") == 3);
      CHECK(t.at("type") == "sensor_msgs/msg/PointCloud2");
    }
  CHECK(found);
}

TEST_CASE("replay FILE.mcap: missing topic, broken tf chain and a cut-short file", "[replay][inputs][mcap]") {
  const std::string mcap = test::source_path("data/recordings/vine.mcap");
  const auto none = test::run_unveil("replay '" + mcap + "' --roi 0,0,0.5");
  CHECK(none.exit_code == 1);
  CHECK(none.err.find("/camera/labeled") != std::string::npos);
  const auto wrong = test::run_unveil("replay '" + mcap + "' --topic /tf --roi 0,0,0.5");
  CHECK(wrong.exit_code == 1);
  CHECK(wrong.err.find(kMcapTopic) != std::string::npos);
  const auto chain = test::run_unveil("replay '" + mcap + "' --topic " + kMcapTopic + " --world-frame map --roi-world 0,0,1");
  CHECK(chain.exit_code == 1);
  CHECK(chain.err.find("'map'") != std::string::npos);
  CHECK(chain.err.find("'camera_color_optical_frame'") != std::string::npos);
  // Cut three quarters in (inside the last cloud's chunk): the clouds before, then where the file ends.
  const std::string bytes = test::read_file(mcap);
  const std::string cut = test::temp_dir() + "/cut.mcap";
  test::write_text(cut, bytes.substr(0, bytes.size() * 3 / 4));
  const auto r = test::run_unveil("replay '" + cut + "' --topic " + kMcapTopic + " --roi 0,0,0.5");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find(cut) != std::string::npos);
  CHECK(r.err.find('\n') == r.err.size() - 1);
  CHECK(test::json_lines(r.out).size() >= 1);
}

TEST_CASE("replay FILE.mcap: points read in place, a frame ahead, give the lines of converted ones and the shell's",
          "[replay][inputs][mcap]") {
  // Uncompressed chunks leave each cloud in the mapped file, where the pipeline reads it (with
  // --jobs 1 a thread reads the next frame meanwhile); zstd chunks are decompressed and converted.
  const std::string dir = test::temp_dir();
  std::vector<test::McapOut> msgs;
  std::vector<std::string> pcds;
  for (std::uint32_t k = 0; k < 5; ++k) {
    const PcdCloud pc = read_pcd(test::source_path(std::string("data/vine/") + kVineFrames[k] + ".pcd"));
    PointCloud2 m = cloud_to_pointcloud2(pc.cloud, true, false);
    m.frame_id = "camera_color_optical_frame";
    m.stamp = {1700000000, k * 66666666u};
    msgs.push_back({1, static_cast<std::uint64_t>(m.stamp.nanoseconds()), encode_pointcloud2_cdr(m)});
    pcds.push_back(dir + "/" + std::to_string(k) + ".pcd");
    write_pcd(pcds.back(), pc.cloud, true, false);
  }
  const std::vector<test::McapChannelSpec> ch = {{1, "/camera/camera/depth/color/points", "sensor_msgs/msg/PointCloud2"}};
  test::write_text(dir + "/none.mcap", test::write_mcap(ch, msgs, {"", true, true, 2}));
  test::write_text(dir + "/zstd.mcap", test::write_mcap(ch, msgs, {"zstd", true, true, 2}));
  const std::string roi = " --roi 0.01,-0.02,0.45";
  const auto in_place = test::run_unveil("replay '" + dir + "/none.mcap'" + roi);
  const auto in_place_jobs = test::run_unveil("replay '" + dir + "/none.mcap'" + roi + " --jobs 2");
  const auto converted = test::run_unveil("replay '" + dir + "/zstd.mcap'" + roi);
  INFO(in_place.err << converted.err);
  REQUIRE(in_place.exit_code == 0);
  REQUIRE(in_place_jobs.exit_code == 0);
  REQUIRE(converted.exit_code == 0);
  CHECK(test::replay_lines_untimed(in_place.out) == test::replay_lines_untimed(converted.out));
  CHECK(test::replay_lines_untimed(in_place.out) == test::replay_lines_untimed(in_place_jobs.out));
  const auto lines = test::json_lines(in_place.out);
  REQUIRE(lines.size() == 5);
  for (std::size_t k = 0; k < 5; ++k) {
    INFO("frame " << k);
    CHECK(lines[k].at("index") == k);
    CHECK(lines[k].at("wait_ms").get<double>() >= 0.0);
    test::check_replay_frame(lines[k], shell_pipeline(pcds[k], Eigen::Vector3d(0.01, -0.02, 0.45), 5, false));
  }
  CHECK(lines[1].at("n").get<long>() > 0);
}

TEST_CASE("replay and info on a rosbag2 directory read the .mcap its metadata.yaml names", "[replay][inputs][mcap]") {
  const std::string dir = test::temp_dir() + "/bag";
  fs::create_directories(dir);
  fs::copy_file(test::source_path("data/recordings/vine.mcap"), dir + "/bag_0.mcap");
  test::write_text(dir + "/metadata.yaml", "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
                                           "  relative_file_paths:\n    - bag_0.mcap\n");
  const std::string args = std::string(" --topic ") + kMcapTopic + " --every 1 --roi 0,0,0.5";
  const auto a = test::run_unveil("replay '" + dir + "'" + args);
  const auto b = test::run_unveil("replay '" + dir + "/bag_0.mcap'" + args);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  const auto la = test::json_lines(a.out), lb = test::json_lines(b.out);
  REQUIRE(la.size() == 3);
  REQUIRE(lb.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) test::check_replay_frame(la[k], lb[k]);
  test::write_text(dir + "/metadata.yaml", "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n");
  const auto sq = test::run_unveil("info '" + dir + "'");
  CHECK(sq.exit_code == 1);
  CHECK(sq.err.find("sqlite3") != std::string::npos);
}
