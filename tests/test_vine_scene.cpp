// The mock vine scene: defaults, YAML load / save, the seeded generator, wind.
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>

#include "support.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

using namespace unveil::sim;

namespace {

std::string error_of(const std::string& yaml) {
  try {
    parse_scene_yaml(yaml, "s.yaml");
  } catch (const unveil::Error& e) {
    return e.what();
  }
  return "";
}

const char* kMinimal =
    "stalk: {p0: [0, 0, 1.3], p1: [0, 0, 1.24], radius: 0.004}\n"
    "cluster: {top: [0, 0, 1.238]}\n";

}  // namespace

TEST_CASE("default scene: the paper's mock vine") {
  const VineScene s = default_scene();
  CHECK(s.validate().empty());
  CHECK(s.leaves.size() >= 10);
  CHECK(s.leaves.size() <= 30);
  CHECK(s.roi_radius == 0.4);
  CHECK(s.stalk.radius * 2 == Approx(0.008));
  CHECK((s.stalk.p1_world - s.stalk.p0_world).norm() == Approx(0.06).margin(0.005));
  CHECK(s.stalk.color.r > 150);
  CHECK(s.stalk.color.g < 60);
  const auto berries = s.cluster.berry_centers_world();
  CHECK(berries.size() >= 20);
  CHECK(berries.size() <= 99);
  for (std::size_t i = 0; i < berries.size(); ++i)
    for (std::size_t j = i + 1; j < berries.size(); ++j)
      REQUIRE((berries[i] - berries[j]).norm() >= 1.75 * s.cluster.berry_radius - 1e-12);
  // Purple: red and blue above green (a trap for a plain red threshold).
  CHECK(s.cluster.color.r > s.cluster.color.g);
  CHECK(s.cluster.color.b > s.cluster.color.g);
  // ROI centre below the stalk, inside the cluster's cone height.
  const Eigen::Vector3d roi = s.roi_center_world();
  CHECK(roi.z() < s.stalk.p1_world.z());
  CHECK(roi.z() > s.stalk.p1_world.z() - s.cluster.length);
  // The approach starts beyond 0.5 m from the stalk.
  CHECK((s.T_world_cam_start().translation() - s.stalk_center_world()).norm() > 0.5);
}

TEST_CASE("data/vine/scene.yaml is the built-in default scene") {
  const VineScene file = load_scene_yaml(test::source_path("data/vine/scene.yaml"));
  CHECK(scene_to_yaml(file) == scene_to_yaml(default_scene()));
}

TEST_CASE("scene YAML round trip and seeded generator") {
  for (std::uint64_t seed : {1u, 2u, 3u, 17u}) {
    const VineScene s = random_scene(seed);
    INFO("seed " << seed);
    REQUIRE(s.validate().empty());
    CHECK(s.leaves.size() >= 10);
    CHECK(s.leaves.size() <= 30);
    const std::string y = scene_to_yaml(s);
    CHECK(scene_to_yaml(parse_scene_yaml(y, "rt")) == y);
    CHECK(scene_to_yaml(random_scene(seed)) == y);  // deterministic
    // Leaves partly occlude the stalk from the approach start.
    RenderParams rp;
    rp.noise_c = 0;
    rp.intrinsics = Intrinsics{227.5, 227.5, 160, 90, 320, 180};
    VirtualRealSense cam(s, rp);
    const GroundTruth g = cam.truth(s.T_world_cam_start());
    CHECK(g.stalk_pixels_unoccluded > 0);
    CHECK(g.visible_fraction > 0.0);
    CHECK(g.visible_fraction < 1.0);
  }
  CHECK(scene_to_yaml(random_scene(1)) != scene_to_yaml(random_scene(2)));
}

