// `unveil vine` and `unveil replay` end to end: replay of the shipped recording (data/vine_run)
// gives the v_c2 the live loop logged; a corrupt or missing frame is reported and skipped; shard
// outputs concatenate to the whole; a live run's recording replays to its own v_c2 and never
// exceeds the joint limits.
#include <catch2/catch.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support.hpp"
#include "unveil/control/persistent.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/robot/stepper.hpp"
#include "unveil/sim/recording.hpp"
#include "unveil/sim/vine_loop.hpp"

using namespace unveil;
using namespace unveil::sim;
namespace fs = std::filesystem;

namespace {

Twist twist_of(const nlohmann::json& a) {
  Twist t;
  for (int i = 0; i < 6; ++i) t(i) = a.at(static_cast<std::size_t>(i)).get<double>();
  return t;
}

double rel_diff(const Twist& a, const Twist& b) {
  const double s = std::max(a.norm(), b.norm());
  return s == 0.0 ? 0.0 : (a - b).norm() / s;
}

// Replay output without the wall-time field, which differs between runs.
std::string without_ms(const std::string& out) { return test::json_lines_without(out, {"ms"}); }

// Frames of a recording whose PCD was written (the ones replay processes).
std::size_t written_frames(const Recording& rec) {
  std::size_t n = 0;
  for (const auto& f : rec.frames) n += f.file.empty() ? 0 : 1;
  return n;
}

// Every replayed frame against the live loop's own log: v_c2 from frames.csv, v_c1 from twists.csv.
void check_replay_matches(const std::string& dir, const std::string& replay_out) {
  const Recording rec = read_recording(dir);
  const auto lines = test::json_lines(replay_out);
  const std::size_t recorded = written_frames(rec);
  std::size_t with_ooi = 0;
  REQUIRE(lines.size() == recorded);
  std::size_t k = 0;
  for (const auto& f : rec.frames) {
    if (f.file.empty()) continue;
    const auto& j = lines[k++];
    INFO("frame " << f.file);
    CHECK(j.at("frame").get<int>() == f.index);
    CHECK(j.at("t").get<double>() == f.t_capture);
    CHECK(j.at("n").get<long>() == f.n);
    CHECK(j.at("m").get<long>() == f.m);
    CHECK(j.at("pairs").get<long>() == f.pairs);
    CHECK(rel_diff(twist_of(j.at("v_c2")), f.v_c2) <= 1e-9);
    with_ooi += f.n > 0 ? 1 : 0;
    // v_c1 from the logged pose equals the v_c1 the loop used in the capture cycle.
    const auto it = std::find_if(rec.twists.begin(), rec.twists.end(), [&](const TwistRow& w) { return w.t == f.t_capture; });
    REQUIRE(it != rec.twists.end());
    CHECK(rel_diff(twist_of(j.at("v_c1")), it->v_c1) <= 1e-9);
    CHECK(rel_diff(twist_of(j.at("u_c")), twist_of(j.at("v_c1")) + twist_of(j.at("v_c2"))) <= 1e-12);
  }
  CHECK(with_ooi > 0);  // some frames do see the stalk, so the comparison is not of zeros only
}

}  // namespace

TEST_CASE("replay: the shipped recording gives the v_c2 its live loop logged", "[replay]") {
  const std::string dir = test::source_path("data/vine_run");
  const auto r = test::run_unveil("replay '" + dir + "'");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  check_replay_matches(dir, r.out);
  const Recording rec = read_recording(dir);
  CHECK(rec.complete);
  const auto s = nlohmann::json::parse(rec.summary_json);
  for (const char* key : {"final_distance_m", "final_theta_rad", "visible_first_detection", "visible_final",
                          "final_visible_fraction", "roi_radius_m", "max_pipeline_ms"})
    CHECK(s.contains(key));
}

