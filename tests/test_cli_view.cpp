// `unveil view` and `unveil replay --views` end to end: the PNG's pixels against the cloud's
// points and the intrinsics, v_c2 against `unveil velocity`, the pictures replay writes against
// `unveil view` of the same processed cloud, the JSON lines unchanged by --views, and one-line
// errors on bad input.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "support.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/render/frame_view.hpp"

using namespace unveil;
namespace fs = std::filesystem;

namespace {

// The colour of pixel (u, v) of a PNG file.
Rgb png_at(const cv::Mat& bgr, int u, int v) {
  const cv::Vec3b c = bgr.at<cv::Vec3b>(v, u);
  return Rgb{c[2], c[1], c[0]};
}

cv::Mat read_png(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
  REQUIRE(!m.empty());
  return m;
}

bool same_png(const std::string& a, const std::string& b) {
  const cv::Mat x = read_png(a), y = read_png(b);
  return x.size() == y.size() && cv::norm(x, y, cv::NORM_INF) == 0.0;
}

bool one_line(const test::RunResult& r) {
  return r.exit_code != 0 && !r.err.empty() && r.err.find('\n') == r.err.size() - 1;
}

Point make_point(const Eigen::Vector3d& p, std::uint8_t r, std::uint8_t g, std::uint8_t b, std::uint32_t label) {
  Point q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  q.r = r;
  q.g = g;
  q.b = b;
  q.a = 255;
  q.label = label;
  return q;
}

// A 160 x 120 organized frame (the camera f = 120 px): a plane at z = 2, an OOI patch at z = 0.4
// (pixels u in [100, 108), v in [70, 78)) and an obstacle strip just in front of it, 5 mm beside
// the rays of the patch's left column: those obstacles push to one side.
Cloud canned_organized(const sim::Intrinsics& K, bool labels) {
  Cloud c;
  c.width = 160;
  c.height = 120;
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) {
      const bool ooi = u >= 100 && u < 108 && v >= 70 && v < 78;
      const bool push = u == 99 && v >= 70 && v < 78;
      const double z = ooi ? 0.4 : push ? 0.3 : 2.0;
      Eigen::Vector3d p = K.back_project(u, v, z);
      if (push) p = 0.75 * K.back_project(100, v, 0.4) + Eigen::Vector3d(-0.005, 0, 0);
      // OOI red (segmented as OOI when unlabelled), the rest a colour the segment stage leaves.
      c.points.push_back(ooi ? make_point(p, 230, 10, 10, labels ? 1 : 0)
                             : make_point(p, static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v), 120, 0));
    }
  return c;
}

sim::Intrinsics canned_camera() {
  sim::Intrinsics K;
  K.fx = K.fy = 120.0;
  K.cx = 80.0;
  K.cy = 60.0;
  K.width = 160;
  K.height = 120;
  return K;
}

const char* const kIntrinsics = "120,120,80,60,160,120";

nlohmann::json single_line(const test::RunResult& r) {
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = test::json_lines(r.out);
  REQUIRE(lines.size() == 1);
  return lines[0];
}

std::set<std::string> files_in(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

std::string padded(long k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06ld.png", k);
  return buf;
}

}  // namespace