TEST_CASE("scene YAML errors name the key") {
  CHECK(error_of(kMinimal).empty());
  CHECK_THAT(error_of("stalk: {p0: [0, 0, 1], p1: [0, 0, 0.9], radius: 0.004, colour: [1, 2, 3]}\n"),
             Catch::Contains("s.yaml: stalk.colour: unknown key"));
  CHECK_THAT(error_of("cluster: {top: [0, 0, 1]}\n"), Catch::Contains("missing key 'stalk'"));
  CHECK_THAT(error_of(std::string(kMinimal) + "roi_radius: -1\n"), Catch::Contains("roi_radius = -1"));
  CHECK_THAT(error_of(std::string(kMinimal) + "leaves:\n  - {base: [0, 0, 1], stem: [0, 0.1, 0], axis: [0, 0, -1], normal: [0, 1]," +
                      " length: 0.1, width: 0.1}\n"),
             Catch::Contains("leaves[0].normal: expected a list of 3 numbers"));
  CHECK_THAT(error_of(std::string(kMinimal) + "leaves:\n  - {base: [0, 0, 1], stem: [0, 0.1, 0], axis: [0, 0, -1], normal: [0, 0, 2]," +
                      " length: 0.1, width: 0.1}\n"),
             Catch::Contains("leaves[0].normal = [0, 0, 2]: must not be parallel to axis"));
  CHECK_THAT(error_of(std::string(kMinimal) + "leaves:\n  - {base: [0, 0, 1], stem: [0, 0.1, 0], axis: [0, 0, -1], normal: [0, 1, 0]," +
                      " length: 0.1, width: x}\n"),
             Catch::Contains("leaves[0].width: 'x' is not a number"));
  CHECK_THAT(error_of(std::string(kMinimal) + "wind: {amplitude: 2}\n"), Catch::Contains("wind.amplitude = 2"));
  CHECK_THAT(error_of(std::string(kMinimal) + "canes:\n  - {p0: [0, 0, 1], p1: [1, 0, 1], radius: 0.01, color: [300, 0, 0]}\n"),
             Catch::Contains("canes[0].color[0]: 300 is not in 0-255"));
  CHECK_THAT(error_of("stalk: [1, 2\n"), Catch::Contains("s.yaml: malformed YAML"));
  CHECK_THAT(error_of(std::string(kMinimal) + "approach_start: {pose: [0, 0, 0]}\n"),
             Catch::Contains("approach_start.pose: expected a list of 6 numbers"));
}

TEST_CASE("wind: a deterministic sway of the leaves about their stem bases") {
  const VineScene s = default_scene();
  const Leaf& l = s.leaves.front();
  const Leaf a = leaf_at_time(l, s.wind, 1.3), b = leaf_at_time(l, s.wind, 1.3), c = leaf_at_time(l, s.wind, 2.1);
  CHECK(a.stem_world == b.stem_world);
  CHECK(a.normal_world == b.normal_world);
  CHECK((a.normal_world - c.normal_world).norm() > 1e-3);
  CHECK(a.base_world == l.base_world);  // the stem base stays on the cane
  CHECK(a.stem_world.norm() == Approx(l.stem_world.norm()));
  Wind still = s.wind;
  still.amplitude = 0;
  CHECK(leaf_at_time(l, still, 5.0).normal_world == l.normal_world);
  // One period later, the same pose.
  const Leaf d = leaf_at_time(l, s.wind, 1.3 + 100.0 / s.wind.frequency);
  CHECK((d.normal_world - a.normal_world).norm() < 1e-3 + 1e-6);
}

TEST_CASE("scene YAML: a berry count beyond the valid range is refused before the berries are packed") {
  // Without approach_start the start is placed from the ROI centre, i.e. from the berry packing,
  // whose cost grows like berries^2: the count must be checked first (tests/fuzz/findings).
  const std::string text =
      "stalk: {p0: [0, 0, 1.288], p1: [0.003, 0, 1.2281], radius: 0.004}\n"
      "cluster: {top: [0.003, 0, 1.23], berries: 100000, berry_radius: 0.0001}\n";
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH(parse_scene_yaml(text, "big.yaml"), Catch::Contains("big.yaml") && Catch::Contains("cluster.berries"));
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 0.5);
}

TEST_CASE("scene YAML: errors quoting user text stay on one line", "[sim][vine]") {
  // The fuzzers' reproducer (a control byte in a key) and hand-made keys and values with newlines.
  const std::string texts[] = {test::read_file(test::source_path("tests/fuzz/regressions/scene_yaml_newline_in_error.yaml")),
                               "cluster:\n  \"ber\\nries\": 3\n", "cluster:\n  berries: \"3\\n4\"\n",
                               "roi_radius: \"0.4\\n\\u0001\"\n"};
  for (const std::string& text : texts) {
    std::string message;
    try {
      unveil::sim::parse_scene_yaml(text, "s.yaml");
    } catch (const unveil::Error& e) {
      message = e.what();
    }
    INFO(message);
    REQUIRE(!message.empty());
    CHECK(message.rfind("s.yaml: ", 0) == 0);
    CHECK(message.find('\n') == std::string::npos);
  }
}