TEST_CASE("replay: --shard outputs concatenate to the whole, --jobs keeps frame order", "[replay]") {
  const std::string dir = test::source_path("data/vine_run");
  const auto whole = test::run_unveil("replay '" + dir + "'");
  REQUIRE(whole.exit_code == 0);
  std::string cat;
  for (int i = 1; i <= 3; ++i) {
    const auto part = test::run_unveil("replay '" + dir + "' --shard " + std::to_string(i) + "/3");
    REQUIRE(part.exit_code == 0);
    cat += part.out;
  }
  CHECK(without_ms(cat) == without_ms(whole.out));
  const auto jobs = test::run_unveil("replay '" + dir + "' --jobs 2");
  REQUIRE(jobs.exit_code == 0);
  CHECK(without_ms(jobs.out) == without_ms(whole.out));
  CHECK(test::run_unveil("replay '" + dir + "' --shard 4/3").exit_code == 1);
  CHECK(test::run_unveil("replay '" + dir + "' --shard 2").exit_code == 1);
}

TEST_CASE("replay --controller persistent-unveil: frames in order, shards concatenate, bounded v_c2", "[replay]") {
  const std::string dir = test::temp_dir() + "/run";
  const auto live = test::run_unveil("vine --controller persistent-unveil --duration 4 --no-figures --quiet --out '" + dir + "'");
  INFO(live.err);
  REQUIRE(live.exit_code == 0);
  const auto whole = test::run_unveil("replay '" + dir + "' --controller persistent-unveil");
  INFO(whole.err);
  REQUIRE(whole.exit_code == 0);
  const auto lines = test::json_lines(whole.out);
  REQUIRE(lines.size() == written_frames(read_recording(dir)));
  const auto paper = test::json_lines(test::run_unveil("replay '" + dir + "'").out);
  REQUIRE(paper.size() == lines.size());
  const PersistentParams d;
  std::size_t differ = 0, remembered = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const auto& j = lines[k];
    INFO("line " << k);
    CHECK(j.at("controller") == "persistent-unveil");
    CHECK(j.at("frame") == paper[k].at("frame"));
    // Bounded by construction: the search's or the hold's speed plus the clearance push.
    CHECK(twist_of(j.at("v_c2")).head<3>().norm() <= std::max(d.v_max, d.search_speed) + d.clearance_speed + 1e-9);
    CHECK(twist_of(j.at("u_c")) == twist_of(j.at("v_c1")) + twist_of(j.at("v_c2")));
    differ += twist_of(j.at("v_c2")) != twist_of(paper[k].at("v_c2")) ? 1 : 0;
    remembered = std::max(remembered, j.at("memory_voxels").get<std::size_t>());
  }
  CHECK(differ > lines.size() / 2);
  CHECK(remembered > 20);
  // A shard replays the frames before it (the memory) without printing them.
  std::string cat;
  for (int i = 1; i <= 3; ++i) {
    const auto part = test::run_unveil("replay '" + dir + "' --controller persistent-unveil --shard " + std::to_string(i) + "/3");
    REQUIRE(part.exit_code == 0);
    cat += part.out;
  }
  CHECK(without_ms(cat) == without_ms(whole.out));
  for (const auto& [args, needle] : std::vector<std::pair<std::string, std::string>>{
           {"replay '" + dir + "' --controller persistent-unveil --jobs 2", "--jobs"},
           {"replay '" + dir + "' --controller none", "--controller"},
           {"replay '" + dir + "' --config x.yaml", "summary.json"},
           {"replay '" + dir + "' --controller persistent-unveil --config /nonexistent.yaml", "/nonexistent.yaml"},
           {"replay '" + test::source_path("tests/fixtures") + "' --controller persistent-unveil", "unveil vine --out"}}) {
    INFO(args);
    const auto r = test::run_unveil(args);
    CHECK(r.exit_code != 0);
    CHECK(r.err.find(needle) != std::string::npos);
  }
}

