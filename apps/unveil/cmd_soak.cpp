// unveil soak: the closed loop of Section VI (run_vine_loop) on consecutive random vine scenes with
// wind, for a given total of simulated time, each run with a camera outage part-way. Per run it checks, with an observer on every robot cycle and frame:
//   - dropped: during the outage, once the held v_c2 is older than the stepper's timeout, the loop
//     runs on v_c1 alone (the v_c2 used is 0 and the summary counts stale cycles);
//   - resumed: the first frame after the outage is used again (the v_c2 of the first cycle after
//     its arrival is that frame's saturated v_c2; observable when it is non-zero);
//   - limits: VineSummary.limits_ok (joint speeds and positions), every twist finite;
// and reports the process's resident memory (VmRSS, VmHWM of /proc/self/status) after the first
// run and at the end: a leak would show as growth over the runs.
// JSON on stdout (--json: nothing else); progress per run on stderr. Exit 1 when a check failed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/sim/vine_loop.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string minutes = "10";
  std::string run_seconds = "30";
  std::string outage = "0.45,1.5";
  std::string seed = "1";
  std::string latency = "50";
  std::string start_distance;
  int threads = 0;
  bool json = false;
};

/// VmRSS and VmHWM of this process [kB] (Linux; 0 when unavailable).
struct Memory {
  long rss_kb = 0, hwm_kb = 0;
};
Memory memory_now() {
  Memory m;
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    long v = 0;
    if (key == "VmRSS:" && in >> v) m.rss_kb = v;
    else if (key == "VmHWM:" && in >> v) m.hwm_kb = v;
    std::string rest;
    std::getline(in, rest);
  }
  return m;
}

/// Watches one run around its outage [t0, t1).
struct OutageWatch : sim::VineLoopObserver {
  double t0 = 0, t1 = 0, timeout = 0.2, latency = 0.05, dt = 0.002;
  double max_lin = 0.1, max_ang = 0.5;
  // before the outage
  bool v_c2_before = false;           ///< a non-zero v_c2 was in use when the outage began
  double last_capture_before = -1.0;  ///< capture time of the last frame before the outage
  // during
  long cycles_in_outage = 0, zero_after_timeout = 0, cycles_after_timeout = 0, held_before_timeout = 0;
  long frames_in_outage = 0;
  // after
  bool have_resume_frame = false;
  double resume_arrival = 0.0;
  Twist resume_v_c2 = Twist::Zero();
  bool resume_checked = false, resumed = false;
  long nonzero_after = 0;
  // always
  bool finite = true;
  Twist last_used = Twist::Zero();

  void on_frame(const sim::FrameRecord& f) override {
    if (f.t_capture < t0) last_capture_before = f.t_capture;
    if (f.t_capture >= t0 && f.t_capture < t1) ++frames_in_outage;  // must never happen
    if (f.t_capture >= t1 && !have_resume_frame && f.pipeline) {
      have_resume_frame = true;
      resume_arrival = f.t_arrival;
      resume_v_c2 = sim::saturate_v_c2(f.pipeline->v2.v_c2, max_lin, max_ang);
    }
  }
  void on_cycle(const sim::CycleRecord& c) override {
    finite = finite && c.v_c1.allFinite() && c.v_c2.allFinite() && c.u_c.allFinite() && c.u_c_filtered.allFinite() &&
             c.qdot.allFinite() && c.q.allFinite();
    const bool nonzero = c.v_c2.cwiseAbs().maxCoeff() > 0.0;
    if (c.t < t0) {
      v_c2_before = nonzero;
    } else if (c.t < t1) {
      ++cycles_in_outage;
      // The held sample's age is t - capture; it is stale once that exceeds the timeout.
      const double age = c.t - last_capture_before;
      if (age > timeout + dt) {
        ++cycles_after_timeout;
        zero_after_timeout += nonzero ? 0 : 1;
      } else if (age < timeout - dt && nonzero) {
        ++held_before_timeout;
      }
    } else {
      nonzero_after += nonzero ? 1 : 0;
      if (have_resume_frame && !resume_checked && c.t >= resume_arrival + dt) {
        resume_checked = true;
        resumed = c.v_c2 == resume_v_c2;
      }
    }
    last_used = c.v_c2;
  }
};

