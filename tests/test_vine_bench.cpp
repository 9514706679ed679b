// `unveil vine-bench` and lib/include/unveil/sim/vine_bench.hpp: the same results for any --jobs,
// shard CSVs that concatenate to the whole run's, per-scene flags that follow their definitions,
// last-second camera speeds against the joint rates through the camera Jacobian, the ceiling's
// search against its definition, one-line errors on bad input, and a camera at a joint limit
// that settles with limit_resolve, a camera parked at its view that stops turning with
// limit_avoid_park, and the hold's servo gain of the sweep file.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support.hpp"
#include "unveil/io/config.hpp"
#include "unveil/robot/stepper.hpp"
#include "unveil/robot/ur5e.hpp"
#include "unveil/sim/paper_sim.hpp"
#include "unveil/sim/vine_bench.hpp"

using namespace unveil;
using namespace unveil::sim;
namespace fs = std::filesystem;

namespace {

/// The bench's scene `seed` with data/config/persistent-sweep.yaml changed by `first`, then by
/// `second`; `params` gets the parameters of the second run.
std::pair<VineBenchScene, VineBenchScene> sweep_scene_two(std::uint64_t seed,
                                                          const std::function<void(PersistentParams&)>& first,
                                                          const std::function<void(PersistentParams&)>& second,
                                                          VineBenchParams& params) {
  params = VineBenchParams{};
  params.controller = VineController::persistent;
  ControlParams unused;
  apply_control_yaml(test::source_path("data/config/persistent-sweep.yaml"), unused, nullptr, &params.persistent);
  const PersistentParams file = params.persistent;
  first(params.persistent);
  VineBenchScene a = run_vine_bench_scene(seed, params);
  params.persistent = file;
  second(params.persistent);
  return {std::move(a), run_vine_bench_scene(seed, params)};
}

/// The same with the sweep file's switch `flag` off (first) and on (second).
std::pair<VineBenchScene, VineBenchScene> sweep_scene_off_on(std::uint64_t seed, bool PersistentParams::*flag,
                                                             VineBenchParams& params) {
  return sweep_scene_two(
      seed, [flag](PersistentParams& q) { q.*flag = false; }, [flag](PersistentParams& q) { q.*flag = true; }, params);
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, sep)) out.push_back(cell);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream is(text);
  for (std::string l; std::getline(is, l);) out.push_back(l);
  return out;
}

/// The CSV without its last column (wall_s, which differs between runs).
std::string without_wall(const std::string& csv) {
  std::string out;
  for (const std::string& l : lines_of(csv)) out += l.substr(0, l.rfind(',')) + "\n";
  return out;
}

std::vector<std::map<std::string, std::string>> csv_rows(const std::string& csv) {
  const auto ls = lines_of(csv);
  REQUIRE(!ls.empty());
  const auto header = split(ls[0], ',');
  std::vector<std::map<std::string, std::string>> rows;
  for (std::size_t k = 1; k < ls.size(); ++k) {
    const auto cells = split(ls[k], ',');
    REQUIRE(cells.size() == header.size());
    std::map<std::string, std::string> row;
    for (std::size_t c = 0; c < cells.size(); ++c) row[header[c]] = cells[c];
    rows.push_back(row);
  }
  return rows;
}

double num(const std::map<std::string, std::string>& row, const std::string& key) {
  REQUIRE(row.count(key) == 1);
  return std::stod(row.at(key));
}
bool flag(const std::map<std::string, std::string>& row, const std::string& key) {
  REQUIRE(row.count(key) == 1);
  REQUIRE((row.at(key) == "0" || row.at(key) == "1"));
  return row.at(key) == "1";
}

nlohmann::json without_run_fields(nlohmann::json j) {
  j.erase("wall_s");
  j.erase("jobs");
  return j;
}

}  // namespace

