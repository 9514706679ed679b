// The closed-loop benchmark (lib/include/unveil/sim/paper_sim.hpp) and `unveil sim`.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support.hpp"
#include "unveil/sim/paper_sim.hpp"

using namespace unveil;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}
}  // namespace

TEST_CASE("sim: a scene with no obstacles succeeds at once", "[sim]") {
  PaperPreset preset;
  preset.obstacles = 0;
  const Scene s = generate_paper_scene(preset, 1, 0);
  const SimParams prm;
  std::vector<TrajectorySample> traj;
  const SceneResult r = run_scene(s, SimController::paper, prm, &traj, 0.01);
  REQUIRE(r.initial_visible == Approx(0.69).margin(0.011));  // only the FOV cuts it at t = 0
  REQUIRE(r.success);
  REQUIRE(r.final_visible == 1.0);
  REQUIRE(r.settled);
  REQUIRE(r.path_length == 0.0);  // v_c2 = 0 without obstacles, v_c1 only turns inside the ROI
  REQUIRE(r.stayed_in_roi);
  REQUIRE(r.clamped_evaluations == 0);
  // Centring the ROI (k_o = 200) brings the whole OOI into view within a fraction of a second.
  double t_full = -1;
  for (const auto& smp : traj)
    if (smp.visible == 1.0) { t_full = smp.t; break; }
  REQUIRE(t_full >= 0.0);
  REQUIRE(t_full < 0.2);
  REQUIRE(r.duration < 2.0);
}

TEST_CASE("sim: the paper's controller unveils what reach-only cannot", "[sim]") {
  const PaperPreset preset;
  const SimParams prm;
  const auto paper = summarize(run_benchmark(preset, 1, 0, 40, SimController::paper, prm, 2));
  const auto reach = summarize(run_benchmark(preset, 1, 0, 40, SimController::reach_only, prm, 2));
  REQUIRE(paper.success_rate >= 0.9);
  REQUIRE(reach.success_rate <= 0.4);
  REQUIRE(paper.final_visible_mean > reach.final_visible_mean + 0.2);
  REQUIRE(reach.path_length_mean == 0.0);
  REQUIRE(paper.initial_visible_mean == reach.initial_visible_mean);  // the same scenes
}

TEST_CASE("sim: results do not depend on the number of threads", "[sim]") {
  const PaperPreset preset;
  const SimParams prm;
  for (SimController c : {SimController::paper, SimController::move_to_see}) {
    const auto a = run_benchmark(preset, 5, 3, 19, c, prm, 1);
    const auto b = run_benchmark(preset, 5, 3, 19, c, prm, 2);
    const auto d = run_benchmark(preset, 5, 3, 19, c, prm, 5);
    REQUIRE(a.size() == 16);
    for (std::size_t k = 0; k < a.size(); ++k) {
      REQUIRE(a[k].index == 3 + k);
      for (const auto* x : {&b[k], &d[k]}) {
        REQUIRE(a[k].index == x->index);
        REQUIRE(a[k].final_visible == x->final_visible);
        REQUIRE(a[k].path_length == x->path_length);
        REQUIRE(a[k].p_world_cam_final == x->p_world_cam_final);
        REQUIRE(a[k].steps == x->steps);
      }
    }
  }
}

TEST_CASE("sim: shards partition the scenes", "[sim]") {
  std::size_t next = 0;
  for (std::size_t i = 1; i <= 7; ++i) {
    const auto [first, last] = shard_range(100, i, 7);
    REQUIRE(first == next);
    REQUIRE(last >= first);
    next = last;
  }
  REQUIRE(next == 100);
  REQUIRE_THROWS(shard_range(100, 0, 7));
  REQUIRE_THROWS(shard_range(100, 8, 7));
}

TEST_CASE("sim: Wilson intervals", "[sim]") {
  const auto ci = wilson_interval(98, 100);
  REQUIRE(ci.first == Approx(0.92998).margin(1e-4));
  REQUIRE(ci.second == Approx(0.99449).margin(1e-4));
  const auto all = wilson_interval(10, 10);
  REQUIRE(all.second == Approx(1.0));
  REQUIRE(all.first == Approx(0.7225).margin(1e-3));
  REQUIRE(wilson_interval(0, 0).first == 0.0);
}

TEST_CASE("sim: unveil sim prints the summary, the same for any --jobs", "[sim][cli]") {
  const auto a = test::run_unveil("sim --preset paper --scenes 12 --seed 3 --jobs 1");
  const auto b = test::run_unveil("sim --preset paper --scenes 12 --seed 3 --jobs 2");
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  for (const char* key : {"controller", "scenes", "success_rate", "success_rate_ci95", "initial_visible_mean",
                          "final_visible_mean", "duration_mean_s", "zero_initial", "success_rate_visible_start"})
    REQUIRE(ja.contains(key));
  REQUIRE(ja["controller"] == "paper");
  REQUIRE(ja["scenes"] == 12);
  for (auto* j : {&ja, &jb}) {
    j->erase("wall_time_s");
    j->erase("jobs");
  }
  REQUIRE(ja == jb);
  const double sr = ja["success_rate"];
  REQUIRE(sr >= 0.0);
  REQUIRE(sr <= 1.0);
  REQUIRE(ja["success_rate_ci95"][0].get<double>() <= sr);
  REQUIRE(ja["success_rate_ci95"][1].get<double>() >= sr);
}

TEST_CASE("sim: the CSVs of the shards concatenate to the whole run", "[sim][cli]") {
  const std::string d = test::temp_dir();
  const auto whole = test::run_unveil("sim --scenes 10 --seed 9 --controller reach-only --no-figures --out '" + d +
                                      "/whole'");
  REQUIRE(whole.exit_code == 0);
  std::string cat;
  for (int i = 1; i <= 3; ++i) {
    const auto r = test::run_unveil("sim --scenes 10 --seed 9 --controller reach-only --no-figures --shard " +
                                    std::to_string(i) + "/3 --out '" + d + "/s" + std::to_string(i) + "'");
    REQUIRE(r.exit_code == 0);
    cat += slurp(d + "/s" + std::to_string(i) + "/scenes.csv");
  }
  const std::string all = slurp(d + "/whole/scenes.csv");
  REQUIRE(std::count(all.begin(), all.end(), '\n') == 11);  // header + 10 scenes
  REQUIRE(cat == all);
}

TEST_CASE("sim: --out refuses a non-empty directory unless --force, and writes the figures", "[sim][cli]") {
  const std::string d = test::temp_dir() + "/out";
  std::filesystem::create_directories(d);
  test::write_text(d + "/keep.txt", "x");
  const auto refused = test::run_unveil("sim --scenes 3 --out '" + d + "'");
  REQUIRE(refused.exit_code == 1);
  REQUIRE(refused.err.find("not empty") != std::string::npos);
  REQUIRE_FALSE(std::filesystem::exists(d + "/scenes.csv"));
  const auto ok = test::run_unveil("sim --scenes 3 --force --out '" + d + "'");
  REQUIRE(ok.exit_code == 0);
  for (const char* f : {"scenes.csv", "summary.json", "scene_figure.json", "fig4_scene.png", "fig5a_visible.png",
                        "fig5b_duration.png"})
    REQUIRE(std::filesystem::file_size(d + "/" + f) > 100);
  const auto bad = test::run_unveil("sim --scenes 3 --shard 4/3");
  REQUIRE(bad.exit_code == 1);
  const auto badc = test::run_unveil("sim --scenes 3 --controller nope");
  REQUIRE(badc.exit_code == 1);
  REQUIRE(badc.err.find("controller") != std::string::npos);
}
