// The committed frames of data/vine/: what they hold, and that data/vine/regenerate.sh reproduces them.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "support.hpp"
#include "unveil/io/pcd.hpp"

namespace {

const char* kFrames[] = {"frame_0_start", "frame_1_d045", "frame_2_d038", "frame_3_d032", "frame_4_unveiled"};

nlohmann::json load_json(const std::string& path) { return nlohmann::json::parse(unveil::read_file_bytes(path)); }

}  // namespace

TEST_CASE("data/vine fixtures: an approach from beyond 0.5 m to an unveiled stalk") {
  for (const char* name : kFrames) {
    INFO(name);
    const std::string pcd = test::source_path(std::string("data/vine/") + name + ".pcd");
    CHECK(std::filesystem::file_size(pcd) < 700 * 1024);
    const std::string bytes = unveil::read_file_bytes(pcd);
    CHECK(bytes.find("DATA binary_compressed") != std::string::npos);
    const unveil::PcdCloud c = unveil::parse_pcd(bytes, pcd);
    CHECK(c.has_label);
    CHECK(c.has_rgb);
    CHECK(c.cloud.width == 256);  // 1280 / 5: every 5th point of the organized frame
    CHECK(c.cloud.height == 720);
    const auto j = load_json(test::source_path(std::string("data/vine/") + name + ".json"));
    long stalk = 0;
    for (const auto& p : c.cloud.points) stalk += p.label == 1 && p.z != 0.0f;
    CHECK(stalk == j["stalk_points"].get<long>());
    CHECK(j["roi_radius"] == 0.4);
  }
  const auto start = load_json(test::source_path("data/vine/frame_0_start.json"));
  CHECK(start["distance_to_stalk"].get<double>() > 0.5);
  CHECK(start["visible_fraction"].get<double>() > 0.0);
  CHECK(start["visible_fraction"].get<double>() < 0.9);
  for (const char* name : {"frame_1_d045", "frame_2_d038", "frame_3_d032"}) {
    INFO(name);
    const auto j = load_json(test::source_path(std::string("data/vine/") + name + ".json"));
    CHECK(j["distance_to_stalk"].get<double>() >= 0.3);
    CHECK(j["distance_to_stalk"].get<double>() <= 0.5);
    CHECK(j["visible_fraction"].get<double>() > 0.05);
    CHECK(j["visible_fraction"].get<double>() < 0.8);
  }
  const auto last = load_json(test::source_path("data/vine/frame_4_unveiled.json"));
  CHECK(last["visible_fraction"].get<double>() > 0.9);
}

TEST_CASE("data/vine/regenerate.sh reproduces the committed fixtures") {
  const std::string d = test::temp_dir();
  const auto r = test::run_shell("sh '" + test::source_path("data/vine/regenerate.sh") + "' \"$UNVEIL\" '" + d + "'");
  REQUIRE(r.exit_code == 0);
  for (const char* name : kFrames) {
    INFO(name);
    const auto fresh = unveil::read_pcd(d + "/" + name + ".pcd");
    const auto committed = unveil::read_pcd(test::source_path(std::string("data/vine/") + name + ".pcd"));
    REQUIRE(fresh.cloud.width == committed.cloud.width);
    REQUIRE(fresh.cloud.height == committed.cloud.height);
    long off = 0;
    for (std::size_t i = 0; i < fresh.cloud.size(); ++i) {
      const auto& a = fresh.cloud.points[i];
      const auto& b = committed.cloud.points[i];
      const bool same = std::abs(a.x - b.x) <= 1e-6f && std::abs(a.y - b.y) <= 1e-6f && std::abs(a.z - b.z) <= 1e-6f &&
                        a.rgba == b.rgba && a.label == b.label;
      off += !same;
    }
    CHECK(off == 0);
    auto jf = load_json(d + "/" + name + ".json");
    auto jc = load_json(test::source_path(std::string("data/vine/") + name + ".json"));
    jf.erase("ms");
    jc.erase("ms");
    CHECK(jf.dump() == jc.dump());
  }
}
