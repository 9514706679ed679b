// unveil vine-bench: the closed loop of Section VI (`unveil vine`) on N random vine scenes, one loop
// per scene, scenes in parallel; the aggregate on stdout (a table, or one JSON object with --json),
// and with --out DIR the per-scene CSV, the per-frame truth, summary.json and two figures.
// The library side is lib/include/unveil/sim/vine_bench.hpp (definitions of every per-scene value).
#include <tuple>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/paper_sim.hpp"
#include "unveil/sim/vine_bench.hpp"
#include "vine_bench_summary.hpp"

namespace fs = std::filesystem;

namespace unveil::app {

// Defined in cmd_vine.cpp: $UNVEIL_PYTHON, else python3, else /usr/bin/python3, the first that
// imports matplotlib; empty when none does.
std::string find_python();

namespace {

/// The controller the benchmark runs unless --controller says otherwise.
constexpr const char* kDefaultBenchController = "persistent-unveil";

struct Options {
  std::string scenes;
  std::string first = "1000";
  std::string controller = kDefaultBenchController;
  std::string latency = "50";
  std::string duration = "10";
  std::string jobs = "1";
  std::string shard;
  std::string out;
  std::string config;
  bool json = false, ceiling = false, no_figures = false, force = false, quiet = false;
};

std::string figure_script() {
  if (const char* env = std::getenv("UNVEIL_VINE_BENCH_FIGURES")) return env;
  return (fs::path(UNVEIL_PLOTS_DIR) / "vine_bench_figures.py").string();
}

std::string fmt_ms(double seconds) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g ms", seconds * 1000.0);
  return buf;
}

/// --out: refused before the run when it is a file, a non-empty directory (without --force) or
/// not writable (a probe file is created and removed).
void prepare_out(const std::string& out, bool force) {
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec)) throw Error("--out " + out + ": exists and is not a directory");
    if (!fs::is_empty(out, ec) && !force)
      throw Error("--out " + out + ": directory is not empty (use --force to write into it)");
  }
  fs::create_directories(out, ec);
  if (ec) throw Error("--out " + out + ": cannot create: " + ec.message());
  const std::string probe = (fs::path(out) / (".probe." + std::to_string(::getpid()))).string();
  std::FILE* f = std::fopen(probe.c_str(), "w");
  if (!f) throw Error("--out " + out + ": not writable");
  std::fclose(f);
  fs::remove(probe, ec);
}

/// The run's parameters, parsed and checked.
struct BenchPlan {
  long n_scenes = 0, first = 0;
  int jobs = 1;
  sim::VineBenchParams params;
  std::size_t shard_i = 1, shard_k = 1;
  std::string config;  ///< --config, when given
};

BenchPlan parse_plan(const Options& o) {
  BenchPlan p;
  if (o.scenes.empty()) throw Error("--scenes N is required");
  p.n_scenes = parse_integer(o.scenes, "--scenes", 1, 1e9);
  p.first = parse_integer(o.first, "--first", 0, 9.0e15);
  p.jobs = static_cast<int>(parse_integer(o.jobs, "--jobs", 1, 1024));
  p.params.controller = sim::parse_vine_controller(o.controller);
  if (o.latency == "measured") {
    p.params.latency_s.reset();
  } else {
    const double ms = parse_number(o.latency, "--latency");
    if (ms < 0.0) throw Error("--latency: '" + o.latency + "' must be >= 0 [ms] or 'measured'");
    p.params.latency_s = ms / 1000.0;
  }
  p.params.duration_s = parse_number(o.duration, "--duration");
  if (!(p.params.duration_s > 0.0)) throw Error("--duration: '" + o.duration + "' must be positive [s]");
  p.params.ceiling = o.ceiling;
  p.config = o.config;
  if (!o.config.empty()) apply_control_yaml(o.config, p.params.control, nullptr, &p.params.persistent);
  if (const std::string e = p.params.validate(); !e.empty()) throw Error("bad parameter: " + e);
  std::tie(p.shard_i, p.shard_k) = parse_shard(o.shard);
  return p;
}

