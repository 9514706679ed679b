#include "unveil/sim/vine_bench.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "unveil/control/params.hpp"
#include "unveil/core/error.hpp"
#include "unveil/robot/ur5e.hpp"
#include "unveil/sim/paper_sim.hpp"

namespace unveil::sim {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// What the benchmark needs from the loop besides its summary: the camera speed over the last
/// second (consecutive cycle poses), the obstacle clearance and the per-frame truth.
struct BenchObserver : VineLoopObserver {
  double window_start = 0.0;  ///< intervals starting at or after this time count [s]
  bool have_prev = false;
  Eigen::Isometry3d prev = Eigen::Isometry3d::Identity();
  double prev_t = 0.0;
  double max_linear = 0.0, max_angular = 0.0;
  double clearance = std::numeric_limits<double>::infinity();
  std::vector<VisibleSample> visible;

  void interval_to(const Eigen::Isometry3d& pose, double t) {
    if (have_prev && prev_t >= window_start - 1e-9 && t > prev_t) {
      const double dt = t - prev_t;
      max_linear = std::max(max_linear, (pose.translation() - prev.translation()).norm() / dt);
      const Eigen::AngleAxisd aa(prev.linear().transpose() * pose.linear());
      max_angular = std::max(max_angular, std::abs(aa.angle()) / dt);
    }
    prev = pose;
    prev_t = t;
    have_prev = true;
  }
  void on_cycle(const CycleRecord& c) override { interval_to(c.T_world_cam, c.t); }
  void on_frame(const FrameRecord& f) override {
    VisibleSample v;
    v.t = f.t_capture;
    v.visible_fraction = f.truth.visible_fraction;
    v.ooi_points = f.pipeline ? static_cast<long>(f.pipeline->v2.n) : 0;
    visible.push_back(v);
    if (!f.frame) return;
    for (const Point& p : f.frame->points) {
      if (!is_valid(p) || p.label == kOoiLabel) continue;
      const double d = std::sqrt(static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y +
                                 static_cast<double>(p.z) * p.z);
      clearance = std::min(clearance, d);
    }
  }
};

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string VineBenchParams::validate() const {
  if (!std::isfinite(duration_s) || duration_s <= 0.0) return invalid_field("duration_s", duration_s, "finite and positive");
  if (latency_s && (!std::isfinite(*latency_s) || *latency_s < 0.0)) return invalid_field("latency_s", *latency_s, "finite and >= 0");
  return loop_config().validate();
}

VineLoopConfig VineBenchParams::loop_config() const {
  VineLoopConfig c;
  c.duration_s = duration_s;
  c.controller = controller;
  c.latency_s = latency_s;
  c.loop.control = control;
  c.persistent = persistent;
  c.threads = 1;
  c.full_truth = true;
  return c;
}

void vine_bench_flags(VineBenchScene& s, const VineBenchThresholds& th) {
  s.detected = s.time_detection_s >= 0.0;
  s.unveiled = s.final_visible_fraction >= th.unveiled_fraction;
  s.lost = s.detected && s.final_visible_fraction < th.lost_fraction;
  s.settled = s.last_second_linear_m_s < th.settled_linear_m_s && s.last_second_angular_rad_s < th.settled_angular_rad_s;
  s.on_boundary_centred = s.final_distance_m >= s.roi_radius_m - th.boundary_inside_m &&
                          s.final_distance_m <= s.roi_radius_m + th.boundary_outside_m &&
                          s.final_theta_rad < th.centred_theta_rad;
}

VineBenchScene run_vine_bench_scene(std::uint64_t seed, const VineBenchParams& params) {
  const std::string err = params.validate();
  if (!err.empty()) throw Error("vine bench: " + err);
  const auto t0 = Clock::now();
  const VineScene scene = random_scene(seed);
  const VineLoopConfig cfg = params.loop_config();
  BenchObserver obs;
  obs.window_start = cfg.duration_s - params.thresholds.settle_window_s;
  VineSummary sum;
  try {
    sum = run_vine_loop(scene, cfg, &obs);
  } catch (const Error& e) {
    if (std::string(e.what()).rfind("inverse kinematics", 0) != 0) throw;
    VineBenchScene s;  // the arm cannot start this scene: reported apart
    s.seed = seed;
    s.start_reachable = false;
    s.final_visible_fraction = s.final_distance_m = s.final_theta_rad = std::numeric_limits<double>::quiet_NaN();
    s.limits_ok = true;
    s.wall_s = seconds_since(t0);
    return s;
  }
  // The last interval: from the last cycle's pose to the end pose FK(q_final).
  obs.interval_to(cfg.T_world_base * Ur5e(cfg.T_flange_cam).fk_cam(sum.q_final), cfg.duration_s);

  VineBenchScene s;
  s.seed = seed;
  s.roi_radius_m = sum.roi_radius_m;
  s.initial_visible_fraction = sum.initial_visible_fraction;
  s.first_detection_visible_fraction = sum.first_detection_visible_fraction;
  s.final_visible_fraction = sum.final_visible_fraction;
  s.time_detection_s = sum.time_detection_s;
  s.time_settle_s = sum.time_settle_s;
  s.final_distance_m = sum.final_distance_m;
  s.final_theta_rad = sum.final_theta_rad;
  s.max_joint_speed_ratio = sum.max_joint_speed_ratio;
  s.min_limit_margin_rad = sum.min_limit_margin_rad;
  s.limits_ok = sum.limits_ok;
  s.frames = sum.frames;
  s.last_second_linear_m_s = obs.max_linear;
  s.last_second_angular_rad_s = obs.max_angular;
  s.min_obstacle_clearance_m = obs.clearance;
  s.visible = std::move(obs.visible);
  vine_bench_flags(s, params.thresholds);
  if (params.ceiling) {
    const VineCeiling c = vine_ceiling(scene, cfg, cfg.duration_s);
    s.ceiling = c.visible_fraction;
    s.ceiling_candidates = c.candidates;
    s.ceiling_ik_solves = c.ik_solves;
  }
  s.wall_s = seconds_since(t0);
  return s;
}

std::vector<VineBenchScene> run_vine_bench(std::uint64_t first_seed, std::size_t begin, std::size_t end,
                                           const VineBenchParams& params, int jobs,
                                           const std::function<void(std::size_t, std::size_t)>& progress) {
  if (end < begin) throw Error("vine bench: the scene range is reversed");
  if (const std::string e = params.validate(); !e.empty()) throw Error("vine bench: " + e);
  const std::size_t total = end - begin;
  std::vector<VineBenchScene> out(total);
  std::atomic<std::size_t> claimed{0}, finished{0};
  std::atomic<bool> stop{false};
  std::mutex error_mutex;
  std::string first_error;
  const auto work = [&] {
    while (!stop) {
      const std::size_t k = claimed++;
      if (k >= total) break;
      try {
        out[k] = run_vine_bench_scene(first_seed + static_cast<std::uint64_t>(begin + k), params);
      } catch (const std::exception& e) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.empty())
          first_error = "scene " + std::to_string(first_seed + begin + k) + ": " + e.what();
        stop = true;
      }
      ++finished;
    }
  };
  const std::size_t n_workers = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(jobs, 1)), 1, std::max<std::size_t>(total, 1));
  std::vector<std::thread> workers;
  workers.reserve(n_workers);
  for (std::size_t i = 0; i < n_workers; ++i) workers.emplace_back(work);
  if (progress) {
    std::size_t reported = 0;
    while (finished.load() < total && !stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const std::size_t f = finished.load();
      if (f != reported || f == 0) progress(f, total);
      reported = f;
    }
  }
  for (std::thread& w : workers) w.join();
  if (!first_error.empty()) throw Error(first_error);
  return out;
}

