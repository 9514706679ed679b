// The recording format of `unveil vine --out DIR` (sim/recording.hpp): every file read back
// exactly, and a run that stops before finish() leaves only complete files.
#include <catch2/catch.hpp>
#include <filesystem>
#include <random>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/recording.hpp"

using namespace unveil;
using namespace unveil::sim;
namespace fs = std::filesystem;

namespace {

double any(std::mt19937& rng) {
  // Awkward doubles: many digits, tiny and large magnitudes, negative zero.
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> e(-300, 300);
  const double v = u(rng);
  switch (rng() % 4) {
    case 0: return v;
    case 1: return std::ldexp(v, e(rng) / 10);
    case 2: return v * 1e-300;
    default: return -0.0;
  }
}
Twist any_twist(std::mt19937& rng) {
  Twist t;
  for (int i = 0; i < 6; ++i) t(i) = any(rng);
  return t;
}
Eigen::Quaterniond any_quat(std::mt19937& rng) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(any(rng) * 3, Eigen::Vector3d(any(rng), any(rng), 1).normalized()));
}

Cloud small_frame(std::mt19937& rng) {
  Cloud c;
  c.width = 8;
  c.height = 4;
  c.points.resize(32);
  std::uniform_real_distribution<float> u(-1, 1);
  for (std::size_t k = 0; k < c.points.size(); ++k) {
    Point& p = c.points[k];
    if (k % 7 == 3) {
      p.x = p.y = p.z = 0.0f;  // invalid depth, as librealsense gives it
      p.rgba = 0;
      p.label = 0;
      continue;
    }
    p.x = u(rng);
    p.y = u(rng);
    p.z = 0.3f + std::abs(u(rng));
    p.r = static_cast<std::uint8_t>(rng());
    p.g = static_cast<std::uint8_t>(rng());
    p.b = static_cast<std::uint8_t>(rng());
    p.a = 255;
    p.label = k % 3 == 0 ? 1u : 0u;
  }
  return c;
}

RecordingSetup any_setup(std::mt19937& rng) {
  RecordingSetup s;
  s.scene = "random:17";
  s.control.d_c = 0.0013;
  s.control.r_hat_min = 3.3e-5;
  s.control.lever_min = 0.0021;
  s.roi_center_world = Eigen::Vector3d(any(rng), any(rng), 1.1834567890123);
  s.T_world_base = Eigen::Isometry3d(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  s.T_world_base.translation() = Eigen::Vector3d(0.4, -0.6, 0.75);
  s.T_flange_cam = default_d435_mount();
  s.rate = "every-cycle";
  s.controller = "reach-only";
  return s;
}

}  // namespace

TEST_CASE("recording: the CSV tables read back exactly", "[recording]") {
  std::mt19937 rng(7);
  std::vector<FrameRow> frames;
  std::vector<JointRow> joints;
  std::vector<TwistRow> twists;
  for (int k = 0; k < 40; ++k) {
    FrameRow f;
    f.index = k;
    f.file = k % 3 ? "" : frame_file_name(k);
    f.t_capture = k / 15.0;
    f.t_arrival = f.t_capture + any(rng) * any(rng);
    f.ms = std::abs(any(rng));
    f.n = k * 3;
    f.m = 123456 + k;
    f.pairs = 7 * k;
    f.r_hat_clamped = k;
    f.lever_clamped = 2 * k;
    f.v_c2 = any_twist(rng);
    f.p_world_cam = Eigen::Vector3d(any(rng), any(rng), any(rng));
    f.q_world_cam = any_quat(rng);
    f.stalk_pixels_visible = k;
    f.stalk_pixels_unoccluded = 2 * k;
    f.visible_fraction = any(rng);
    f.render_ms = any(rng);
    frames.push_back(f);
    JointRow j;
    j.t = k * 0.002;
    for (int i = 0; i < 6; ++i) j.q(i) = any(rng);
    j.p_world_cam = f.p_world_cam;
    j.q_world_cam = any_quat(rng);
    j.distance_m = any(rng);
    j.theta_rad = any(rng);
    joints.push_back(j);
    TwistRow w;
    w.t = j.t;
    w.v_c1 = any_twist(rng);
    w.v_c2 = any_twist(rng);
    w.u_c = any_twist(rng);
    w.u_c_filtered = any_twist(rng);
    twists.push_back(w);
  }
  CHECK(parse_frames_csv(frames_csv(frames), "frames.csv") == frames);
  CHECK(parse_joints_csv(joints_csv(joints), "joints.csv") == joints);
  CHECK(parse_twists_csv(twists_csv(twists), "twists.csv") == twists);
  const RecordingSetup s = any_setup(rng);
  bool complete = true;
  CHECK(parse_setup_json(summary_json(s, nullptr), "summary.json", &complete) == s);
  CHECK_FALSE(complete);
  // Malformed input names the file, the line and the column.
  std::string bad = joints_csv(joints);
  bad.replace(bad.find('\n') + 1, 1, "x");
  CHECK_THROWS_WITH(parse_joints_csv(bad, "joints.csv"), Catch::Contains("joints.csv:2") && Catch::Contains("t = "));
  CHECK_THROWS_WITH(parse_frames_csv("a,b\n", "frames.csv"), Catch::Contains("unexpected header"));
  CHECK_THROWS_AS(parse_setup_json("{}", "summary.json"), Error);
}