TEST_CASE("view: an organized cloud pixel for pixel, OOI and pushing points, v_c2 of velocity", "[view]") {
  const sim::Intrinsics K = canned_camera();
  const std::string dir = test::temp_dir();
  for (const bool labels : {true, false}) {
    const std::string pcd = dir + "/frame.pcd", png = dir + "/frame.png";
    const Cloud c = canned_organized(K, labels);
    write_pcd(pcd, c, true, labels);
    const auto j = single_line(test::run_unveil("view '" + pcd + "' '" + png + "' --roi -0.25,-0.2,1.0 --intrinsics " + kIntrinsics));
    // Same classification and v_c2 as the shell pipeline (segment first when unlabelled).
    const std::string seg = labels ? "" : " | \"$UNVEIL\" segment 2>/dev/null";
    const auto v = single_line(test::run_shell("\"$UNVEIL\" undersample --every 1 '" + pcd + "'" + seg +
                                               " | \"$UNVEIL\" velocity --roi -0.25,-0.2,1.0"));
    CHECK(j.at("n") == 64);
    CHECK(j.at("n") == v.at("n"));
    CHECK(j.at("m") == v.at("m"));
    CHECK(j.at("pairs") == v.at("pairs"));
    for (int i = 0; i < 6; ++i)
      CHECK(j.at("v_c2").at(i).get<double>() == Approx(v.at("v_c2").at(i).get<double>()).epsilon(1e-12).margin(1e-300));
    CHECK(j.at("pushing") == 8);
    CHECK(j.at("every") == 1);
    const cv::Mat img = read_png(png);
    REQUIRE(img.cols == 160);
    REQUIRE(img.rows == 120);
    const double ux = j.at("v_c2").at(0).get<double>(), uy = j.at("v_c2").at(1).get<double>(), n = std::hypot(ux, uy);
    const double len = arrow_length(n, 160, 120);
    // Below the legend and away from the patch and the arrow (the segment centre -> tip, 3 px wide).
    const auto near_arrow = [&](int u, int v_px) {
      const double s = std::clamp(((u - 80) * ux + (v_px - 60) * uy) / n, 0.0, len);
      return std::hypot(u - 80 - s * ux / n, v_px - 60 - s * uy / n) < 8.0;
    };
    long plain = 0;
    for (int v_px = 84; v_px < 120; ++v_px)
      for (int u = 0; u < 160; ++u) {
        if (near_arrow(u, v_px)) continue;
        CHECK(png_at(img, u, v_px) == (Rgb{static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v_px), 120}));
        ++plain;
      }
    CHECK(plain > 4000);
    CHECK(png_at(img, 103, 73) == kOoiColour);
    CHECK(png_at(img, 104, 78) == kOutlineColour);
    const Rgb tint = png_at(img, 99, 74);
    CHECK(tint[0] == 255);  // yellow to red
    CHECK(tint[2] == 0);
    CHECK(png_at(img, 98, 74) == (Rgb{98, 74, 120}));  // beside the pushing strip: not tinted
    // v_c2 pushes the camera away from the strip, to +x: the arrow runs right of the centre.
    REQUIRE(j.at("v_c2").at(0).get<double>() > 0.0);
    REQUIRE(len > 12.0);
    for (double s = 4.0; s < len - 8.0; s += 2.0)
      CHECK(png_at(img, static_cast<int>(std::lround(80 + s * ux / n)), static_cast<int>(std::lround(60 + s * uy / n))) == kArrowColour);
    CHECK(png_at(img, 70, 60) != kArrowColour);
  }
}

TEST_CASE("view: an unorganized cloud's point lands at the pixel the intrinsics project it to", "[view]") {
  const sim::Intrinsics K = canned_camera();
  const std::string dir = test::temp_dir();
  Cloud c;
  const Eigen::Vector3d p(-0.231, 0.187, 0.93), q(0.31, 0.2, 1.7);
  c.points.push_back(make_point(p, 11, 22, 33, 0));
  c.points.push_back(make_point(q, 44, 55, 66, 1));
  c.width = 2;
  c.height = 1;
  write_pcd(dir + "/u.pcd", c, true, true);
  for (const int every : {1, 5}) {
    const std::string png = dir + "/u" + std::to_string(every) + ".png";
    const auto j = single_line(test::run_unveil("view '" + dir + "/u.pcd' '" + png + "' --every " + std::to_string(every) +
                                                " --intrinsics " + kIntrinsics));
    CHECK(j.at("every") == every);
    const cv::Mat img = read_png(png);
    const int u = static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx)), v = static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy));
    CHECK(png_at(img, u, v) == (Rgb{11, 22, 33}));
    CHECK(png_at(img, u + every / 2, v - every / 2) == (Rgb{11, 22, 33}));
    CHECK(png_at(img, u + every / 2 + 1, v) == (Rgb{0, 0, 0}));
    const int qu = static_cast<int>(std::lround(K.fx * q.x() / q.z() + K.cx)), qv = static_cast<int>(std::lround(K.fy * q.y() / q.z() + K.cy));
    CHECK(png_at(img, qu, qv) == kOoiColour);
  }
}

