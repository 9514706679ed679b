// unveil render and unveil bench-render, end to end through the tool.
#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "support.hpp"
#include "unveil/io/pcd.hpp"

namespace {
const std::string kSmall = "--intrinsics 227.5,227.5,160,90,320,180";
nlohmann::json parse_json(const std::string& s) {
  try {
    return nlohmann::json::parse(s);
  } catch (const std::exception&) {
    FAIL("not JSON: " << s);
  }
  return {};
}
}  // namespace

TEST_CASE("unveil render: organized PCD and ground-truth JSON") {
  const std::string d = test::temp_dir();
  const auto r = test::run_unveil("render --truth '" + d + "/f.pcd'");
  REQUIRE(r.exit_code == 0);
  const auto j = parse_json(r.out);
  for (const char* key : {"T_world_cam", "roi_center", "roi_radius", "stalk_pixels_visible", "stalk_pixels_unoccluded",
                          "visible_fraction", "ms"})
    CHECK(j.contains(key));
  CHECK(j["T_world_cam"].size() == 4);
  CHECK(j["T_world_cam"][3] == nlohmann::json::array({0.0, 0.0, 0.0, 1.0}));
  CHECK(j["roi_radius"] == 0.4);
  const double vf = j["visible_fraction"];
  CHECK(vf > 0.0);
  CHECK(vf < 1.0);
  CHECK(vf == Approx(j["stalk_pixels_visible"].get<double>() / j["stalk_pixels_unoccluded"].get<double>()));
  const unveil::PcdCloud c = unveil::read_pcd(d + "/f.pcd");
  CHECK(c.cloud.width == 1280);
  CHECK(c.cloud.height == 720);
  CHECK(c.has_rgb);
  CHECK(c.has_label);
  long label1 = 0, red = 0;
  for (const auto& p : c.cloud.points) {
    if (p.label != 1) continue;
    ++label1;
    red += p.r > 2 * p.g && p.r > 2 * p.b;
  }
  CHECK(label1 == j["stalk_pixels_visible"].get<long>());
  CHECK(red == label1);  // the stalk is red
}

TEST_CASE("unveil render --look-at: the camera at the eye, looking at the target, image down ~ world -z") {
  const std::string d = test::temp_dir();
  const auto r2 = test::run_unveil("render --look-at 0.3,-0.4,1.3 --target 0,0,1.2 --noise 0 " + kSmall + " '" + d + "/g.pcd'");
  REQUIRE(r2.exit_code == 0);
  const auto T = parse_json(r2.out)["T_world_cam"];
  CHECK(T[0][3].get<double>() == Approx(0.3));
  CHECK(T[1][3].get<double>() == Approx(-0.4));
  CHECK(T[2][3].get<double>() == Approx(1.3));
  const Eigen::Vector3d z(T[0][2], T[1][2], T[2][2]), y(T[0][1], T[1][1], T[2][1]);
  CHECK((z - Eigen::Vector3d(-0.3, 0.4, -0.1).normalized()).norm() < 1e-9);
  CHECK(y.z() < -0.9);
  CHECK(std::abs(y.dot(z)) < 1e-12);
  CHECK_FALSE(unveil::read_pcd(d + "/g.pcd").has_label);
}

TEST_CASE("unveil render --pose: translation and rotation vector") {
  const std::string d = test::temp_dir();
  const auto r2 = test::run_unveil("render --pose 0.1,-0.8,1.2,1.5707963267948966,0,0 " + kSmall + " '" + d + "/p.pcd'");
  REQUIRE(r2.exit_code == 0);
  const auto T = parse_json(r2.out)["T_world_cam"];
  CHECK(T[1][3].get<double>() == Approx(-0.8));
  CHECK(T[2][1].get<double>() == Approx(1.0));   // camera y -> world z
  CHECK(T[1][2].get<double>() == Approx(-1.0));  // camera z -> world -y
}

TEST_CASE("unveil render --every 5: every 5th point, still organized; compressed and ascii read back") {
  const std::string d = test::temp_dir();
  REQUIRE(test::run_unveil("render --truth " + kSmall + " '" + d + "/f.pcd'").exit_code == 0);
  REQUIRE(test::run_unveil("render --every 5 --compressed --truth " + kSmall + " '" + d + "/u.pcd'").exit_code == 0);
  const unveil::PcdCloud c = unveil::read_pcd(d + "/f.pcd");
  const unveil::PcdCloud u = unveil::read_pcd(d + "/u.pcd");
  CHECK(u.cloud.width == 64);
  CHECK(u.cloud.height == 180);
  REQUIRE(u.cloud.size() * 5 == c.cloud.size());
  for (std::size_t k = 0; k < u.cloud.size(); ++k) {
    const auto& a = u.cloud.points[k];
    const auto& b = c.cloud.points[5 * k];
    REQUIRE(a.z == b.z);
    REQUIRE(a.label == b.label);
  }
  REQUIRE(test::run_unveil("render --ascii --intrinsics 91,91,64,36,128,72 '" + d + "/a.pcd'").exit_code == 0);
  CHECK(unveil::read_pcd(d + "/a.pcd").cloud.width == 128);
}

