// `unveil velocity`: the control law from a labeled PCD, as a user runs it.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <random>

#include "oracle.hpp"
#include "support.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/io/pcd.hpp"

using json = nlohmann::json;
using V3 = Eigen::Vector3d;

namespace {
const std::string kCanned = "\"" + test::source_path("data/canned/stalk_behind_leaf.pcd") + "\"";

unveil::Twist twist_of(const json& j) {
  unveil::Twist t;
  for (int a = 0; a < 6; ++a) t(a) = j.at(a).get<double>();
  return t;
}

// A random labeled cloud written as a PCD; returns the points as the file stores them (float).
struct Written { unveil::Points ooi, obs; };
Written write_random_cloud(std::mt19937& rng, const std::string& path, unveil::PcdFormat fmt, std::size_t n, std::size_t m) {
  unveil::Cloud c;
  Written w;
  auto add = [&](const unveil::Points& pts, std::uint32_t label, unveil::Points& out) {
    for (const auto& p : pts) {
      // Rounded to float through volatile: GCC 12 at -O2/-O3 otherwise forwards the unrounded
      // double from `q.x = float(...)` to the read of q.x below (seen here), and `out` would not
      // hold what the file holds.
      volatile float fx = static_cast<float>(p.x()), fy = static_cast<float>(p.y()), fz = static_cast<float>(p.z());
      unveil::Point q;
      q.x = fx;
      q.y = fy;
      q.z = fz;
      q.r = 200; q.g = 10; q.b = 10; q.a = 255;
      q.label = label;
      c.push_back(q);
      out.emplace_back(double(fx), double(fy), double(fz));
    }
  };
  add(test::random_points(rng, n, V3(-0.05, -0.05, 0.9), V3(0.05, 0.05, 1.1)), 1, w.ooi);
  add(test::random_points(rng, m, V3(-0.1, -0.1, 0.3), V3(0.1, 0.1, 1.0)), 0, w.obs);
  unveil::write_pcd(path, c, true, true, fmt);
  return w;
}
}  // namespace

TEST_CASE("unveil velocity prints one JSON object with the twists and counts", "[cli][velocity]") {
  const auto r = test::run_unveil("velocity " + kCanned + " --roi 0,0,0.5");
  REQUIRE(r.exit_code == 0);
  const json j = json::parse(r.out);
  for (const char* key : {"v_c1", "v_c2", "u_c"}) {
    REQUIRE(j.at(key).is_array());
    CHECK(j.at(key).size() == 6);
  }
  CHECK(j.at("n").get<int>() > 0);
  CHECK(j.at("m").get<int>() > 0);
  CHECK(j.at("pairs").get<int>() > 0);
  // the leaf is to the left (-x) of the stalk: v_c2 moves the camera right (+x) to look around it
  CHECK(j.at("v_c2").at(0).get<double>() > 0);
  // ROI 0.5 m ahead with r = 0.4: v_c1 = k_p (0.25 - 0.16) p_r, no rotation
  CHECK(j.at("v_c1").at(2).get<double>() == Approx(5 * 0.09 * 0.5));
  CHECK(twist_of(j.at("u_c")) == twist_of(j.at("v_c1")) + twist_of(j.at("v_c2")));
}

TEST_CASE("unveil velocity agrees with the independent oracle on random clouds and parameters", "[cli][velocity][oracle]") {
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::string dir = test::temp_dir();
  const unveil::PcdFormat fmts[] = {unveil::PcdFormat::ascii, unveil::PcdFormat::binary, unveil::PcdFormat::binary_compressed};
  for (int trial = 0; trial < 12; ++trial) {
    const std::string path = dir + "/c" + std::to_string(trial) + ".pcd";
    const Written w = write_random_cloud(rng, path, fmts[trial % 3], 1 + trial * 20, 50 + trial * 15);
    unveil::ControlParams p;
    p.d_c = 0.0005 + 0.005 * u(rng);
    p.d_0 = 0.005 + 0.05 * u(rng);
    p.k = 0.01 + u(rng);
    p.k_p = 1 + 5 * u(rng);
    p.k_o = 1 + 5 * u(rng);
    p.roi_radius = 0.1 + u(rng);
    const V3 p_r(u(rng) - 0.5, u(rng) - 0.5, 0.5 + u(rng));
    char args[512];
    std::snprintf(args, sizeof args, " --roi %.17g,%.17g,%.17g --dc %.17g --d0 %.17g --k %.17g --kp %.17g --ko %.17g --radius %.17g",
                  p_r.x(), p_r.y(), p_r.z(), p.d_c, p.d_0, p.k, p.k_p, p.k_o, p.roi_radius);
    const auto r = trial % 2 ? test::run_unveil("velocity '" + path + "'" + args)
                             : test::run_unveil("velocity -" + std::string(args), test::read_file(path));
    REQUIRE(r.exit_code == 0);
    const json j = json::parse(r.out);
    const auto ref2 = oracle::v_c2(w.ooi, w.obs, p);
    const auto lib2 = unveil::unveil_velocity_brute(w.ooi, w.obs, p);
    const auto back = unveil::split_by_label(unveil::read_pcd(path).cloud);
    const auto lib3 = unveil::unveil_velocity_brute(back.ooi, back.obstacles, p);
    INFO("file vs written " << (lib3.v_c2 - lib2.v_c2).norm() / ref2.v.norm());
    INFO(args);
    INFO("trial " << trial << ": library vs oracle " << (lib2.v_c2 - ref2.v).norm() / ref2.v.norm() << " pairs " << lib2.pairs << "/" << ref2.pairs << ", tool vs library " << (twist_of(j.at("v_c2")) - lib2.v_c2).norm() / ref2.v.norm());
    const unveil::Twist ref1 = oracle::v_c1(p_r, p);
    CHECK(j.at("n").get<std::size_t>() == ref2.n);
    CHECK(j.at("m").get<std::size_t>() == ref2.m);
    CHECK(j.at("pairs").get<std::size_t>() == ref2.pairs);
    const unveil::Twist v2 = twist_of(j.at("v_c2")), v1 = twist_of(j.at("v_c1"));
    CHECK((v1 - ref1).norm() <= 1e-12 * ref1.norm());
    if (ref2.pairs > 0) CHECK((v2 - ref2.v).norm() <= 1e-9 * ref2.v.norm());
    else CHECK(v2.isZero(0));
  }
}