/// Scenes [begin, end) of the run, with a progress line on stderr every 5 s (unless --quiet);
/// `wall` gets the wall time [s].
std::vector<sim::VineBenchScene> run_scenes(const Options& o, const BenchPlan& p, std::size_t begin, std::size_t end,
                                            double* wall) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double last_print = -1e9;
  auto progress = [&](std::size_t done, std::size_t total) {
    const double el = elapsed();
    if (o.quiet || el - last_print < 5.0) return;
    last_print = el;
    std::fprintf(stderr, "unveil vine-bench: %zu/%zu scenes, %.0f s elapsed", done, total, el);
    if (done > 0) std::fprintf(stderr, ", ~%.0f s left", el * static_cast<double>(total - done) / static_cast<double>(done));
    std::fprintf(stderr, "\n");
  };
  const std::uint64_t first_seed = static_cast<std::uint64_t>(p.first);
  std::vector<sim::VineBenchScene> res = sim::run_vine_bench(first_seed, begin, end, p.params, p.jobs, progress);
  *wall = elapsed();
  return res;
}

nlohmann::json summary_json(const BenchPlan& p, const std::vector<sim::VineBenchScene>& res,
                            const sim::VineBenchSummary& s, double wall) {
  const sim::VineBenchParams& params = p.params;
  nlohmann::json j;
  put_vine_bench_summary(j, res, s, params.ceiling);
  j["scenes_total"] = p.n_scenes;
  j["first"] = p.first;
  j["controller"] = sim::to_string(params.controller);
  j["latency_ms"] = params.latency_s ? nlohmann::json(*params.latency_s * 1000.0) : nlohmann::json("measured");
  j["duration_s"] = params.duration_s;
  j["jobs"] = p.jobs;
  if (!p.config.empty()) j["config"] = p.config;
  j["shard"] = std::to_string(p.shard_i) + "/" + std::to_string(p.shard_k);
  j["wall_s"] = wall;
  return j;
}

/// The figures of --out by the Python script; 1 when the script failed, else 0 (no Python with
/// matplotlib, or a shard after the first, only say so).
int write_figures(const Options& o, const BenchPlan& p, const fs::path& dir) {
  const std::string py = find_python();
  const std::string script = figure_script();
  if (py.empty()) {
    std::cerr << "unveil vine-bench: no Python 3 with matplotlib (set UNVEIL_PYTHON): the CSVs and summary.json "
                 "are written, the figures are not"
              << std::endl;
  } else if (p.shard_i != 1) {
    if (!o.quiet) std::cerr << "unveil vine-bench: shard " << p.shard_i << ": no figures (no CSV header); plot the concatenated CSVs" << std::endl;
  } else {
    const std::string cmd = "'" + py + "' '" + script + "' '" + dir.string() + "' 1>&2";
    if (std::system(cmd.c_str()) != 0) {
      std::cerr << "unveil vine-bench: the figure script failed: " << cmd << std::endl;
      return 1;
    }
    if (!o.quiet) std::cerr << "unveil vine-bench: figures in " << o.out << "/final_visible_hist.png visible_over_time.png" << std::endl;
  }
  return 0;
}

/// --out DIR: scenes.csv, visible.csv (the headers in shard 1 only), summary.json and the figures.
int write_out(const Options& o, const BenchPlan& p, const std::vector<sim::VineBenchScene>& res, const nlohmann::json& j) {
  const fs::path dir(o.out);
  const std::string controller = sim::to_string(p.params.controller);
  std::string csv = p.shard_i == 1 ? sim::vine_bench_csv_header(p.params.ceiling) : std::string();
  std::string vis = p.shard_i == 1 ? sim::vine_visible_csv_header() : std::string();
  for (const auto& r : res) {
    csv += sim::vine_bench_csv_row(r, controller, p.params.ceiling);
    vis += sim::vine_visible_csv_rows(r);
  }
  write_file_atomic((dir / "scenes.csv").string(), csv);
  write_file_atomic((dir / "visible.csv").string(), vis);
  write_file_atomic((dir / "summary.json").string(), j.dump(2) + "\n");
  return o.no_figures ? 0 : write_figures(o, p, dir);
}

