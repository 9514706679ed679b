// unveil vine-bench: the closed loop of Section VI (`unveil vine`) on N random vine scenes, one loop
// per scene, scenes in parallel; the aggregate on stdout (a table, or one JSON object with --json),
// and with --out DIR the per-scene CSV, the per-frame truth, summary.json and two figures.
// The library side is lib/include/unveil/sim/vine_bench.hpp (definitions of every per-scene value).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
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
  bool json = false, ceiling = false, no_figures = false, force = false, quiet = false;
};

std::string figure_script() {
  if (const char* env = std::getenv("UNVEIL_VINE_BENCH_FIGURES")) return env;
  return (fs::path(__FILE__).parent_path().parent_path() / "plots" / "vine_bench_figures.py").string();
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

int run(const Options& o) {
  if (o.scenes.empty()) throw Error("--scenes N is required");
  const long n_scenes = parse_integer(o.scenes, "--scenes", 1, 1e9);
  const long first = parse_integer(o.first, "--first", 0, 9.0e15);
  const int jobs = static_cast<int>(parse_integer(o.jobs, "--jobs", 1, 1024));
  sim::VineBenchParams params;
  params.controller = sim::parse_vine_controller(o.controller);
  if (o.latency == "measured") {
    params.latency_s.reset();
  } else {
    const double ms = parse_number(o.latency, "--latency");
    if (ms < 0.0) throw Error("--latency: '" + o.latency + "' must be >= 0 [ms] or 'measured'");
    params.latency_s = ms / 1000.0;
  }
  params.duration_s = parse_number(o.duration, "--duration");
  if (!(params.duration_s > 0.0)) throw Error("--duration: '" + o.duration + "' must be positive [s]");
  params.ceiling = o.ceiling;
  if (const std::string e = params.validate(); !e.empty()) throw Error("bad parameter: " + e);

  std::size_t shard_i = 1, shard_k = 1;
  if (!o.shard.empty()) {
    const auto slash = o.shard.find('/');
    if (slash == std::string::npos) throw Error("--shard '" + o.shard + "': must be I/K, e.g. 2/8");
    shard_i = static_cast<std::size_t>(parse_integer(o.shard.substr(0, slash), "--shard I", 1, 1e9));
    shard_k = static_cast<std::size_t>(parse_integer(o.shard.substr(slash + 1), "--shard K", 1, 1e9));
    if (shard_i > shard_k) throw Error("--shard '" + o.shard + "': I must be between 1 and K");
  }
  const auto [begin, end] = shard_range(static_cast<std::size_t>(n_scenes), shard_i, shard_k);
  if (!o.out.empty()) prepare_out(o.out, o.force);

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
  const std::uint64_t first_seed = static_cast<std::uint64_t>(first);
  const std::vector<sim::VineBenchScene> res = sim::run_vine_bench(first_seed, begin, end, params, jobs, progress);
  const double wall = elapsed();
  const sim::VineBenchSummary s = sim::summarize_vine_bench(res, params.thresholds);
  const std::string controller = sim::to_string(params.controller);

  nlohmann::json j;
  put_vine_bench_summary(j, res, s, params.ceiling);
  j["scenes_total"] = n_scenes;
  j["first"] = first;
  j["controller"] = controller;
  j["latency_ms"] = params.latency_s ? nlohmann::json(*params.latency_s * 1000.0) : nlohmann::json("measured");
  j["duration_s"] = params.duration_s;
  j["jobs"] = jobs;
  j["shard"] = std::to_string(shard_i) + "/" + std::to_string(shard_k);
  j["wall_s"] = wall;

  int rc = 0;
  if (!o.out.empty()) {
    const fs::path dir(o.out);
    std::string csv = shard_i == 1 ? sim::vine_bench_csv_header(params.ceiling) : std::string();
    std::string vis = shard_i == 1 ? sim::vine_visible_csv_header() : std::string();
    for (const auto& r : res) {
      csv += sim::vine_bench_csv_row(r, controller, params.ceiling);
      vis += sim::vine_visible_csv_rows(r);
    }
    write_file_atomic((dir / "scenes.csv").string(), csv);
    write_file_atomic((dir / "visible.csv").string(), vis);
    write_file_atomic((dir / "summary.json").string(), j.dump(2) + "\n");
    if (!o.no_figures) {
      const std::string py = find_python();
      const std::string script = figure_script();
      if (py.empty()) {
        std::cerr << "unveil vine-bench: no Python 3 with matplotlib (set UNVEIL_PYTHON): the CSVs and summary.json "
                     "are written, the figures are not"
                  << std::endl;
      } else if (shard_i != 1) {
        if (!o.quiet) std::cerr << "unveil vine-bench: shard " << shard_i << ": no figures (no CSV header); plot the concatenated CSVs" << std::endl;
      } else {
        const std::string cmd = "'" + py + "' '" + script + "' '" + dir.string() + "' 1>&2";
        if (std::system(cmd.c_str()) != 0) {
          std::cerr << "unveil vine-bench: the figure script failed: " << cmd << std::endl;
          rc = 1;
        } else if (!o.quiet) {
          std::cerr << "unveil vine-bench: figures in " << o.out << "/final_visible_hist.png visible_over_time.png" << std::endl;
        }
      }
    }
  }

  if (o.json) {
    std::cout << j.dump() << std::endl;
    return rc;
  }
  if (res.empty()) {  // a shard of more shards than scenes
    std::printf("shard %zu/%zu of %ld scenes: no scene\n", shard_i, shard_k, n_scenes);
    return rc;
  }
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
  const std::string latency = params.latency_s ? fmt_ms(*params.latency_s) : std::string("measured");
  std::printf("%s controller, v_c2 latency %s, %.1f s per scene, %zu scenes (seeds %lu-%lu), %.1f s wall on %d jobs\n",
              controller.c_str(), latency.c_str(), params.duration_s, s.scenes, static_cast<unsigned long>(first_seed + begin),
              static_cast<unsigned long>(first_seed + end - 1), wall, jobs);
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
  return rc;
}

const Registrar reg(
    "vine-bench",
    "The Section VI closed loop (`unveil vine`) on N random vine scenes, in parallel: unveiled / lost / settled "
    "rates with Wilson intervals, visible fractions, obstacle clearance; table or JSON on stdout",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("--scenes", o->scenes, "number of scenes N (required); scene k is random_scene(S + k)");
      sub.add_option("--first", o->first, "first seed S (default 1000)");
      sub.add_option("--controller", o->controller,
                     std::string("persistent-unveil (the paper's structure with an OOI memory, a normalised v_c2, a stand-off and a search; docs/controller.md), paper (eq. (1)-(11) exactly: v_c1 + v_c2) or reach-only (v_c1 alone) (default ") + kDefaultBenchController + ")");
      sub.add_option("--latency", o->latency,
                     "fixed v_c2 latency [ms], so that the figures do not depend on the machine's speed, or "
                     "'measured' (the pipeline's wall time) (default 50)");
      sub.add_option("--duration", o->duration, "simulated time per scene [s] (default 10)");
      sub.add_option("--jobs", o->jobs, "scenes run in parallel, one pipeline thread each (results do not depend on it) (default 1)");
      sub.add_option("--shard", o->shard,
                     "I/K: only the I-th (1-based) of K disjoint slices of the N scenes; shard 1 writes the CSV "
                     "headers, so the shards' CSVs concatenate to the whole run's");
      sub.add_option("--out", o->out,
                     "write DIR/scenes.csv (one row per scene), DIR/visible.csv (truth visible fraction per frame), "
                     "DIR/summary.json and the figures final_visible_hist.png, visible_over_time.png (skipped with a "
                     "note without matplotlib)");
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