/// The soak's parameters, parsed and checked.
struct SoakPlan {
  double minutes = 0.0, run_s = 0.0;
  double frac = 0.0, len = 0.0;  ///< the outage starts at frac of each run and lasts len [s]
  std::uint64_t seed = 0;
  double latency_ms = 0.0;
  double start_d = 0.0;  ///< 0: the scene's approach start
  int runs = 0;
};

SoakPlan parse_plan(const Options& o) {
  SoakPlan p;
  p.minutes = parse_number(o.minutes, "--minutes");
  p.run_s = parse_number(o.run_seconds, "--run-seconds");
  if (!(p.minutes > 0.0) || p.minutes > 1e4) throw Error("--minutes: must be positive");
  if (!(p.run_s >= 1.0) || p.run_s > 3600.0) throw Error("--run-seconds: must be between 1 and 3600");
  const auto ow = parse_number_list(o.outage, 2, "--outage");
  p.frac = ow[0];
  p.len = ow[1];
  if (!(p.frac > 0.0 && p.frac < 1.0)) throw Error("--outage: the start fraction must be in (0, 1)");
  if (!(p.len > 0.0) || p.frac * p.run_s + p.len >= p.run_s) throw Error("--outage: the outage must end before the run does");
  const double seed_d = parse_number(o.seed, "--seed");
  if (seed_d < 0 || seed_d != std::floor(seed_d)) throw Error("--seed: must be an integer >= 0");
  p.seed = static_cast<std::uint64_t>(seed_d);
  p.latency_ms = parse_number(o.latency, "--latency");
  if (!o.start_distance.empty()) {
    p.start_d = parse_number(o.start_distance, "--start-distance");
    if (!(p.start_d > 0.0)) throw Error("--start-distance: must be positive");
  }
  p.runs = static_cast<int>(std::ceil(p.minutes * 60.0 / p.run_s - 1e-9));
  return p;
}

/// Run k's scene: random_scene(seed + k), always with wind, optionally started nearer.
sim::VineScene soak_scene(const SoakPlan& p, int k) {
  sim::VineScene scene = sim::random_scene(p.seed + static_cast<std::uint64_t>(k));
  if (!(scene.wind.amplitude > 0.0)) scene.wind.amplitude = 0.08;  // always with wind
  if (p.start_d > 0.0) {  // start nearer, on the line from the ROI centre to the scene's start
    const Eigen::Vector3d c = scene.roi_center_world();
    Eigen::Vector3d eye = scene.approach_start.pose ? Eigen::Vector3d(scene.approach_start.pose->head<3>())
                                                    : scene.approach_start.eye_world;
    scene.approach_start.eye_world = c + (eye - c).normalized() * p.start_d;
    scene.approach_start.target_world.reset();
    scene.approach_start.pose.reset();
  }
  return scene;
}

/// Run k's loop: the fixed latency (the same run on a loaded machine) and the camera outage.
sim::VineLoopConfig soak_config(const Options& o, const SoakPlan& p, int k) {
  sim::VineLoopConfig cfg;
  cfg.duration_s = p.run_s;
  cfg.threads = o.threads;
  cfg.latency_s = p.latency_ms / 1000.0;  // deterministic: the same run on a loaded machine
  cfg.full_truth = false;
  cfg.render.seed = p.seed + static_cast<std::uint64_t>(k) * 1000;
  const double t0 = std::round(p.frac * p.run_s * 1000.0) / 1000.0;
  cfg.camera_outages = {{t0, t0 + p.len}};
  if (const std::string e = cfg.validate(); !e.empty()) throw Error("bad parameter: " + e);
  return cfg;
}

OutageWatch outage_watch(const sim::VineLoopConfig& cfg) {
  OutageWatch watch;
  watch.t0 = cfg.camera_outages.front().first;
  watch.t1 = cfg.camera_outages.front().second;
  watch.timeout = cfg.loop.stepper.v_c2_timeout;
  watch.dt = cfg.loop.robot_period;
  watch.max_lin = cfg.v_c2_max_linear;
  watch.max_ang = cfg.v_c2_max_angular;
  return watch;
}

/// What one run showed.
struct RunVerdict {
  bool drop_obs = false;    ///< dropping v_c2 was observable: a non-zero v_c2 was in use as the outage began
  bool dropped = false;     ///< v_c2 was 0 on every cycle after the timeout, counted as stale
  bool resume_obs = false;  ///< the first v_c2 after the outage was non-zero
  bool ok = false;
};