/// The table on stdout: a row per scene, then the aggregate.
void print_table(const BenchPlan& p, const std::vector<sim::VineBenchScene>& res, const sim::VineBenchSummary& s,
                 std::size_t begin, std::size_t end, double wall) {
  const sim::VineBenchParams& params = p.params;
  std::printf("%8s %8s %8s %8s %8s %8s  %s\n", "seed", "initial", "final", "t_det[s]", "dist[m]", "clear[m]",
              params.ceiling ? "flags / ceiling" : "flags");
  for (const auto& r : res) {
    std::string flags;
    flags += r.unveiled ? " unveiled" : "";
    flags += r.lost ? " lost" : "";
    flags += r.settled ? " settled" : "";
    flags += r.on_boundary_centred ? " centred" : "";
    flags += r.limits_ok ? "" : " LIMITS";
    if (params.ceiling) flags += "  ceiling " + std::to_string(r.ceiling).substr(0, 5);
    std::printf("%8llu %8.3f %8.3f %8.2f %8.3f %8.3f %s\n", static_cast<unsigned long long>(r.seed),
                r.initial_visible_fraction, r.final_visible_fraction, r.time_detection_s, r.final_distance_m,
                r.min_obstacle_clearance_m, flags.c_str());
  }
  const std::uint64_t first_seed = static_cast<std::uint64_t>(p.first);
  const std::string controller = sim::to_string(params.controller);
  const std::string latency = params.latency_s ? fmt_ms(*params.latency_s) : std::string("measured");
  std::printf("%s controller, v_c2 latency %s, %.1f s per scene, %zu scenes (seeds %lu-%lu), %.1f s wall on %d jobs\n",
              controller.c_str(), latency.c_str(), params.duration_s, s.scenes, static_cast<unsigned long>(first_seed + begin),
              static_cast<unsigned long>(first_seed + end - 1), wall, p.jobs);
  std::printf("  unveiled (final >= 0.9)     %zu (%.1f %%, 95 %% CI %.1f-%.1f %%)\n", s.unveiled,
              100.0 * sim::VineBenchSummary::rate(s.unveiled, s.scenes), 100.0 * s.unveiled_ci95.first,
              100.0 * s.unveiled_ci95.second);
  std::printf("  lost (detected, < 0.05)     %zu (%.1f %%, 95 %% CI %.1f-%.1f %%)\n", s.lost,
              100.0 * sim::VineBenchSummary::rate(s.lost, s.scenes), 100.0 * s.lost_ci95.first, 100.0 * s.lost_ci95.second);
  std::printf("  detected / settled / on boundary and centred  %zu / %zu / %zu\n", s.detected, s.settled, s.on_boundary_centred);
  std::printf("  final visible fraction      mean %.3f, min %.3f\n", s.final_visible_mean, s.final_visible_min);
  std::printf("  min obstacle clearance      %.3f m   joint limits %s\n", s.min_obstacle_clearance_m,
              s.limits_ok ? "respected" : "EXCEEDED");
  if (params.ceiling)
    std::printf("  ceiling >= 0.9              %zu (%.1f %%), ceiling mean %.3f, final/ceiling mean %.3f\n",
                s.ceiling_reached, 100.0 * sim::VineBenchSummary::rate(s.ceiling_reached, s.scenes), s.ceiling_mean,
                s.final_over_ceiling_mean);
}

int run(const Options& o) {
  const BenchPlan p = parse_plan(o);
  const auto [begin, end] = shard_range(static_cast<std::size_t>(p.n_scenes), p.shard_i, p.shard_k);
  if (!o.out.empty()) prepare_out(o.out, o.force);
  double wall = 0.0;
  const std::vector<sim::VineBenchScene> res = run_scenes(o, p, begin, end, &wall);
  const sim::VineBenchSummary s = sim::summarize_vine_bench(res, p.params.thresholds);
  const nlohmann::json j = summary_json(p, res, s, wall);
  const int rc = o.out.empty() ? 0 : write_out(o, p, res, j);
  if (o.json) {
    std::cout << j.dump() << std::endl;
    return rc;
  }
  if (res.empty()) {  // a shard of more shards than scenes
    std::printf("shard %zu/%zu of %ld scenes: no scene\n", p.shard_i, p.shard_k, p.n_scenes);
    return rc;
  }
  print_table(p, res, s, begin, end, wall);
  return rc;
}