TEST_CASE("replay --controller persistent-unveil: hold_world is the held view, a recorded camera position", "[replay]") {
  // The sweep file holds the servo: once the hold begins, each line names the held view's camera
  // position, which is the position of a frame recorded before the hold; before it, null.
  const std::string dir = test::temp_dir() + "/run";
  const std::string cfg = test::source_path("data/config/persistent-sweep.yaml");
  const auto live = test::run_unveil("vine --duration 8 --no-figures --quiet --config '" + cfg + "' --out '" + dir + "'");
  INFO(live.err);
  REQUIRE(live.exit_code == 0);
  const auto r = test::run_unveil("replay '" + dir + "' --controller persistent-unveil --config '" + cfg + "'");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto lines = test::json_lines(r.out);
  const Recording rec = read_recording(dir);
  std::vector<Eigen::Vector3d> seen;  // camera positions of the frames so far
  std::size_t held = 0;
  for (const auto& j : lines) {
    const auto it = std::find_if(rec.frames.begin(), rec.frames.end(),
                                 [&](const auto& f) { return f.index == j.at("frame").get<int>(); });
    REQUIRE(it != rec.frames.end());
    seen.push_back(it->p_world_cam);
    INFO("frame " << j.at("frame"));
    CHECK(j.at("hold_world").is_null() == !j.at("holding").get<bool>());
    if (j.at("hold_world").is_null()) continue;
    ++held;
    const Eigen::Vector3d p(j.at("hold_world")[0].get<double>(), j.at("hold_world")[1].get<double>(),
                            j.at("hold_world")[2].get<double>());
    double nearest = 1e9;
    for (const auto& q : seen) nearest = std::min(nearest, (q - p).norm());
    CHECK(nearest < 1e-6);
  }
  CHECK(held > 10);
}

TEST_CASE("replay: a corrupt and a missing frame are reported by name and skipped", "[replay]") {
  const std::string dir = test::temp_dir() + "/run";
  fs::copy(test::source_path("data/vine_run"), dir, fs::copy_options::recursive);
  const Recording rec = read_recording(dir);
  std::vector<std::string> files;
  for (const auto& f : rec.frames)
    if (!f.file.empty()) files.push_back(f.file);
  REQUIRE(files.size() >= 3);
  test::write_text(dir + "/" + files[1], "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                                         "COUNT 1 1 1\nWIDTH 5\nHEIGHT 1\nPOINTS 5\nDATA binary_compressed\n\x01\x02");
  fs::remove(dir + "/" + files[2]);
  const auto r = test::run_unveil("replay '" + dir + "' --jobs 2");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find(files[1]) != std::string::npos);
  CHECK(r.err.find(files[2]) != std::string::npos);
  CHECK(r.err.find("2 of " + std::to_string(files.size()) + " frames failed") != std::string::npos);
  const auto lines = test::json_lines(r.out);
  CHECK(lines.size() == files.size() - 2);  // the rest still processed, in order
  for (std::size_t k = 1; k < lines.size(); ++k) CHECK(lines[k].at("frame").get<int>() > lines[k - 1].at("frame").get<int>());
}