TEST_CASE("recording: a written run reads back exactly, frames included", "[recording]") {
  std::mt19937 rng(11);
  const std::string dir = test::temp_dir() + "/run";
  const RecordingSetup setup = any_setup(rng);
  RecordingOptions opt;
  opt.frame_every = 2;
  opt.joints_every = 3;
  std::vector<Cloud> clouds;
  std::vector<PipelineResult> prs(5);
  {
    RecordingWriter w(dir, setup, opt);
    long cyc = 0;
    for (int k = 0; k < 5; ++k) {
      clouds.push_back(small_frame(rng));
      prs[k].v2.v_c2 = any_twist(rng);
      prs[k].v2.n = 3 + k;
      prs[k].ms = 12.5;
      FrameRecord f;
      f.index = k;
      f.t_capture = static_cast<double>(cyc) * 0.002;
      f.t_arrival = f.t_capture + 0.0125;
      f.T_world_cam = Eigen::Isometry3d(any_quat(rng));
      f.frame = &clouds.back();
      f.pipeline = &prs[k];
      w.on_frame(f);
      for (int c = 0; c < 34; ++c, ++cyc) {
        CycleRecord r;
        r.t = static_cast<double>(cyc) * 0.002;
        r.capture = c == 0;
        r.q(0) = any(rng);
        r.T_world_cam = f.T_world_cam;
        r.v_c1 = any_twist(rng);
        w.on_cycle(r);
      }
    }
    CHECK(w.frames_written() == 3);  // frames 0, 2, 4
    VineSummary s;
    s.final_distance_m = 0.4012;
    s.visible_final = 99;
    w.finish(s);
  }
  const Recording rec = read_recording(dir);
  CHECK(rec.complete);
  CHECK(rec.setup.scene == setup.scene);
  CHECK(rec.setup.control.r_hat_min == setup.control.r_hat_min);
  CHECK(rec.setup.frame_every == 2);
  CHECK(rec.setup.joints_every == 3);
  REQUIRE(rec.frames.size() == 5);
  // joints: every 3rd cycle plus every capture cycle; the capture cycles' poses are there exactly.
  long expected = 0;
  for (long c = 0; c < 170; ++c) expected += (c % 3 == 0 || c % 34 == 0) ? 1 : 0;
  CHECK(static_cast<long>(rec.joints.size()) == expected);
  CHECK(rec.twists.size() == rec.joints.size());
  for (int k = 0; k < 5; ++k) {
    const FrameRow& f = rec.frames[static_cast<std::size_t>(k)];
    CHECK(f.index == k);
    CHECK(f.v_c2 == prs[static_cast<std::size_t>(k)].v2.v_c2);
    CHECK(f.n == 3 + k);
    REQUIRE(pose_at(rec.joints, f.t_capture).has_value());
    if (k % 2) {
      CHECK(f.file.empty());
      continue;
    }
    REQUIRE(f.file == frame_file_name(k));
    const std::string path = dir + "/" + f.file;
    CHECK(read_file_bytes(path).find("DATA binary_compressed") != std::string::npos);
    const PcdCloud pc = read_pcd(path);
    REQUIRE(pc.has_rgb);
    REQUIRE(pc.has_label);
    const Cloud& a = clouds[static_cast<std::size_t>(k)];
    REQUIRE(pc.cloud.width == a.width);
    REQUIRE(pc.cloud.height == a.height);
    for (std::size_t i = 0; i < a.points.size(); ++i) {
      CHECK(pc.cloud.points[i].x == a.points[i].x);
      CHECK(pc.cloud.points[i].y == a.points[i].y);
      CHECK(pc.cloud.points[i].z == a.points[i].z);
      CHECK((pc.cloud.points[i].rgba & 0xFFFFFFu) == (a.points[i].rgba & 0xFFFFFFu));
      CHECK(pc.cloud.points[i].label == a.points[i].label);
    }
  }
  CHECK(rec.summary_json.find("\"final_distance_m\": 0.4012") != std::string::npos);
  // No temporary files are left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir)) CHECK(e.path().string().find(".tmp") == std::string::npos);
}

TEST_CASE("recording: a run stopped before the end leaves complete files only", "[recording]") {
  std::mt19937 rng(5);
  const std::string dir = test::temp_dir() + "/killed";
  Cloud c = small_frame(rng);
  PipelineResult pr;
  {
    RecordingWriter w(dir, any_setup(rng));
    for (int k = 0; k < 3; ++k) {
      FrameRecord f;
      f.index = k;
      f.t_capture = k / 15.0;
      f.t_arrival = f.t_capture;
      f.frame = &c;
      f.pipeline = &pr;
      w.on_frame(f);
    }
    // destroyed without finish(), as a killed run
  }
  const Recording rec = read_recording(dir);
  CHECK_FALSE(rec.complete);
  REQUIRE(rec.frames.size() == 3);
  for (const auto& f : rec.frames) CHECK_NOTHROW(read_pcd(dir + "/" + f.file));
  CHECK(rec.joints.empty());
}
