// unveil sim: the random-scene benchmark of Section V. Parses, runs the library's
// benchmark (lib/include/unveil/sim/paper_sim.hpp), prints one JSON object on stdout, and with
// --out writes one CSV row per scene plus the figures (Fig. 4-like scene, Fig. 5a, Fig. 5b).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "common.hpp"
#include "registry.hpp"
#include "sim_summary.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/paper_sim.hpp"

namespace unveil::app {
namespace {

namespace fs = std::filesystem;

struct Options {
  std::string preset = "paper";
  std::string scenes = "100";
  std::string seed = "1";
  std::string controller = "paper";
  std::string jobs = "1";
  std::string shard;
  std::string out;
  bool force = false;
  bool no_figures = false;
  std::string dt, t_max, ooi_points, visibility_radius, fov, r_hat_min;
  std::string calibrate;
  std::string figure_scene;
};

std::uint64_t parse_count(const std::string& text, const std::string& what, std::uint64_t min_value) {
  if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string::npos)
    throw Error(what + ": '" + text + "' is not a whole number");
  const std::uint64_t v = std::stoull(text);
  if (v < min_value) throw Error(what + ": '" + text + "' must be at least " + std::to_string(min_value));
  return v;
}

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

/// The figure script: $UNVEIL_SIM_FIGURES, else apps/plots/sim_figures.py next to this source.
std::string figure_script() {
  if (const char* env = std::getenv("UNVEIL_SIM_FIGURES")) return env;
  return (fs::path(UNVEIL_PLOTS_DIR) / "sim_figures.py").string();
}

/// A Python 3 with matplotlib: $UNVEIL_PYTHON, else python3 on PATH, else /usr/bin/python3.
std::string find_python(std::string& tried) {
  std::vector<std::string> cands;
  if (const char* env = std::getenv("UNVEIL_PYTHON")) cands.push_back(env);
  cands.push_back("python3");
  cands.push_back("/usr/bin/python3");
  for (const auto& c : cands) {
    tried += (tried.empty() ? "" : ", ") + c;
    const std::string cmd = "'" + c + "' -c 'import matplotlib' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return c;
  }
  return {};
}

/// The preset, the parameters and the controller from the options.
struct Setup {
  PaperPreset preset;
  SimParams params;
  SimController controller = SimController::paper;
  std::uint64_t seed = 1;
};

Setup parse_setup(const Options& o) {
  if (o.preset != "paper") throw Error("--preset '" + o.preset + "': the only preset is 'paper'");
  Setup st;
  try {
    st.controller = parse_controller(o.controller);
  } catch (const std::exception& e) {
    throw Error(std::string("--controller: ") + e.what());
  }
  if (!o.dt.empty()) st.params.dt = parse_number(o.dt, "--dt");
  if (!o.t_max.empty()) st.params.t_max = parse_number(o.t_max, "--t-max");
  if (!o.r_hat_min.empty()) st.params.control.r_hat_min = parse_number(o.r_hat_min, "--r-hat-min");
  if (!o.ooi_points.empty()) st.preset.ooi_points = static_cast<int>(parse_count(o.ooi_points, "--ooi-points", 2));
  if (!o.visibility_radius.empty()) st.preset.visibility_radius = parse_number(o.visibility_radius, "--visibility-radius");
  if (!o.fov.empty()) {
    const auto f = parse_number_list(o.fov, 2, "--fov");
    st.preset.fov_x_deg = f[0];
    st.preset.fov_y_deg = f[1];
  }
  if (const std::string e = st.preset.validate(); !e.empty()) throw Error("bad preset value: " + e);
  if (const std::string e = st.params.validate(); !e.empty()) throw Error("bad parameter: " + e);
  st.seed = parse_count(o.seed, "--seed", 0);
  return st;
}

/// --calibrate N: the visibility radius for 48.09 % mean initial visibility.
int run_calibration(const Options& o, const Setup& st) {
  const std::uint64_t n = parse_count(o.calibrate, "--calibrate", 1);
  const Calibration c = calibrate_visibility_radius(st.preset, st.seed, n);
  nlohmann::json j;
  j["preset"] = o.preset;
  j["seed"] = st.seed;
  j["scenes"] = c.scenes;
  j["ooi_points"] = st.preset.ooi_points;
  j["fov_deg"] = {st.preset.fov_x_deg, st.preset.fov_y_deg};
  j["target_initial_visible_mean"] = 0.4809;
  j["visibility_radius"] = c.visibility_radius;
  j["initial_visible_mean"] = c.initial_visible_mean;
  std::cout << j.dump() << std::endl;
  return 0;
}

/// --shard I/K (1/1 without it), in the words of sim's parse_count.
std::pair<std::size_t, std::size_t> parse_sim_shard(const std::string& shard) {
  if (shard.empty()) return {1, 1};
  const auto slash = shard.find('/');
  if (slash == std::string::npos) throw Error("--shard '" + shard + "': must be I/K, e.g. 2/8");
  const std::size_t i = parse_count(shard.substr(0, slash), "--shard I", 1);
  const std::size_t k = parse_count(shard.substr(slash + 1), "--shard K", 1);
  if (i > k) throw Error("--shard '" + shard + "': I must be between 1 and K");
  return {i, k};
}

/// Refuses a bad --out before running, not after, and creates it.
void prepare_out_dir(const Options& o) {
  if (o.out.empty()) return;
  std::error_code ec;
  if (fs::exists(o.out, ec)) {
    if (!fs::is_directory(o.out, ec)) throw Error("--out " + o.out + ": exists and is not a directory");
    if (!fs::is_empty(o.out, ec) && !o.force)
      throw Error("--out " + o.out + ": directory is not empty (use --force to write into it)");
  }
  fs::create_directories(o.out, ec);
  if (ec) throw Error("--out " + o.out + ": cannot create: " + ec.message());
}

/// The scenes [first, last) with progress on stderr; the wall time in *wall.
std::vector<SceneResult> run_scenes(const Setup& st, std::size_t first, std::size_t last, int jobs, double* wall) {
  const auto t0 = std::chrono::steady_clock::now();
  double last_print = 0.0;
  auto progress = [&](std::size_t done, std::size_t total) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (el < 3.0 || el - last_print < 2.0) return;
    last_print = el;
    const double eta = done > 0 ? el * static_cast<double>(total - done) / static_cast<double>(done) : 0.0;
    std::cerr << "unveil sim: " << done << "/" << total << " scenes, " << fmt(el) << " s elapsed, ~"
              << static_cast<long>(eta) << " s left" << std::endl;
  };
  std::vector<SceneResult> results;
  try {
    results = run_benchmark(st.preset, st.seed, first, last, st.controller, st.params, jobs, progress);
  } catch (const std::invalid_argument& e) {
    throw Error(e.what());
  }
  *wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (*wall >= 3.0) std::cerr << "unveil sim: " << results.size() << " scenes in " << fmt(*wall) << " s" << std::endl;
  return results;
}