TEST_CASE("unveil velocity reads a YAML config and the command line wins over it", "[cli][velocity][config]") {
  const std::string dir = test::temp_dir();
  test::write_text(dir + "/c.yaml", "roi: [0, 0, 2]\nk_p: 1\nroi_radius: 1\n");
  const auto from_file = test::run_unveil("velocity " + kCanned + " --config '" + dir + "/c.yaml'");
  REQUIRE(from_file.exit_code == 0);
  CHECK(json::parse(from_file.out).at("v_c1").at(2).get<double>() == Approx(1 * (4.0 - 1.0) * 2.0));
  const auto overridden = test::run_unveil("velocity " + kCanned + " --config '" + dir + "/c.yaml' --kp 2 --roi 0,0,3");
  REQUIRE(overridden.exit_code == 0);
  CHECK(json::parse(overridden.out).at("v_c1").at(2).get<double>() == Approx(2 * (9.0 - 1.0) * 3.0));
}

TEST_CASE("unveil velocity reads every PCD data kind alike", "[cli][velocity][pcd]") {
  const std::string dir = test::temp_dir();
  const unveil::PcdCloud canned = unveil::read_pcd(test::source_path("data/canned/stalk_behind_leaf.pcd"));
  std::string outputs[3];
  int i = 0;
  for (auto fmt : {unveil::PcdFormat::ascii, unveil::PcdFormat::binary, unveil::PcdFormat::binary_compressed}) {
    const std::string path = dir + "/f" + std::to_string(i) + ".pcd";
    unveil::write_pcd(path, canned.cloud, true, true, fmt);
    const auto r = test::run_unveil("velocity '" + path + "' --roi 0.01,0.02,0.5");
    REQUIRE(r.exit_code == 0);
    outputs[i++] = r.out;
  }
  CHECK(outputs[0] == outputs[1]);
  CHECK(outputs[1] == outputs[2]);
}

TEST_CASE("unveil velocity reports bad input on one stderr line, with nothing on stdout", "[cli][velocity][errors]") {
  const std::string dir = test::temp_dir();
  test::write_text(dir + "/nolabel.pcd",
                   "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 1\n");
  test::write_text(dir + "/empty.pcd", "");
  test::write_text(dir + "/garbage.pcd", std::string("\x01\x02\xff\xfe garbage \x00\x10", 15));
  test::write_text(dir + "/bad.yaml", "d_q: 1\n");
  struct Case { std::string args; std::string needle; };
  const Case cases[] = {
      {"velocity '" + dir + "/missing.pcd' --roi 0,0,1", "missing.pcd"},
      {"velocity '" + dir + "/nolabel.pcd' --roi 0,0,1", "label"},
      {"velocity '" + dir + "/empty.pcd' --roi 0,0,1", "empty"},
      {"velocity '" + dir + "/garbage.pcd' --roi 0,0,1", "garbage.pcd"},
      {"velocity " + kCanned + " --roi 0,0", "--roi"},
      {"velocity " + kCanned + " --roi a,b,c", "--roi"},
      {"velocity " + kCanned, "--roi"},
      {"velocity " + kCanned + " --roi 0,0,1 --d0 -1", "d_0"},
      {"velocity " + kCanned + " --roi 0,0,1 --dc 0", "d_c"},
      {"velocity " + kCanned + " --roi 0,0,1 --k nan", "k = nan"},
      {"velocity " + kCanned + " --roi 0,0,1 --config '" + dir + "/bad.yaml'", "d_q"},
      {"velocity " + kCanned + " --roi 0,0,1 --config '" + dir + "/none.yaml'", "none.yaml"},
  };
  for (const Case& c : cases) {
    INFO(c.args);
    const auto r = test::run_unveil(c.args);
    CHECK(r.exit_code != 0);
    CHECK(r.out.empty());
    CHECK(r.err.find(c.needle) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  }
}

TEST_CASE("unveil velocity --help shows every default", "[cli][velocity]") {
  const auto r = test::run_unveil("velocity --help");
  CHECK(r.exit_code == 0);
  for (const char* s : {"--dc", "0.001", "--d0", "0.01", "--k ", "0.05", "--kp", "--ko", "--radius", "0.4", "--r-hat-min", "--lever-min", "--config"})
    CHECK(r.out.find(s) != std::string::npos);
}