TEST_CASE("vine: a recorded live run replays to its own v_c2 and respects the joint limits", "[vine]") {
  const std::string dir = test::temp_dir() + "/live";
  // The paper's law: replay evaluates eq. (1)-(11), so its v_c1 is the loop's only without the
  // persistent-unveil additions.
  const auto r = test::run_unveil("vine --controller paper --duration 2.4 --out '" + dir + "' --frame-every 6 --no-figures --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto s = nlohmann::json::parse(r.out);
  for (const char* key : {"final_distance_m", "final_theta_rad", "visible_first_detection", "visible_final",
                          "final_visible_fraction", "roi_radius_m", "max_pipeline_ms", "time_detection_s"})
    CHECK(s.contains(key));
  CHECK(s.at("limits_ok").get<bool>());
  CHECK(s.at("frames").get<int>() == 36);
  const Recording rec = read_recording(dir);
  CHECK(rec.complete);
  CHECK(rec.frames.size() == 36);
  CHECK(rec.joints.size() == 1200);  // every 2 ms
  // Joint speed and position limits, checked on the log: consecutive rows 2 ms apart.
  const StepperParams lim;
  for (std::size_t k = 1; k < rec.joints.size(); ++k) {
    const double dt = rec.joints[k].t - rec.joints[k - 1].t;
    for (int j = 0; j < 6; ++j) {
      REQUIRE(std::abs(rec.joints[k].q(j) - rec.joints[k - 1].q(j)) <= lim.max_joint_speed(j) * dt * (1 + 1e-6));
      REQUIRE(rec.joints[k].q(j) >= lim.q_min(j));
      REQUIRE(rec.joints[k].q(j) <= lim.q_max(j));
    }
  }
  const auto rp = test::run_unveil("replay '" + dir + "'");
  INFO(rp.err);
  REQUIRE(rp.exit_code == 0);
  check_replay_matches(dir, rp.out);
}

TEST_CASE("vine: bad options are one-line errors", "[vine]") {
  auto r = test::run_unveil("vine --rate fast --duration 0.1");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("every-cycle") != std::string::npos);
  r = test::run_unveil("vine --controller none --duration 0.1");
  CHECK(r.exit_code == 1);
  r = test::run_unveil("vine --q0 1,2,3 --duration 0.1");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("--q0") != std::string::npos);
  r = test::run_unveil("replay /nonexistent/dir");
  CHECK(r.exit_code == 1);
  CHECK(r.err.find("/nonexistent/dir") != std::string::npos);
}

TEST_CASE("vine: the loop's clamp defaults are recorded, and the flags override them", "[vine]") {
  const std::string a = test::temp_dir() + "/clamp_default", b = test::temp_dir() + "/clamp_flag";
  auto r = test::run_unveil("vine --duration 0.2 --out '" + a + "' --no-figures --quiet");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  r = test::run_unveil("vine --duration 0.2 --out '" + b + "' --no-figures --quiet --lever-min 0.002 --r-hat-min 2e-4");
  REQUIRE(r.exit_code == 0);
  const Recording ra = read_recording(a), rb = read_recording(b);
  const ControlParams lib;
  CHECK(ra.setup.control.lever_min == sim::vine_control_params().lever_min);
  CHECK(ra.setup.control.lever_min > lib.lever_min);  // the loop's own choice, not the library's guard
  CHECK(ra.setup.control.r_hat_min == lib.r_hat_min);
  CHECK(ra.setup.control.k == lib.k);  // the paper's gains
  CHECK(rb.setup.control.lever_min == 0.002);
  CHECK(rb.setup.control.r_hat_min == 2e-4);
  CHECK(test::run_unveil("vine --duration 0.1 --low-pass x").exit_code == 1);
}

TEST_CASE("vine: the default fixed v_c2 latency makes two runs give the same figures", "[vine]") {
  // 1.5 s: the stalk is detected (so v_c2 acts) and the v_c2 arrival times matter.
  const auto a = test::run_unveil("vine --duration 1.5 --quiet");
  const auto b = test::run_unveil("vine --duration 1.5 --quiet --threads 1");
  INFO(a.err << b.err);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(ja.at("time_detection_s").get<double>() >= 0.0);
  for (auto* j : {&ja, &jb})
    for (const char* key : {"wall_s", "max_pipeline_ms", "median_pipeline_ms", "p99_pipeline_ms", "max_render_ms", "max_every_cycle_ms"})
      j->erase(key);
  CHECK(ja.dump() == jb.dump());  // every figure, bit for bit, whatever the thread count and machine load
  const auto m = test::run_unveil("vine --duration 0.2 --quiet --latency measured");
  CHECK(m.exit_code == 0);
  CHECK(test::run_unveil("vine --duration 0.2 --quiet --latency soon").exit_code == 1);
  CHECK(test::run_unveil("vine --duration 0.2 --quiet --latency -1").exit_code == 1);
}