/// The Fig. 4-like scene: its obstacles, OOI, masks and the camera path.
nlohmann::json figure_scene_json(const Setup& st, std::uint64_t fig_index) {
  const Scene sc = generate_paper_scene(st.preset, st.seed, fig_index);
  std::vector<TrajectorySample> traj;
  std::vector<char> final_mask, initial_mask;
  visible_mask(sc.T_world_cam0, sc, initial_mask);
  const SceneResult fr = run_scene(sc, st.controller, st.params, &traj, 0.01, &final_mask);
  nlohmann::json g;
  g["scene"] = fig_index;
  g["controller"] = controller_name(st.controller);
  g["visibility_radius"] = sc.visibility_radius;
  g["roi_centre"] = vec_json(sc.p_world_roi);
  g["roi_radius"] = sc.roi_radius;
  g["obstacles"] = nlohmann::json::array();
  for (const auto& p : sc.p_world_obstacles) g["obstacles"].push_back(vec_json(p));
  g["ooi"] = nlohmann::json::array();
  for (const auto& p : sc.p_world_ooi) g["ooi"].push_back(vec_json(p));
  g["initial_visible_mask"] = initial_mask;
  g["final_visible_mask"] = final_mask;
  g["initial_visible"] = fr.initial_visible;
  g["final_visible"] = fr.final_visible;
  g["duration_s"] = num_or_null(fr.duration);
  g["path"] = nlohmann::json::array();
  for (const auto& p : traj)
    g["path"].push_back({p.t, p.p_world_cam.x(), p.p_world_cam.y(), p.p_world_cam.z(), p.z_world_cam.x(),
                         p.z_world_cam.y(), p.z_world_cam.z(), p.visible});
  return g;
}

/// The PNG figures from scenes.csv and scene_figure.json.
void run_figure_script(const fs::path& dir) {
  std::string tried;
  const std::string py = find_python(tried);
  const std::string script = figure_script();
  if (py.empty())
    throw Error("the figures need Python 3 with matplotlib (tried " + tried +
                "; set UNVEIL_PYTHON); the CSV is written; rerun with --no-figures to skip them");
  if (!fs::exists(script)) throw Error("figure script not found: " + script + " (set UNVEIL_SIM_FIGURES)");
  const std::string cmd = "'" + py + "' '" + script + "' --csv '" + (dir / "scenes.csv").string() + "' --scene '" +
                          (dir / "scene_figure.json").string() + "' --out '" + dir.string() + "' 1>&2";
  const int status = std::system(cmd.c_str());
  if (status != 0) throw Error("the figure script failed (" + cmd + ")");
}