TEST_CASE("view: bad input is a one-line error and writes nothing", "[view]") {
  const std::string dir = test::temp_dir();
  const std::string good = dir + "/good.pcd";
  write_pcd(good, canned_organized(canned_camera(), true), true, true);
  test::write_text(dir + "/text.pcd", "not a point cloud\n");
  test::write_text(dir + "/empty.pcd",
                   "VERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F U U\nCOUNT 1 1 1 1 1\nWIDTH 0\n"
                   "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
  const std::string out = dir + "/out.png";
  for (const std::string& args :
       {"'" + dir + "/none.pcd' '" + out + "'", "'" + dir + "/text.pcd' '" + out + "'", "'" + dir + "/empty.pcd' '" + out + "'",
        "'" + good + "' '" + dir + "/no/such/dir/out.png'", "'" + good + "' '" + out + "' --roi 1,2",
        "'" + good + "' '" + out + "' --roi 0,0,x", "'" + good + "' '" + out + "' --intrinsics 1,2,3",
        "'" + good + "' '" + out + "' --intrinsics 100,100,80,60,0,120", "'" + good + "' '" + out + "' --every -1",
        "'" + good + "' '" + out + "' --d0 -1", "'" + good + "' -"}) {
    const auto r = test::run_unveil("view " + args);
    INFO(args << ": " << r.err);
    CHECK(one_line(r));
    CHECK(r.out.empty());
    CHECK(!fs::exists(out));
  }
  CHECK(single_line(test::run_unveil("view '" + good + "' '" + out + "'")).at("out") == out);
  CHECK(fs::exists(out));
}

TEST_CASE("replay --views: one PNG per frame of a PCD directory and an MCAP, lines unchanged", "[view][replay]") {
  const std::string dir = test::temp_dir(), seq = dir + "/seq";
  fs::create_directories(seq);
  const char* const frames[] = {"frame_1_d045", "frame_2_d038", "frame_3_d032"};
  for (int k = 0; k < 3; ++k)
    fs::copy_file(test::source_path(std::string("data/vine/") + frames[k] + ".pcd"), seq + "/" + std::to_string(k) + ".pcd");
  const std::string args = "replay '" + seq + "' --roi 0,0,0.4";
  const auto plain = test::run_unveil(args);
  REQUIRE(plain.exit_code == 0);
  for (const char* jobs : {"1", "2"}) {
    const std::string views = dir + "/views" + jobs;
    const auto r = test::run_unveil(args + " --jobs " + jobs + " --views '" + views + "'");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(test::replay_lines_untimed(r.out) == test::replay_lines_untimed(plain.out));
    CHECK(files_in(views) == std::set<std::string>{padded(0), padded(1), padded(2)});
  }
  for (int k = 0; k < 3; ++k) {
    CHECK(same_png(dir + "/views1/" + padded(k), dir + "/views2/" + padded(k)));
    // The picture unveil view draws of the frame's processed cloud (the 5x undersampled frame).
    const std::string png = dir + "/view" + std::to_string(k) + ".png";
    const auto v = test::run_shell("\"$UNVEIL\" undersample --every 5 '" + seq + "/" + std::to_string(k) +
                                   ".pcd' - | \"$UNVEIL\" view - '" + png + "' --every 5 --roi 0,0,0.4");
    REQUIRE(v.exit_code == 0);
    CHECK(same_png(png, dir + "/views1/" + padded(k)));
  }
  // A shard writes the pictures of its own frames only.
  REQUIRE(test::run_unveil(args + " --shard 2/3 --views '" + dir + "/shard'").exit_code == 0);
  CHECK(files_in(dir + "/shard") == std::set<std::string>{padded(1)});
  CHECK(same_png(dir + "/shard/" + padded(1), dir + "/views1/" + padded(1)));

  const std::string mcap = test::source_path("data/recordings/vine.mcap");
  const std::string margs = "replay '" + mcap + "' --topic /camera/camera/depth/color/points --every 1 --roi 0,0,0.4";
  const auto mplain = test::run_unveil(margs);
  const auto mviews = test::run_unveil(margs + " --jobs 2 --views '" + dir + "/mcap'");
  REQUIRE(mplain.exit_code == 0);
  REQUIRE(mviews.exit_code == 0);
  CHECK(test::replay_lines_untimed(mviews.out) == test::replay_lines_untimed(mplain.out));
  CHECK(files_in(dir + "/mcap") == std::set<std::string>{padded(0), padded(1), padded(2)});
}

TEST_CASE("replay --views: one PNG per written frame of a vine recording, shards split them", "[view][replay]") {
  const std::string rec = test::source_path("data/vine_run"), dir = test::temp_dir();
  const auto plain = test::run_unveil("replay '" + rec + "'");
  const auto r = test::run_unveil("replay '" + rec + "' --views '" + dir + "/all'");
  INFO(r.err);
  REQUIRE(plain.exit_code == 0);
  REQUIRE(r.exit_code == 0);
  CHECK(test::json_lines_without(r.out, {"ms"}) == test::json_lines_without(plain.out, {"ms"}));
  std::set<std::string> want;
  for (const auto& j : test::json_lines(r.out)) want.insert(padded(j.at("frame").get<long>()));
  REQUIRE(want.size() >= 3);
  CHECK(files_in(dir + "/all") == want);
  for (const char* shard : {"1/2", "2/2"})
    REQUIRE(test::run_unveil("replay '" + rec + "' --jobs 2 --shard " + std::string(shard) + " --views '" + dir + "/parts'").exit_code == 0);
  CHECK(files_in(dir + "/parts") == want);
  for (const std::string& name : want) CHECK(same_png(dir + "/all/" + name, dir + "/parts/" + name));
  // The recorded frames are column-undersampled (every 5): drawn at the camera's 1280 x 720.
  const cv::Mat img = read_png(dir + "/all/" + *want.begin());
  CHECK(img.cols == 1280);
  CHECK(img.rows == 720);

  test::write_text(dir + "/file", "");
  CHECK(one_line(test::run_unveil("replay '" + rec + "' --views '" + dir + "/file'")));
  CHECK(one_line(test::run_unveil("replay '" + rec + "' --controller persistent-unveil --views '" + dir + "/p'")));
  CHECK(!fs::exists(dir + "/p"));
}