VineBenchSummary summarize_vine_bench(const std::vector<VineBenchScene>& scenes, const VineBenchThresholds& th) {
  VineBenchSummary m;
  for (const VineBenchScene& s : scenes) m.unreachable += s.start_reachable ? 0 : 1;
  m.scenes = scenes.size() - m.unreachable;
  double vis_sum = 0.0, ceil_sum = 0.0, ratio_sum = 0.0;
  m.final_visible_min = m.scenes == 0 ? 0.0 : std::numeric_limits<double>::infinity();
  for (const VineBenchScene& s : scenes) {
    if (!s.start_reachable) continue;
    m.detected += s.detected ? 1 : 0;
    m.unveiled += s.unveiled ? 1 : 0;
    m.lost += s.lost ? 1 : 0;
    m.settled += s.settled ? 1 : 0;
    m.on_boundary_centred += s.on_boundary_centred ? 1 : 0;
    vis_sum += s.final_visible_fraction;
    m.final_visible_min = std::min(m.final_visible_min, s.final_visible_fraction);
    m.min_obstacle_clearance_m = std::min(m.min_obstacle_clearance_m, s.min_obstacle_clearance_m);
    m.limits_ok = m.limits_ok && s.limits_ok;
    if (s.ceiling >= 0.0) {
      ceil_sum += s.ceiling;
      m.ceiling_reached += s.ceiling >= th.unveiled_fraction ? 1 : 0;
      if (s.ceiling > 0.0) {
        ratio_sum += s.final_visible_fraction / s.ceiling;
        ++m.ceiling_positive;
      }
    }
  }
  const double n = static_cast<double>(m.scenes);
  if (m.scenes > 0) {
    m.final_visible_mean = vis_sum / n;
    m.ceiling_mean = ceil_sum / n;
  }
  if (m.ceiling_positive > 0) m.final_over_ceiling_mean = ratio_sum / static_cast<double>(m.ceiling_positive);
  m.unveiled_ci95 = wilson_interval(m.unveiled, m.scenes);
  m.lost_ci95 = wilson_interval(m.lost, m.scenes);
  return m;
}

