// unveil vine: the closed loop of Section VI on the virtual rig (UR5e at 2 ms, D435 at 15 fps,
// pipeline, v_c2 sample-and-hold, wind), optionally recorded (--out DIR) with the paper's figures.
// The summary is JSON on stdout; a short table and progress go to stderr.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/recording.hpp"
#include "unveil/sim/vine_loop.hpp"

namespace fs = std::filesystem;

namespace unveil::app {

/// A Python 3 with matplotlib for the figure scripts: $UNVEIL_PYTHON, else python3 on PATH, else
/// /usr/bin/python3; empty when none imports matplotlib. Also used by `unveil vine-bench`.
std::string find_python() {
  std::vector<std::string> cands;
  if (const char* env = std::getenv("UNVEIL_PYTHON")) cands.push_back(env);
  cands.push_back("python3");
  cands.push_back("/usr/bin/python3");
  for (const auto& c : cands) {
    const std::string cmd = "'" + c + "' -c 'import matplotlib' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return c;
  }
  return {};
}

namespace {

struct Options {
  std::string scene_file, random_seed;
  std::string q0, base;
  std::string duration = "10";
  std::string wind;
  std::string rate = "paper", controller = "persistent-unveil";
  std::string out;
  std::string frame_every = "1", joints_every = "1";
  std::string latency = "50";
  std::string noise, seed = "0";
  std::string render = "columns";
  std::string range = "0.5";
  std::string v2_max;
  std::string low_pass = "v_c2";
  std::vector<std::string> outages;
  int threads = 0;
  bool no_figures = false, force = false, quiet = false;
  ControlOptions control;
};

long parse_int(const std::string& text, const std::string& what, long lo) { return parse_integer(text, what, lo, 9.0e15); }

/// The control parameters of the vine loop: sim::vine_control_params() (the paper's gains with the
/// loop's clamps), then --config, then the flags.
ControlParams resolve_vine_control(const ControlOptions& c, PersistentParams* persistent) {
  ControlParams p = sim::vine_control_params();
  if (!c.config.empty()) apply_control_yaml(c.config, p, nullptr, persistent);
  auto set = [](double& dst, const std::optional<double>& v) { if (v) dst = *v; };
  set(p.d_c, c.d_c); set(p.d_0, c.d_0); set(p.k, c.k); set(p.k_p, c.k_p); set(p.k_o, c.k_o);
  set(p.roi_radius, c.radius); set(p.r_hat_min, c.r_hat_min); set(p.lever_min, c.lever_min);
  const std::string err = p.validate();
  if (!err.empty()) throw Error("bad parameter: " + err);
  return p;
}

std::string figure_script() {
  if (const char* env = std::getenv("UNVEIL_VINE_FIGURES")) return env;
  return (fs::path(UNVEIL_PLOTS_DIR) / "vine_figures.py").string();
}

nlohmann::json summary_out(const sim::VineSummary& s) {
  nlohmann::json j = nlohmann::json::parse(sim::summary_json(sim::RecordingSetup{}, &s));
  j.erase("setup");
  j.erase("complete");
  return j;
}

/// Progress on stderr about once per simulated second.
struct Progress : sim::VineLoopObserver {
  sim::VineLoopObserver* next = nullptr;
  bool quiet = false;
  double next_print = 1.0;
  long last_n = 0;
  void on_frame(const sim::FrameRecord& f) override {
    if (f.pipeline) last_n = static_cast<long>(f.pipeline->v2.n);
    if (next) next->on_frame(f);
  }
  void on_cycle(const sim::CycleRecord& c) override {
    if (!quiet && c.t + 1e-9 >= next_print) {
      std::fprintf(stderr, "unveil vine: t = %4.1f s  distance %.3f m  theta %.3f rad  OOI points %ld\n", c.t,
                   c.distance_m, c.theta_rad, last_n);
      next_print += 1.0;
    }
    if (next) next->on_cycle(c);
  }
};

/// The scene of --scene, --random-scene or the default, with --wind; `name` gets how the summary
/// names it.
sim::VineScene load_vine_scene(const Options& o, std::string* name) {
  if (!o.scene_file.empty() && !o.random_seed.empty()) throw Error("give --scene or --random-scene, not both");
  sim::VineScene scene;
  *name = "default";
  if (!o.scene_file.empty()) {
    scene = sim::load_scene_yaml(o.scene_file);
    *name = o.scene_file;
  } else if (!o.random_seed.empty()) {
    const long s = parse_int(o.random_seed, "--random-scene", 0);
    scene = sim::random_scene(static_cast<std::uint64_t>(s));
    *name = "random:" + std::to_string(s);
  } else {
    scene = sim::default_scene();
  }
  if (!o.wind.empty()) {
    if (o.wind == "off") {
      scene.wind.amplitude = 0.0;
    } else {
      const auto w = parse_number_list(o.wind, 2, "--wind");
      scene.wind.amplitude = w[0];
      scene.wind.frequency = w[1];
    }
    if (const std::string e = scene.wind.validate(); !e.empty()) throw Error("--wind: " + e);
  }
  return scene;
}

/// The loop's configuration from the flags, checked; a --roi-radius also sets the scene's.
sim::VineLoopConfig loop_config(const Options& o, sim::VineScene& scene) {
  sim::VineLoopConfig cfg;
  cfg.duration_s = parse_number(o.duration, "--duration");
  cfg.rate = sim::parse_v2_rate(o.rate);
  cfg.controller = sim::parse_vine_controller(o.controller);
  cfg.loop.control = resolve_vine_control(o.control, &cfg.persistent);
  if (o.control.radius) scene.roi_radius = *o.control.radius;
  cfg.ooi_range_m = parse_number(o.range, "--ooi-range");
  if (o.low_pass == "u_c") cfg.loop.low_pass_input = LowPassInput::u_c;
  else if (o.low_pass == "v_c2") cfg.loop.low_pass_input = LowPassInput::v_c2;
  else throw Error("--low-pass: '" + o.low_pass + "' must be u_c or v_c2");
  cfg.threads = o.threads;
  if (o.render == "columns") cfg.render_columns = true;
  else if (o.render == "full") cfg.render_columns = false;
  else throw Error("--render: '" + o.render + "' must be columns or full");
  if (!o.v2_max.empty()) {
    if (o.v2_max == "off") {
      cfg.v_c2_max_linear = cfg.v_c2_max_angular = 0.0;
    } else {
      const auto v = parse_number_list(o.v2_max, 2, "--v2-max");
      cfg.v_c2_max_linear = v[0];
      cfg.v_c2_max_angular = v[1];
    }
  }
  for (const std::string& w : o.outages) {
    const auto v = parse_number_list(w, 2, "--camera-outage");
    cfg.camera_outages.emplace_back(v[0], v[1]);
  }
  if (o.latency != "measured") cfg.latency_s = parse_number(o.latency, "--latency") / 1000.0;
  if (!o.noise.empty()) cfg.render.noise_c = parse_number(o.noise, "--noise");
  cfg.render.seed = static_cast<std::uint64_t>(parse_int(o.seed, "--seed", 0));
  if (!o.q0.empty()) {
    const auto q = parse_number_list(o.q0, 6, "--q0");
    cfg.q0 = Eigen::Map<const JointVector>(q.data());
  }
  if (!o.base.empty()) {
    const auto b = parse_number_list(o.base, 4, "--base");
    cfg.T_world_base = sim::base_from_xyz_yaw(b[0], b[1], b[2], b[3]);
  }
  if (const std::string e = cfg.validate(); !e.empty()) throw Error("bad parameter: " + e);
  return cfg;
}

/// --out: the recording's writer (the directory refused when it is a file, or not empty without
/// --force) and scene.yaml; null without --out.
std::unique_ptr<sim::RecordingWriter> open_recording(const Options& o, const sim::VineScene& scene,
                                                     const std::string& scene_name, const sim::VineLoopConfig& cfg,
                                                     const sim::RecordingOptions& ro) {
  if (o.out.empty()) return nullptr;
  std::error_code ec;
  if (fs::exists(o.out, ec)) {
    if (!fs::is_directory(o.out, ec)) throw Error("--out " + o.out + ": exists and is not a directory");
    if (!fs::is_empty(o.out, ec) && !o.force)
      throw Error("--out " + o.out + ": directory is not empty (use --force to write into it)");
    if (o.force) fs::remove_all(fs::path(o.out) / "frames", ec);
  }
  sim::RecordingSetup setup;
  setup.scene = scene_name;
  setup.control = cfg.loop.control;
  setup.control.roi_radius = scene.roi_radius;
  setup.ooi_range_m = cfg.ooi_range_m;
  setup.every = cfg.every;
  setup.camera_fps = cfg.camera_fps;
  setup.robot_period = cfg.loop.robot_period;
  setup.low_pass_pole = cfg.loop.low_pass_pole;
  setup.low_pass_input = to_string(cfg.loop.low_pass_input);
  setup.rate = sim::to_string(cfg.rate);
  setup.controller = sim::to_string(cfg.controller);
  setup.roi_center_world = scene.roi_center_world();
  setup.T_world_base = cfg.T_world_base;
  setup.T_flange_cam = cfg.T_flange_cam;
  auto writer = std::make_unique<sim::RecordingWriter>(o.out, setup, ro);
  write_file_atomic((fs::path(o.out) / "scene.yaml").string(), sim::scene_to_yaml(scene));
  return writer;
}

void print_summary(const sim::VineSummary& s, const std::string& scene_name) {
  std::fprintf(stderr,
               "unveil vine: %s controller, rate %s, %s, %.1f s simulated in %.2f s wall\n"
               "  distance to the ROI centre  %.3f m -> %.4f m (r = %.2f m)\n"
               "  centring angle theta        %.3f rad -> %.4f rad\n"
               "  visible OOI points          %ld at first detection (t = %.2f s) -> %ld at the end\n"
               "  visible fraction (truth)    %.3f -> %.3f\n"
               "  time to ROI / to settle     %.2f s / %.2f s\n"
               "  pipeline ms (median / max)  %.1f / %.1f   joint limits %s (speed ratio %.3f)\n",
               s.controller.c_str(), s.rate.c_str(), scene_name.c_str(), s.duration_s, s.wall_s,
               s.start_distance_m, s.final_distance_m, s.roi_radius_m, s.start_theta_rad, s.final_theta_rad,
               s.visible_first_detection, s.time_detection_s, s.visible_final, s.initial_visible_fraction,
               s.final_visible_fraction, s.time_roi_s, s.time_settle_s, s.median_pipeline_ms, s.max_pipeline_ms,
               s.limits_ok ? "respected" : "EXCEEDED", s.max_joint_speed_ratio);
}

/// The recording's figures by the Python script: 1 when there is no Python with matplotlib or the
/// script failed, else 0.
int write_figures(const Options& o) {
  const std::string py = find_python();
  const std::string script = figure_script();
  if (py.empty()) {
    std::cerr << "unveil vine: no Python 3 with matplotlib (set UNVEIL_PYTHON); the recording is written, the "
                 "figures are not (rerun with --no-figures to skip them)"
              << std::endl;
    return 1;
  }
  const std::string cmd = "'" + py + "' '" + script + "' '" + o.out + "' 1>&2";
  if (std::system(cmd.c_str()) != 0) {
    std::cerr << "unveil vine: the figure script failed: " << cmd << std::endl;
    return 1;
  }
  if (!o.quiet)
    std::cerr << "unveil vine: figures in " << o.out << "/fig7_views.png fig8a_path.png fig8b_visible.png fig9_distance.png"
              << std::endl;
  return 0;
}

int run(const Options& o) {
  std::string scene_name;
  sim::VineScene scene = load_vine_scene(o, &scene_name);
  const sim::VineLoopConfig cfg = loop_config(o, scene);
  sim::RecordingOptions ro;
  ro.frame_every = static_cast<int>(parse_int(o.frame_every, "--frame-every", 1));
  ro.joints_every = static_cast<int>(parse_int(o.joints_every, "--joints-every", 1));
  const std::unique_ptr<sim::RecordingWriter> writer = open_recording(o, scene, scene_name, cfg, ro);

  Progress progress;
  progress.quiet = o.quiet;
  progress.next = writer.get();
  const sim::VineSummary s = sim::run_vine_loop(scene, cfg, &progress);
  if (writer) writer->finish(s);

  nlohmann::json j = summary_out(s);
  j["scene"] = scene_name;
  if (writer) j["out"] = o.out;
  if (!o.quiet) print_summary(s, scene_name);
  const int rc = (writer && !o.no_figures) ? write_figures(o) : 0;
  std::cout << j.dump() << std::endl;
  return rc;
}

const Registrar reg(
    "vine",
    "The closed loop of Section VI on the virtual rig: UR5e (2 ms) + D435 (15 fps) + pipeline + v_c2, on the mock vine; "
    "summary JSON on stdout, recording with --out",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("--scene", o->scene_file, "scene YAML (default: the built-in scene, = data/vine/scene.yaml)");
      sub.add_option("--random-scene", o->random_seed, "a seeded random vine scene instead")->type_name("INT");
      sub.add_option("--q0", o->q0, "start joints Q1,...,Q6 [rad] (default: IK to the scene's approach start)");
      sub.add_option("--base", o->base, "UR5e base in the world X,Y,Z,YAW [m, rad] (default 0.4,-0.6,0.75,pi/2)");
      sub.add_option("--duration", o->duration, "simulated time [s] (default 10)");
      sub.add_option("--wind", o->wind, "leaf sway AMPLITUDE,FREQUENCY [rad, Hz], or off (default: the scene's, 0.08,0.5)");
      sub.add_option("--rate", o->rate,
                     "paper: v_c2 once per frame, held from capture + --latency; every-cycle: recomputed every "
                     "2 ms from the latest frame (default paper)");
      sub.add_option("--controller", o->controller, "persistent-unveil (the paper's structure with an OOI memory, a normalised v_c2, a stand-off and a search; docs/controller.md), paper (eq. (1)-(11) exactly: v_c1 + v_c2), reach-only (v_c1 alone) or move-to-see (v_c1 + the Section V baseline: the gradient of the OOI count over a 3x3 array of virtual cameras) (default persistent-unveil)");
      sub.add_option("--out", o->out, "record the run into DIR (frames/, frames.csv, joints.csv, twists.csv, summary.json, figures)");
      sub.add_option("--frame-every", o->frame_every, "with --out: write every N-th frame's PCD (default 1)")->type_name("INT");
      sub.add_option("--joints-every", o->joints_every, "with --out: joints/twists row every N cycles (default 1 = 2 ms)")->type_name("INT");
      sub.add_option("--latency", o->latency,
                     "v_c2 latency [ms]: fixed, so that two runs give the same figures on any machine, or 'measured' "
                     "(each frame's pipeline wall time: the trajectory then depends on the machine's speed) (default 50)");
      sub.add_option("--noise", o->noise, "depth noise c of sigma = c z^2 [1/m] (default 0.0025)");
      sub.add_option("--seed", o->seed, "noise seed of the first frame (frame k uses SEED + k) (default 0)")->type_name("INT");
      sub.add_option("--render", o->render,
                     "columns: render only the pixels the 5x undersampling keeps (same rays); full: 1280x720 then "
                     "undersample (default columns)");
      sub.add_option("--v2-max", o->v2_max,
                     "saturation of v_c2 V,W [m/s, rad/s] keeping its direction, or off (the paper's raw v_c2) "
                     "(default 0.1,0.5)");
      sub.add_option("--low-pass", o->low_pass,
                     "what the low-pass filter (pole -2.5) smooths: v_c2 (only the camera-rate term; v_c1 goes "
                     "straight to the stepper) or u_c (the whole sum) (default v_c2)");
      sub.add_option("--ooi-range", o->range, "detection range of the stalk [m] (default 0.5, Section VI)");
      sub.add_option("--threads", o->threads, "pipeline threads (0: all)");
      sub.add_option("--camera-outage", o->outages,
                     "T0,T1 [s]: no frame arrives in [T0, T1) (a dropped camera stream; repeatable)");
      sub.add_flag("--no-figures", o->no_figures, "with --out: no PNG figures");
      sub.add_flag("--force", o->force, "with --out: write into a non-empty directory");
      sub.add_flag("--quiet", o->quiet, "no progress or table on stderr");
      o->control.add_to(sub);
      {  // the vine loop's own clamp defaults (sim::vine_control_params), not the library's
        const ControlParams v = sim::vine_control_params();
        sub.get_option("--r-hat-min")
            ->description("smallest r_hat the barrier is evaluated at [m] (vine default " + CLI::detail::to_string(v.r_hat_min) + ")");
        sub.get_option("--lever-min")
            ->description("smallest lever arm |p_hat - p_i| in eq. (9) [m] (vine default " + CLI::detail::to_string(v.lever_min) +
                          "; the library's is 1e-3)");
      }
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