const Registrar reg(
    "vine-bench",
    "The Section VI closed loop (`unveil vine`) on N random vine scenes, in parallel: unveiled / lost / settled "
    "rates with Wilson intervals, visible fractions, obstacle clearance; table or JSON on stdout",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("--scenes", o->scenes, "number of scenes N (required); scene k is random_scene(S + k)")->type_name("INT");
      sub.add_option("--first", o->first, "first seed S (default 1000)");
      sub.add_option("--controller", o->controller,
                     std::string("persistent-unveil (the paper's structure with an OOI memory, a normalised v_c2, a stand-off and a search; docs/controller.md), paper (eq. (1)-(11) exactly: v_c1 + v_c2), reach-only (v_c1 alone) or move-to-see (v_c1 + the Section V baseline: the gradient of the OOI count over a 3x3 array of virtual cameras) (default ") + kDefaultBenchController + ")");
      sub.add_option("--latency", o->latency,
                     "fixed v_c2 latency [ms], so that the figures do not depend on the machine's speed, or "
                     "'measured' (the pipeline's wall time) (default 50)");
      sub.add_option("--duration", o->duration, "simulated time per scene [s] (default 10)");
      sub.add_option("--jobs", o->jobs, "scenes run in parallel, one pipeline thread each (results do not depend on it) (default 1)")->type_name("INT");
      sub.add_option("--shard", o->shard,
                     "I/K: only the I-th (1-based) of K disjoint slices of the N scenes; shard 1 writes the CSV "
                     "headers, so the shards' CSVs concatenate to the whole run's");
      sub.add_option("--out", o->out,
                     "write DIR/scenes.csv (one row per scene), DIR/visible.csv (truth visible fraction per frame), "
                     "DIR/summary.json and the figures final_visible_hist.png, visible_over_time.png (skipped with a "
                     "note without matplotlib)");
      sub.add_option("--config", o->config,
                     "YAML file of control parameters, as `unveil vine --config` reads it: the gains of eq. (2)-(11) "
                     "and, under `persistent:`, the persistent-unveil additions (docs/controller.md)")
          ->type_name("FILE");
      sub.add_flag("--json", o->json, "one JSON object on stdout instead of the table");
      sub.add_flag("--ceiling", o->ceiling,
                   "per scene, also the best full-resolution visible fraction over the candidate views: positions "
                   "0.20-0.40 m from the ROI centre in 5 cm steps on the hemisphere facing the approach start (polar "
                   "angle 0-90 deg in 15 deg steps, round(14 sin) azimuths: 310 views), within 0.5 m of the stalk, "
                   "looking at the ROI centre, reachable by the camera IK within the joint limits, rendered at the "
                   "run's end time (310 full-resolution renders: tens of seconds more per scene)");
      sub.add_flag("--no-figures", o->no_figures, "with --out: no PNG figures");
      sub.add_flag("--force", o->force, "with --out: write into a non-empty directory");
      sub.add_flag("--quiet", o->quiet, "no progress on stderr");
      sub.get_option("--first")->type_name("INT");  // a seed, parsed from text like the counts
      sub.footer(
          "Per scene: final visible fraction = full-resolution truth at the end; detected = the pipeline found a stalk "
          "point in some frame; unveiled = final >= 0.9; lost = detected and final < 0.05; settled = camera speed "
          "(from consecutive 2 ms cycle poses) below 0.01 m/s and 0.05 rad/s over the whole last second; "
          "on_boundary_centred = final distance to the ROI centre in [r - 0.1 m, r + 5 mm] and theta < 0.05 rad; "
          "min obstacle clearance = smallest distance from the camera to any valid point of a rendered frame whose "
          "ground-truth label is not the stalk (the D435 reads nothing nearer than 0.1 m, so ~0.1 m means 0.1 m "
          "or less); limits_ok = joint speed and position limits respected.");
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