TEST_CASE("vine-bench: --jobs does not change the results, shard CSVs concatenate, flags follow their definitions",
          "[vine-bench]") {
  const std::string base = test::temp_dir();
  const std::string common = "vine-bench --scenes 3 --first 101 --duration 1 --controller paper --json --quiet";
  const auto one = test::run_unveil(common + " --jobs 1 --no-figures --out '" + base + "/one'");
  INFO(one.err);
  REQUIRE(one.exit_code == 0);
  const auto two = test::run_unveil(common + " --jobs 2 --out '" + base + "/two'");
  INFO(two.err);
  REQUIRE(two.exit_code == 0);
  const auto j1 = nlohmann::json::parse(one.out), j2 = nlohmann::json::parse(two.out);
  CHECK(j1.at("jobs") == 1);
  CHECK(j2.at("jobs") == 2);
  CHECK(without_run_fields(j1).dump() == without_run_fields(j2).dump());
  for (const char* key : {"scenes", "first", "controller", "latency_ms", "duration_s", "unveiled_rate",
                          "unveiled_rate_ci95", "lost_rate", "lost_rate_ci95", "settled_rate",
                          "on_boundary_centred_rate", "final_visible_mean", "final_visible_min",
                          "min_obstacle_clearance_m", "limits_ok", "wall_s", "jobs", "shard"})
    CHECK(j1.contains(key));
  CHECK(j1.at("scenes") == 3);
  CHECK(j1.at("latency_ms") == 50.0);
  CHECK(j1.at("controller") == "paper");
  const std::string csv1 = test::read_file(base + "/one/scenes.csv");
  const std::string vis1 = test::read_file(base + "/one/visible.csv");
  CHECK(without_wall(csv1) == without_wall(test::read_file(base + "/two/scenes.csv")));
  CHECK(vis1 == test::read_file(base + "/two/visible.csv"));
  CHECK(nlohmann::json::parse(test::read_file(base + "/one/summary.json")).at("unveiled_rate") == j1.at("unveiled_rate"));
  // The figures: written when this machine has matplotlib, else skipped with a note.
  if (two.err.find("no Python 3 with matplotlib") == std::string::npos) {
    CHECK(fs::exists(base + "/two/final_visible_hist.png"));
    CHECK(fs::exists(base + "/two/visible_over_time.png"));
  }

  // Shards 1/2 (header + scene 101) and 2/2 (scenes 102, 103) concatenate to the whole run.
  std::string cat_csv, cat_vis;
  for (int i = 1; i <= 2; ++i) {
    const std::string dir = base + "/shard" + std::to_string(i);
    const auto r = test::run_unveil(common + " --no-figures --shard " + std::to_string(i) + "/2 --out '" + dir + "'");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(nlohmann::json::parse(r.out).at("shard") == std::to_string(i) + "/2");
    cat_csv += test::read_file(dir + "/scenes.csv");
    cat_vis += test::read_file(dir + "/visible.csv");
  }
  CHECK(without_wall(cat_csv) == without_wall(csv1));
  CHECK(cat_vis == vis1);

  // Every flag against its definition, from the row's own values; the aggregates from the rows.
  const auto rows = csv_rows(csv1);
  REQUIRE(rows.size() == 3);
  int unveiled = 0, lost = 0, settled = 0, centred = 0;
  double vis_sum = 0.0, vis_min = 2.0, clearance = 1e9;
  bool limits = true;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto& r = rows[k];
    INFO("scene " << r.at("seed"));
    CHECK(r.at("seed") == std::to_string(101 + k));
    const double fin = num(r, "final_visible"), dist = num(r, "final_distance_m"), rr = num(r, "roi_radius_m");
    const bool detected = num(r, "time_detection_s") >= 0.0;
    CHECK(flag(r, "detected") == detected);
    CHECK(flag(r, "unveiled") == (fin >= 0.9));
    CHECK(flag(r, "lost") == (detected && fin < 0.05));
    CHECK(flag(r, "settled") == (num(r, "last_second_linear_m_s") < 0.01 && num(r, "last_second_angular_rad_s") < 0.05));
    CHECK(flag(r, "on_boundary_centred") ==
          (dist >= rr - 0.1 && dist <= rr + 0.005 && num(r, "final_theta_rad") < 0.05));
    CHECK(flag(r, "limits_ok") == (num(r, "max_joint_speed_ratio") <= 1.0 + 1e-9 && num(r, "min_limit_margin_rad") >= 0.0));
    CHECK(num(r, "frames") == 15);  // 1 s at 15 fps: frames at 0, 1/15, ..., 14/15 s
    // The D435 reads nothing nearer than its 0.1 m minimum depth, so neither can the clearance.
    CHECK(num(r, "min_obstacle_clearance_m") >= 0.1);
    unveiled += flag(r, "unveiled") ? 1 : 0;
    lost += flag(r, "lost") ? 1 : 0;
    settled += flag(r, "settled") ? 1 : 0;
    centred += flag(r, "on_boundary_centred") ? 1 : 0;
    vis_sum += fin;
    vis_min = std::min(vis_min, fin);
    clearance = std::min(clearance, num(r, "min_obstacle_clearance_m"));
    limits = limits && flag(r, "limits_ok");
  }
  CHECK(j1.at("unveiled_rate").get<double>() == unveiled / 3.0);
  CHECK(j1.at("lost_rate").get<double>() == lost / 3.0);
  CHECK(j1.at("settled_rate").get<double>() == settled / 3.0);
  CHECK(j1.at("on_boundary_centred_rate").get<double>() == centred / 3.0);
  CHECK(j1.at("final_visible_mean").get<double>() == Approx(vis_sum / 3.0).epsilon(1e-12));
  CHECK(j1.at("final_visible_min").get<double>() == vis_min);
  CHECK(j1.at("min_obstacle_clearance_m").get<double>() == Approx(clearance).epsilon(1e-15));
  CHECK(j1.at("limits_ok").get<bool>() == limits);
  const auto ci = wilson_interval(static_cast<std::size_t>(unveiled), 3);
  CHECK(j1.at("unveiled_rate_ci95").at(0).get<double>() == ci.first);
  CHECK(j1.at("unveiled_rate_ci95").at(1).get<double>() == ci.second);
  // visible.csv: one row per frame of each scene, in scene order.
  const auto vrows = csv_rows(vis1);
  CHECK(vrows.size() == 3 * 15);
  CHECK(vrows.front().at("seed") == "101");
  CHECK(vrows.back().at("seed") == "103");
}