/// --out: scenes.csv, summary.json, scene_figure.json and the figures.
void write_outputs(const Options& o, const Setup& st, const std::vector<SceneResult>& results, std::size_t first,
                   std::size_t shard_i, const nlohmann::json& j) {
  const fs::path dir(o.out);
  std::string csv = shard_i == 1 ? sim_csv_header() : std::string();  // shards 2..K: no header, so they concatenate
  for (const auto& r : results) csv += sim_csv_row(r, st.controller);
  write_file_atomic((dir / "scenes.csv").string(), csv);
  write_file_atomic((dir / "summary.json").string(), j.dump(2) + "\n");
  // The Fig. 4-like scene: --figure-scene, else the first scene of this run with an occluded start.
  std::uint64_t fig_index = first;
  if (!o.figure_scene.empty()) {
    fig_index = parse_count(o.figure_scene, "--figure-scene", 0);
  } else {
    for (const auto& r : results)
      if (r.initial_visible > 0.0 && r.initial_visible < 1.0) {
        fig_index = r.index;
        break;
      }
  }
  if (!results.empty() || !o.figure_scene.empty())
    write_file_atomic((dir / "scene_figure.json").string(), figure_scene_json(st, fig_index).dump() + "\n");
  if (!o.no_figures) run_figure_script(dir);
}

int run(const Options& o) {
  const Setup st = parse_setup(o);
  if (!o.calibrate.empty()) return run_calibration(o, st);

  const std::uint64_t scenes = parse_count(o.scenes, "--scenes", 1);
  const int jobs = static_cast<int>(parse_count(o.jobs, "--jobs", 1));
  const auto [shard_i, shard_k] = parse_sim_shard(o.shard);
  const auto [first, last] = shard_range(scenes, shard_i, shard_k);
  prepare_out_dir(o);

  double wall = 0.0;
  const std::vector<SceneResult> results = run_scenes(st, first, last, jobs, &wall);
  const Summary s = summarize(results);
  nlohmann::json j;
  j["controller"] = controller_name(st.controller);
  j["preset"] = o.preset;
  j["seed"] = st.seed;
  put_summary(j, s);
  j["scenes_total"] = scenes;
  j["shard"] = std::to_string(shard_i) + "/" + std::to_string(shard_k);
  j["first_scene"] = first;
  j["dt_s"] = st.params.dt;
  j["t_max_s"] = st.params.t_max;
  j["r_hat_min_m"] = st.params.control.r_hat_min;
  j["settle"] = {{"linear_m_s", st.params.settle_linear}, {"angular_rad_s", st.params.settle_angular},
                 {"hold_s", st.params.settle_hold}};
  j["ooi_points"] = st.preset.ooi_points;
  j["visibility_radius"] = st.preset.visibility_radius;
  j["fov_deg"] = {st.preset.fov_x_deg, st.preset.fov_y_deg};
  j["jobs"] = jobs;
  j["wall_time_s"] = wall;
  if (!o.out.empty()) write_outputs(o, st, results, first, shard_i, j);
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg(
    "sim",
    "The Section V benchmark: random scenes of the paper preset, closed loop on a free-flying camera; JSON on stdout",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("--preset", o->preset, "scene generator (only 'paper', Section V)");
      sub.add_option("--scenes", o->scenes, "number of scenes N of the whole run")->type_name("INT");
      sub.add_option("--seed", o->seed, "run seed S; scene i depends only on (S, i)")->type_name("INT");
      sub.add_option("--controller", o->controller, "paper | reach-only | move-to-see | persistent-unveil (v_c1 + the OOI memory and normalised v_c2 of docs/controller.md) (default paper)");
      sub.add_option("--jobs", o->jobs, "worker threads (results do not depend on it)")->type_name("INT");
      sub.add_option("--shard", o->shard, "I/K: run only the I-th (1-based) of K disjoint slices of the N scenes");
      sub.add_option("--out", o->out, "directory for scenes.csv, summary.json and the PNG figures");
      sub.add_flag("--force", o->force, "write into a non-empty --out directory");
      sub.add_flag("--no-figures", o->no_figures, "with --out: write the CSV and JSON only, no PNG");
      sub.add_option("--figure-scene", o->figure_scene, "scene index of the Fig. 4-like figure (default: the first "
                                                        "scene of the run with a partly occluded start)")->type_name("INT");
      sub.add_option("--dt", o->dt, "integration step [s] (default 0.002)");
      sub.add_option("--t-max", o->t_max, "time limit per scene [s] (default 10)");
      sub.add_option("--r-hat-min", o->r_hat_min, "smallest r_hat the barrier is evaluated at [m] (default 0.01)");
      sub.add_option("--ooi-points", o->ooi_points, "OOI samples along the segment (default 100)")->type_name("INT");
      sub.add_option("--visibility-radius", o->visibility_radius,
                     "radius of the sphere each obstacle hides [m] (default: the calibrated 0.0754)");
      sub.add_option("--fov", o->fov, "full field of view H,V [deg] (default 69,42; 0,0 = unlimited)");
      sub.add_option("--calibrate", o->calibrate,
                     "print the visibility radius giving a 48.09 % mean initial visibility over N scenes, and exit")
          ->type_name("INT");
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