RunVerdict judge_run(const sim::VineSummary& s, const OutageWatch& watch) {
  RunVerdict v;
  v.drop_obs = watch.v_c2_before;
  v.dropped = watch.cycles_after_timeout > 0 && watch.zero_after_timeout == watch.cycles_after_timeout &&
              s.stale_cycles >= watch.cycles_after_timeout;
  v.resume_obs = watch.resume_checked && watch.resume_v_c2.cwiseAbs().maxCoeff() > 0.0;
  v.ok = s.limits_ok && watch.finite && watch.frames_in_outage == 0 && v.dropped &&
         (!watch.resume_checked || watch.resumed) && s.frames_dropped > 0;
  return v;
}

/// The sums over the runs.
struct SoakTotals {
  bool ok = true;
  double simulated = 0.0;
  long stale = 0, frames = 0, dropped_frames = 0;
  int resumed_runs = 0, resume_observable = 0, dropped_runs = 0, drop_observable = 0, limit_failures = 0;
  double max_speed_ratio = 0.0, min_margin = 1e9;

  void add(const sim::VineSummary& s, const OutageWatch& watch, const RunVerdict& v) {
    simulated += s.duration_s;
    ok = ok && v.ok;
    stale += s.stale_cycles;
    frames += s.frames;
    dropped_frames += s.frames_dropped;
    drop_observable += v.drop_obs ? 1 : 0;
    dropped_runs += v.dropped ? 1 : 0;
    resume_observable += v.resume_obs ? 1 : 0;
    resumed_runs += (v.resume_obs && watch.resumed) ? 1 : 0;
    limit_failures += s.limits_ok ? 0 : 1;
    max_speed_ratio = std::max(max_speed_ratio, s.max_joint_speed_ratio);
    min_margin = std::min(min_margin, s.min_limit_margin_rad);
  }
};

nlohmann::json run_json(int k, const SoakPlan& p, const sim::VineSummary& s, const OutageWatch& watch,
                        const RunVerdict& v, const Memory& mnow) {
  nlohmann::json r;
  r["run"] = k;
  r["scene_seed"] = p.seed + static_cast<std::uint64_t>(k);
  r["outage"] = {watch.t0, watch.t1};
  r["frames"] = s.frames;
  r["frames_dropped"] = s.frames_dropped;
  r["stale_cycles"] = s.stale_cycles;
  r["outage_cycles_after_timeout"] = watch.cycles_after_timeout;
  r["outage_cycles_v_c2_zero"] = watch.zero_after_timeout;
  r["outage_cycles_held_before_timeout"] = watch.held_before_timeout;
  r["v_c2_in_use_at_outage"] = v.drop_obs;
  r["dropped"] = v.dropped;
  r["resume_v_c2_nonzero"] = v.resume_obs;
  r["resumed"] = watch.resume_checked && watch.resumed;
  r["cycles_v_c2_nonzero_after"] = watch.nonzero_after;
  r["limits_ok"] = s.limits_ok;
  r["max_joint_speed_ratio"] = s.max_joint_speed_ratio;
  r["min_limit_margin_rad"] = s.min_limit_margin_rad;
  r["visible_max"] = s.visible_max;
  r["final_distance_m"] = s.final_distance_m;
  r["wall_s"] = s.wall_s;
  r["rss_kb"] = mnow.rss_kb;
  r["ok"] = v.ok;
  return r;
}

void print_run_line(int k, const SoakPlan& p, const sim::VineSummary& s, const OutageWatch& watch, const RunVerdict& v,
                    const Memory& mnow) {
  std::fprintf(stderr,
               "unveil soak: run %d/%d scene %llu: %.0f s, %d frames (%d dropped), stale %ld, dropped %s, "
               "resumed %s, limits %s, RSS %ld kB, %.0f s wall\n",
               k + 1, p.runs, static_cast<unsigned long long>(p.seed + static_cast<std::uint64_t>(k)), s.duration_s,
               s.frames, s.frames_dropped, s.stale_cycles, v.dropped ? "yes" : "NO",
               !watch.resume_checked ? "n/a" : watch.resumed ? (v.resume_obs ? "yes" : "yes (v_c2 = 0)") : "NO",
               s.limits_ok ? "ok" : "EXCEEDED", mnow.rss_kb, s.wall_s);
}