TEST_CASE("vine-bench: the flags at their thresholds", "[vine-bench]") {
  const VineBenchThresholds th;
  VineBenchScene s;
  s.roi_radius_m = 0.4;
  s.final_distance_m = 0.405;
  s.final_theta_rad = 0.0499;
  s.final_visible_fraction = 0.9;
  s.time_detection_s = -1.0;
  s.last_second_linear_m_s = 0.00999;
  s.last_second_angular_rad_s = 0.0499;
  vine_bench_flags(s, th);
  CHECK(s.unveiled);
  CHECK_FALSE(s.detected);
  CHECK(s.settled);
  CHECK(s.on_boundary_centred);
  s.final_visible_fraction = 0.0;
  vine_bench_flags(s, th);
  CHECK_FALSE(s.lost);  // never detected: not lost
  s.time_detection_s = 0.0;
  vine_bench_flags(s, th);
  CHECK(s.lost);
  s.final_visible_fraction = 0.05;
  s.final_distance_m = 0.3001;
  s.last_second_angular_rad_s = 0.05;
  vine_bench_flags(s, th);
  CHECK_FALSE(s.lost);
  CHECK(s.on_boundary_centred);
  CHECK_FALSE(s.settled);
  s.final_distance_m = 0.2998;
  vine_bench_flags(s, th);
  CHECK_FALSE(s.on_boundary_centred);
  s.final_distance_m = 0.4051;
  vine_bench_flags(s, th);
  CHECK_FALSE(s.on_boundary_centred);
}

namespace {
/// The camera body twist at every cycle from the joint rates through the camera Jacobian, and
/// the obstacle clearance, computed here from the loop's records.
struct Oracle : VineLoopObserver {
  Ur5e arm;
  double window_start = 0.0;
  double max_v = 0.0, max_w = 0.0, clearance = 1e9;
  long frames = 0;
  void on_cycle(const CycleRecord& c) override {
    if (c.t < window_start - 1e-9) return;
    const Twist u = arm.jacobian_cam(c.q) * c.qdot;
    max_v = std::max(max_v, u.head<3>().norm());
    max_w = std::max(max_w, u.tail<3>().norm());
  }
  void on_frame(const FrameRecord& f) override {
    ++frames;
    for (const Point& p : f.frame->points)
      if (is_valid(p) && p.label != kOoiLabel) clearance = std::min(clearance, static_cast<double>(p.getVector3fMap().norm()));
  }
};
}  // namespace