std::string vine_bench_csv_header(bool ceiling) {
  std::string h =
      "seed,controller,roi_radius_m,initial_visible,first_detection_visible,final_visible,time_detection_s,"
      "time_settle_s,final_distance_m,final_theta_rad,last_second_linear_m_s,last_second_angular_rad_s,"
      "min_obstacle_clearance_m,max_joint_speed_ratio,min_limit_margin_rad,limits_ok,frames,detected,unveiled,lost,settled,"
      "on_boundary_centred";
  if (ceiling) h += ",ceiling,ceiling_candidates,ceiling_ik_solves,final_over_ceiling";
  return h + ",start_reachable,wall_s\n";
}

std::string vine_bench_csv_row(const VineBenchScene& s, const std::string& controller, bool ceiling) {
  std::ostringstream os;
  os << s.seed << ',' << controller << ',' << fmt(s.roi_radius_m) << ',' << fmt(s.initial_visible_fraction) << ','
     << fmt(s.first_detection_visible_fraction) << ',' << fmt(s.final_visible_fraction) << ','
     << fmt(s.time_detection_s) << ',' << fmt(s.time_settle_s) << ',' << fmt(s.final_distance_m) << ','
     << fmt(s.final_theta_rad) << ',' << fmt(s.last_second_linear_m_s) << ',' << fmt(s.last_second_angular_rad_s)
     << ',' << fmt(s.min_obstacle_clearance_m) << ',' << fmt(s.max_joint_speed_ratio) << ','
     << fmt(s.min_limit_margin_rad) << ',' << int{s.limits_ok}
     << ',' << s.frames << ',' << int{s.detected} << ',' << int{s.unveiled} << ',' << int{s.lost} << ','
     << int{s.settled} << ',' << int{s.on_boundary_centred};
  if (ceiling)
    os << ',' << fmt(s.ceiling) << ',' << s.ceiling_candidates << ',' << s.ceiling_ik_solves << ','
       << (s.ceiling > 0.0 ? fmt(s.final_visible_fraction / s.ceiling) : std::string("nan"));
  os << ',' << int{s.start_reachable} << ',' << fmt(s.wall_s) << '\n';
  return os.str();
}