nlohmann::json soak_json(const SoakPlan& p, const SoakTotals& t, double wall, const Memory& after_first,
                         const Memory& end, const nlohmann::json& per_run) {
  nlohmann::json j;
  j["ok"] = t.ok;
  j["runs"] = p.runs;
  j["simulated_minutes"] = t.simulated / 60.0;
  j["run_seconds"] = p.run_s;
  j["outage_s"] = p.len;
  j["wall_s"] = wall;
  j["frames"] = t.frames;
  j["frames_dropped"] = t.dropped_frames;
  j["stale_cycles"] = t.stale;
  j["runs_dropped"] = t.dropped_runs;
  j["runs_v_c2_in_use_at_outage"] = t.drop_observable;
  j["runs_resumed_nonzero"] = t.resumed_runs;
  j["runs_resume_nonzero_observable"] = t.resume_observable;
  j["limit_failures"] = t.limit_failures;
  j["max_joint_speed_ratio"] = t.max_speed_ratio;
  j["min_limit_margin_rad"] = t.min_margin;
  j["rss_kb_after_first_run"] = after_first.rss_kb;
  j["hwm_kb_after_first_run"] = after_first.hwm_kb;
  j["rss_kb_end"] = end.rss_kb;
  j["hwm_kb_end"] = end.hwm_kb;
  j["per_run"] = per_run;
  return j;
}

int run(const Options& o) {
  const SoakPlan p = parse_plan(o);
  const auto w0 = std::chrono::steady_clock::now();
  Memory after_first;
  nlohmann::json per_run = nlohmann::json::array();
  SoakTotals t;
  for (int k = 0; k < p.runs; ++k) {
    const sim::VineScene scene = soak_scene(p, k);
    const sim::VineLoopConfig cfg = soak_config(o, p, k);
    OutageWatch watch = outage_watch(cfg);
    const sim::VineSummary s = sim::run_vine_loop(scene, cfg, &watch);
    if (k == 0) after_first = memory_now();
    const RunVerdict v = judge_run(s, watch);
    t.add(s, watch, v);
    const Memory mnow = memory_now();
    per_run.push_back(run_json(k, p, s, watch, v, mnow));
    if (!o.json) print_run_line(k, p, s, watch, v, mnow);
  }
  const Memory end = memory_now();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  if (!o.json)
    std::fprintf(stderr,
                 "unveil soak: %d runs, %.1f simulated minutes in %.0f s wall: %s; stale cycles %ld, v_c2 dropped in "
                 "%d/%d runs, resumed (non-zero) in %d/%d observable, limit failures %d (max speed ratio %.3f); "
                 "RSS %ld kB after run 1 -> %ld kB at the end (peak %ld -> %ld kB)\n",
                 p.runs, t.simulated / 60.0, wall, t.ok ? "ok" : "FAILED", t.stale, t.dropped_runs, p.runs,
                 t.resumed_runs, t.resume_observable, t.limit_failures, t.max_speed_ratio, after_first.rss_kb,
                 end.rss_kb, after_first.hwm_kb, end.hwm_kb);
  std::cout << soak_json(p, t, wall, after_first, end, per_run).dump() << std::endl;
  return t.ok ? 0 : 1;
}

const Registrar reg("soak",
                    "Soak run: the closed loop on consecutive random vine scenes with wind and a camera outage in each; "
                    "checks v_c2 dropped and resumed, limits, memory",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("--minutes", o->minutes, "total simulated time [min] (default 10)");
                      sub.add_option("--run-seconds", o->run_seconds, "simulated time of each run [s] (default 30)");
                      sub.add_option("--outage", o->outage,
                                     "FRACTION,SECONDS: the outage starts at FRACTION of each run and lasts SECONDS "
                                     "(default 0.45,1.5)");
                      sub.add_option("--seed", o->seed, "scene seed of the first run; run k uses SEED + k (default 1)")->type_name("INT");
                      sub.add_option("--latency", o->latency, "fixed v_c2 latency [ms] (default 50)");
                      sub.add_option("--start-distance", o->start_distance,
                                     "start each run this far [m] from the ROI centre, looking at it (default: the "
                                     "scene's approach start, ~0.95 m, outside the stalk's detection range)");
                      sub.add_option("--threads", o->threads, "pipeline threads (0: all)");
                      sub.add_flag("--json", o->json, "only the JSON summary on stdout (no progress)");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