TEST_CASE("vine-bench: last-second camera speeds match J_cam(q) q_dot, clearance and visible series the frames",
          "[vine-bench]") {
  VineBenchParams p;
  p.duration_s = 1.2;  // the window is then [0.2 s, 1.2 s]: the approach, fast
  const std::uint64_t seed = 102;
  const VineBenchScene s = run_vine_bench_scene(seed, p);
  Oracle o;
  o.window_start = p.duration_s - 1.0;
  const VineSummary sum = run_vine_loop(random_scene(seed), p.loop_config(), &o);
  // Pose differences over 2 ms (the mean speed over the cycle) against the speed at the cycle's
  // start: equal to first order in dt.
  CHECK(o.max_v > 0.05);  // moving, so the comparison is not of zeros
  CHECK(s.last_second_linear_m_s == Approx(o.max_v).epsilon(0.02));
  CHECK(s.last_second_angular_rad_s == Approx(o.max_w).epsilon(0.02).margin(1e-4));
  CHECK(s.min_obstacle_clearance_m == Approx(o.clearance).epsilon(1e-6));
  CHECK(s.visible.size() == static_cast<std::size_t>(o.frames));
  CHECK(s.final_visible_fraction == sum.final_visible_fraction);
  CHECK(s.final_distance_m == sum.final_distance_m);
  CHECK_FALSE(s.settled);
}

TEST_CASE("vine-bench: ceiling candidates and the best reachable view", "[vine-bench]") {
  const VineScene scene = random_scene(7);
  const auto all = vine_ceiling_candidates(scene, 1e9);  // no range limit: the whole grid
  REQUIRE(scene.roi_radius >= 0.4);
  CHECK(all.size() == 310);
  const Eigen::Vector3d c = scene.roi_center_world();
  const Eigen::Vector3d a = (scene.T_world_cam_start().translation() - c).normalized();
  for (const auto& T : all) {
    const Eigen::Vector3d d = T.translation() - c;
    REQUIRE(d.norm() >= 0.2 - 1e-9);
    REQUIRE(d.norm() <= 0.4 + 1e-9);
    REQUIRE(d.dot(a) >= -1e-9);  // the hemisphere facing the approach start
    // Looking at the ROI centre: the optical axis (camera z) points from the eye to c.
    REQUIRE((T.linear().col(2) - (-d.normalized())).norm() < 1e-9);
  }
  const auto in_range = vine_ceiling_candidates(scene, 0.5);
  CHECK(in_range.size() >= 200);
  for (const auto& T : in_range) REQUIRE((T.translation() - scene.stalk_center_world()).norm() <= 0.5);

  // A 160x90 truth camera (the D435's field of view, 8x coarser) keeps the test short; the search
  // is the same at any resolution.
  VineLoopConfig cfg;
  Intrinsics& in = cfg.render.intrinsics;
  in.fx /= 8;
  in.fy /= 8;
  in.cx /= 8;
  in.cy /= 8;
  in.width /= 8;
  in.height /= 8;
  const VineCeiling best = vine_ceiling(scene, cfg, 0.0);
  CHECK(best.candidates == static_cast<int>(in_range.size()));
  REQUIRE(best.reachable);
  CHECK(best.visible_fraction > 0.0);
  // Its fraction is that of its own view, and every candidate that shows more is unreachable.
  VirtualRealSense cam(scene, cfg.render);
  CHECK(cam.truth(best.T_world_cam).visible_fraction == best.visible_fraction);
  const Ur5e arm(cfg.T_flange_cam);
  int better = 0;
  for (const auto& T : in_range) {
    if (cam.truth(T).visible_fraction <= best.visible_fraction) continue;
    ++better;
    CHECK_THROWS(solve_camera_ik(arm, cfg.T_world_base.inverse() * T, cfg.loop.stepper));
  }
  CHECK(best.ik_solves >= better + 1);
  CHECK_NOTHROW(solve_camera_ik(arm, cfg.T_world_base.inverse() * best.T_world_cam, cfg.loop.stepper));
}