TEST_CASE("unveil render --invalid zero|nan, and - for stdout") {
  const std::string d = test::temp_dir();
  REQUIRE(test::run_unveil("render --intrinsics 227.5,227.5,160,90,320,180 --invalid nan '" + d + "/n.pcd'").exit_code == 0);
  REQUIRE(test::run_unveil("render --intrinsics 227.5,227.5,160,90,320,180 '" + d + "/z.pcd'").exit_code == 0);
  const auto n = unveil::read_pcd(d + "/n.pcd").cloud, z = unveil::read_pcd(d + "/z.pcd").cloud;
  REQUIRE(n.size() == z.size());
  long nan = 0, zero = 0;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const bool n_bad = std::isnan(n[i].x) && std::isnan(n[i].y) && std::isnan(n[i].z);
    const bool z_bad = z[i].x == 0 && z[i].y == 0 && z[i].z == 0;
    CHECK(n_bad == z_bad);
    CHECK_FALSE(std::isnan(z[i].z));
    nan += n_bad;
    zero += z_bad;
    if (!n_bad) CHECK(n[i].z == z[i].z);
  }
  CHECK(nan > 1000);
  CHECK(nan == zero);

  const auto r = test::run_unveil("render --intrinsics 227.5,227.5,160,90,320,180 --truth -");
  REQUIRE(r.exit_code == 0);
  const auto piped = unveil::parse_pcd(r.out, "<stdout>");
  CHECK(piped.cloud.width == 320);
  CHECK(piped.has_label);
}

TEST_CASE("unveil render: errors are one line naming the option") {
  const std::string d = test::temp_dir();
  auto err = [&](const std::string& args) {
    const auto r = test::run_unveil("render " + args + " '" + d + "/x.pcd'");
    CHECK(r.exit_code != 0);
    return r.err;
  };
  CHECK_THAT(err("--pose 1,2,3"), Catch::Contains("--pose"));
  CHECK_THAT(err("--invalid maybe"), Catch::Contains("--invalid: 'maybe' must be zero or nan"));
  CHECK_THAT(err("--look-at 0,0,1"), Catch::Contains("--look-at and --target go together"));
  CHECK_THAT(err("--noise -1"), Catch::Contains("noise_c = -1"));
  CHECK_THAT(err("--scene /nonexistent.yaml"), Catch::Contains("/nonexistent.yaml"));
  CHECK_THAT(err("--scene a.yaml --random-scene 2"), Catch::Contains("not both"));
  CHECK_THAT(err("--random-scene -3"), Catch::Contains("--random-scene"));
  CHECK_THAT(err("--range 1,0.5"), Catch::Contains("intrinsics.max_depth"));
}

TEST_CASE("unveil render --random-scene and --save-scene; bench-render") {
  const std::string d = test::temp_dir();
  const auto r = test::run_unveil("render --random-scene 4 --save-scene '" + d + "/s.yaml' --intrinsics 227.5,227.5,160,90,320,180 '" +
                                  d + "/a.pcd'");
  REQUIRE(r.exit_code == 0);
  const auto j = parse_json(r.out);
  CHECK(j["scene"] == "random:4");
  // The saved scene renders to the same frame.
  const auto r2 = test::run_unveil("render --scene '" + d + "/s.yaml' --intrinsics 227.5,227.5,160,90,320,180 '" + d + "/b.pcd'");
  REQUIRE(r2.exit_code == 0);
  CHECK(parse_json(r2.out)["visible_fraction"] == j["visible_fraction"]);
  CHECK(unveil::read_file_bytes(d + "/a.pcd") == unveil::read_file_bytes(d + "/b.pcd"));

  const auto b = test::run_unveil("bench-render --frames 20 --json");
  REQUIRE(b.exit_code == 0);
  const auto bj = parse_json(b.out);
  CHECK(bj["frames"] == 20);
  CHECK(bj["median_ms"].get<double>() > 0.0);
  CHECK(test::run_unveil("bench-render --frames 3").exit_code != 0);
}
