// `unveil replay` on recordings of other tools, against the shell pipeline on the same clouds:
// `unveil undersample --every K | unveil segment | unveil velocity --roi P` (no segment when the
// cloud has a label), with P the ROI in the frame's camera frame.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "support.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/io/sequence.hpp"

using namespace unveil;
namespace fs = std::filesystem;

namespace {

const char* const kVineFrames[] = {"frame_0_start", "frame_1_d045", "frame_2_d038", "frame_3_d032", "frame_4_unveiled"};

std::string xyz_text(const Eigen::Vector3d& p) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", p.x(), p.y(), p.z());
  return buf;
}

double rel_diff(const nlohmann::json& a, const nlohmann::json& b) {
  double d = 0.0, s = 0.0;
  for (std::size_t i = 0; i < 6; ++i) {
    const double x = a.at(i).get<double>(), y = b.at(i).get<double>();
    d = std::max(d, std::abs(x - y));
    s = std::max(s, std::max(std::abs(x), std::abs(y)));
  }
  return s == 0.0 ? 0.0 : d / s;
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

void check_frame(const nlohmann::json& got, const nlohmann::json& want) {
  CHECK(got.at("n") == want.at("n"));
  CHECK(got.at("m") == want.at("m"));
  CHECK(got.at("pairs") == want.at("pairs"));
  for (const char* key : {"v_c1", "v_c2", "u_c"}) CHECK(rel_diff(got.at(key), want.at(key)) <= 1e-9);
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
      check_frame(lines[k], shell_pipeline(paths[k], roi, 5, labeled));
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
      check_frame(lines[k], shell_pipeline(paths[k], poses[k].T.inverse() * roi_world, 3, true));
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
  check_frame(lines[2], shell_pipeline(paths[2], T2.inverse() * roi_world, 5, true));
}

TEST_CASE("replay DIR: --shard outputs concatenate to the whole, --jobs keeps frame order", "[replay][inputs]") {
  const std::string dir = test::temp_dir() + "/seq";
  write_sequence(dir, false, 5.0);
  const auto strip = [](const std::string& out) {
    std::string s;
    for (auto j : test::json_lines(out)) {
      j.erase("ms");
      j.erase("read_ms");
      s += j.dump() + "\n";
    }
    return s;
  };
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