TEST_CASE("vine-bench: --config sets the loop's gains and the persistent-unveil parameters", "[vine-bench]") {
  const std::string dir = test::temp_dir();
  test::write_text(dir + "/slow.yaml", "k_p: 1.0\n");
  test::write_text(dir + "/fast.yaml", "persistent:\n  v_max: 0.4\n");
  const std::string common = "vine-bench --scenes 1 --first 101 --duration 1.5 --json --quiet";
  const auto j = [&](const std::string& args) {
    const auto r = test::run_unveil(common + " " + args);
    INFO(args << "\n" << r.err);
    REQUIRE(r.exit_code == 0);
    return nlohmann::json::parse(r.out);
  };
  const auto reach = j("--controller reach-only"), slow = j("--controller reach-only --config '" + dir + "/slow.yaml'");
  CHECK_FALSE(reach.contains("config"));
  CHECK(slow.at("config") == dir + "/slow.yaml");
  // A fifth of eq. (3)'s gain: the camera is still far from the ROI after 1.5 s.
  CHECK(slow.at("final_visible_mean") != reach.at("final_visible_mean"));
  const auto pers = j(""), fast = j("--config '" + dir + "/fast.yaml'");
  CHECK(pers.at("controller") == "persistent-unveil");
  CHECK(fast.at("final_visible_mean") != pers.at("final_visible_mean"));  // five times the unveiling speed
}

TEST_CASE("vine-bench: bad input is a one-line error", "[vine-bench]") {
  const std::string file = test::temp_dir() + "/a_file";
  test::write_text(file, "x");
  const std::string cfg = test::temp_dir();
  test::write_text(cfg + "/bad_budget.yaml", "persistent:\n  budget_s: -1\n");
  test::write_text(cfg + "/bad_key.yaml", "persistent:\n  budget: 1\n");
  const std::string busy = test::temp_dir();
  test::write_text(busy + "/keep", "x");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"vine-bench --duration 0.1", "--scenes"},
      {"vine-bench --scenes 0 --duration 0.1", "--scenes"},
      {"vine-bench --scenes 2.5 --duration 0.1", "--scenes"},
      {"vine-bench --scenes 2 --shard 3/2 --duration 0.1", "--shard"},
      {"vine-bench --scenes 2 --shard 1 --duration 0.1", "--shard"},
      {"vine-bench --scenes 2 --shard 0/2 --duration 0.1", "--shard"},
      {"vine-bench --scenes 2 --controller none --duration 0.1", "--controller"},
      {"vine-bench --scenes 2 --latency -5 --duration 0.1", "--latency"},
      {"vine-bench --scenes 2 --latency soon --duration 0.1", "--latency"},
      {"vine-bench --scenes 2 --duration 0", "--duration"},
      {"vine-bench --scenes 2 --jobs 0 --duration 0.1", "--jobs"},
      {"vine-bench --scenes 2 --first -1 --duration 0.1", "--first"},
      {"vine-bench --scenes 2 --duration 0.1 --out '" + file + "'", file},
      {"vine-bench --scenes 2 --duration 0.1 --out '" + busy + "'", "not empty"},
      {"vine-bench --scenes 2 --duration 0.1 --out /proc/unveil-bench", "/proc/unveil-bench"},
      {"vine-bench --scenes 2 --duration 0.1 --config /nonexistent.yaml", "/nonexistent.yaml"},
      {"vine-bench --scenes 2 --duration 0.1 --config '" + cfg + "/bad_budget.yaml'", "budget_s"},
      {"vine-bench --scenes 2 --duration 0.1 --config '" + cfg + "/bad_key.yaml'", "persistent.budget"},
  };
  for (const auto& [args, needle] : cases) {
    INFO(args);
    const auto r = test::run_unveil(args);
    CHECK(r.exit_code != 0);
    CHECK(r.out.empty());
    CHECK(r.err.find(needle) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  }
}