std::string vine_visible_csv_header() { return "seed,t,visible_fraction,ooi_points\n"; }

std::string vine_visible_csv_rows(const VineBenchScene& s) {
  std::string out;
  for (const VisibleSample& v : s.visible)
    out += std::to_string(s.seed) + ',' + fmt(v.t) + ',' + fmt(v.visible_fraction) + ',' + std::to_string(v.ooi_points) + '\n';
  return out;
}

// ------------------------------------------------------------------------------------------------
// Ceiling

std::vector<Eigen::Isometry3d> vine_ceiling_candidates(const VineScene& scene, double ooi_range_m) {
  const Eigen::Vector3d c = scene.roi_center_world();
  Eigen::Vector3d a = scene.T_world_cam_start().translation() - c;
  if (a.norm() < 1e-9) a = -Eigen::Vector3d::UnitY();
  a.normalize();
  // u, v: an orthonormal basis of the plane across a.
  Eigen::Vector3d u = a.cross(Eigen::Vector3d::UnitZ());
  if (u.norm() < 1e-6) u = a.cross(Eigen::Vector3d::UnitX());
  u.normalize();
  const Eigen::Vector3d v = a.cross(u);
  const Eigen::Vector3d stalk = scene.stalk_center_world();
  std::vector<Eigen::Isometry3d> out;
  for (int ir = 0; ir < 5; ++ir) {
    const double rho = 0.20 + 0.05 * ir;
    if (rho > scene.roi_radius + 1e-12) break;
    for (int ia = 0; ia <= 6; ++ia) {
      const double alpha = ia * 15.0 * kPi / 180.0;
      const int n_az = std::max(1, static_cast<int>(std::lround(14.0 * std::sin(alpha))));
      for (int j = 0; j < n_az; ++j) {
        const double phi = 2.0 * kPi * j / n_az;
        const Eigen::Vector3d d = std::cos(alpha) * a + std::sin(alpha) * (std::cos(phi) * u + std::sin(phi) * v);
        const Eigen::Vector3d eye = c + rho * d;
        if ((eye - stalk).norm() > ooi_range_m) continue;
        out.push_back(look_at(eye, c));
      }
    }
  }
  return out;
}

VineCeiling vine_ceiling(const VineScene& scene, const VineLoopConfig& config, double time_s) {
  VineCeiling best;
  const std::vector<Eigen::Isometry3d> views = vine_ceiling_candidates(scene, config.ooi_range_m);
  best.candidates = static_cast<int>(views.size());
  VirtualRealSense truth_cam(scene, config.render);
  truth_cam.params().time_s = time_s;
  std::vector<double> fraction(views.size());
  for (std::size_t k = 0; k < views.size(); ++k) fraction[k] = truth_cam.truth(views[k]).visible_fraction;
  std::vector<std::size_t> order(views.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return fraction[i] > fraction[j]; });
  const Ur5e arm(config.T_flange_cam);
  const Eigen::Isometry3d T_base_world = config.T_world_base.inverse();
  for (const std::size_t k : order) {
    if (fraction[k] <= 0.0) break;  // nothing better than 0 is left, reachable or not
    ++best.ik_solves;
    try {
      (void)solve_camera_ik(arm, T_base_world * views[k], config.loop.stepper);
    } catch (const Error&) {
      continue;
    }
    best.visible_fraction = fraction[k];
    best.T_world_cam = views[k];
    best.reachable = true;
    break;
  }
  return best;
}

}  // namespace unveil::sim