TEST_CASE("vine-bench: a scene whose approach start the arm cannot reach is counted apart, not in the rates",
          "[vine][bench]") {
  using namespace unveil::sim;
  std::vector<VineBenchScene> scenes(3);
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    scenes[k].seed = 100 + k;
    scenes[k].detected = true;
    scenes[k].final_visible_fraction = 0.95;
    scenes[k].unveiled = true;
    scenes[k].min_obstacle_clearance_m = 0.2;
  }
  scenes[1].start_reachable = false;
  scenes[1].unveiled = false;
  scenes[1].final_visible_fraction = std::numeric_limits<double>::quiet_NaN();
  const VineBenchSummary m = summarize_vine_bench(scenes);
  CHECK(m.unreachable == 1);
  CHECK(m.scenes == 2);
  CHECK(m.unveiled == 2);
  CHECK(m.final_visible_mean == Approx(0.95));
  CHECK(m.final_visible_min == Approx(0.95));
  const std::string row = vine_bench_csv_row(scenes[1], "paper", false);
  const auto cells = split(row.substr(0, row.size() - 1), ',');
  const auto header = split(vine_bench_csv_header(false).substr(0, vine_bench_csv_header(false).size() - 1), ',');
  REQUIRE(cells.size() == header.size());
  REQUIRE(header[header.size() - 2] == "start_reachable");
  CHECK(cells[cells.size() - 2] == "0");
}

TEST_CASE("vine-bench: limit_resolve lets a camera that holds a view with wrist 1 at its limit settle", "[vine-bench]") {
  // Seed 2026 with the sweep file: the hold begins with wrist 1 (q4) on its upper bound. The
  // stepper stops q4 and keeps the other joints' velocities, so the servo's pull toward the held
  // view turns the camera about its axis (wrist 3 at 0.07 rad/s to the end) instead of moving it;
  // with the other joints solved again the camera reaches the view and stops.
  VineBenchParams p;
  const auto [before, after] = sweep_scene_off_on(2026, &PersistentParams::limit_resolve, p);
  CHECK(before.min_limit_margin_rad == Approx(StepperParams{}.limit_margin));  // a joint on its bound
  CHECK(after.min_limit_margin_rad == Approx(StepperParams{}.limit_margin));
  CHECK_FALSE(before.settled);
  CHECK(before.last_second_angular_rad_s > p.thresholds.settled_angular_rad_s);
  CHECK(after.settled);
  CHECK(after.on_boundary_centred);
  CHECK(after.unveiled);
  CHECK(after.limits_ok);
}

TEST_CASE("vine-bench: limit_avoid_park stops the joint-limit roll of a camera parked at its view", "[vine-bench]") {
  // Seed 4001 with the sweep file: the camera reaches its held view with wrist 1 (q4) 0.4 rad from
  // its upper bound, inside the joint-limit roll's 1 rad band. The roll's descent of H keeps the
  // image turning at about 0.2 rad/s to the end; parked, the camera stops there.
  VineBenchParams p;
  const auto [before, after] = sweep_scene_off_on(4001, &PersistentParams::limit_avoid_park, p);
  CHECK_FALSE(before.settled);
  CHECK(before.last_second_angular_rad_s > p.thresholds.settled_angular_rad_s);
  CHECK(before.last_second_linear_m_s < p.thresholds.settled_linear_m_s);  // it turns in place
  CHECK(after.settled);
  CHECK(after.unveiled);
  CHECK(after.on_boundary_centred);
  CHECK(after.limits_ok);
  CHECK(after.final_visible_fraction == Approx(before.final_visible_fraction).margin(0.01));  // the same view
}

TEST_CASE("vine-bench: the hold's servo at 4 /s brings a camera whose hold began late to rest by the end", "[vine-bench]") {
  // Seed 10003 with the sweep file: the stalk is first detected at 1.53 s, so the hold begins at
  // 6.53 s. At 2.5 /s the servo's exponential approach (tau 0.4 s) still moves the camera
  // at more than 1 cm/s in the last second; at 4 /s (tau 0.25 s) it is at rest at the same view.
  VineBenchParams p;
  const auto [slow, fast] = sweep_scene_two(
      10003, [](PersistentParams& q) { q.hold_servo_gain = 2.5; }, [](PersistentParams&) {}, p);
  REQUIRE(p.persistent.hold_servo_gain == 4.0);  // the file's gain
  CHECK_FALSE(slow.settled);
  CHECK(slow.last_second_linear_m_s > p.thresholds.settled_linear_m_s);
  CHECK(fast.settled);
  CHECK(fast.unveiled);
  CHECK(fast.on_boundary_centred);
  CHECK(fast.limits_ok);
  CHECK(fast.final_visible_fraction == Approx(slow.final_visible_fraction).margin(0.02));  // the same view
  CHECK(fast.final_distance_m == Approx(slow.final_distance_m).margin(0.005));
}
