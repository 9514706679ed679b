#include "unveil/sim/vine_loop.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "unveil/control/barrier.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/core/error.hpp"

#include "unveil/control/prune.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::sim {

namespace {
constexpr double kVineLeverMin = 0.05;  // [m], see vine_control_params()
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

const char* to_string(V2Rate r) { return r == V2Rate::paper ? "paper" : "every-cycle"; }
const char* to_string(VineController c) {
  switch (c) {
    case VineController::paper: return "paper";
    case VineController::reach_only: return "reach-only";
    case VineController::persistent: return "persistent-unveil";
  }
  return "?";
}

V2Rate parse_v2_rate(const std::string& text, const std::string& what) {
  if (text == "paper") return V2Rate::paper;
  if (text == "every-cycle") return V2Rate::every_cycle;
  throw Error(what + ": '" + text + "' must be paper or every-cycle");
}

VineController parse_vine_controller(const std::string& text, const std::string& what) {
  if (text == "paper") return VineController::paper;
  if (text == "reach-only") return VineController::reach_only;
  if (text == "persistent-unveil") return VineController::persistent;
  throw Error(what + ": '" + text + "' must be paper, reach-only or persistent-unveil");
}

Twist saturate_v_c2(const Twist& v_c2, double max_linear, double max_angular, bool* saturated) {
  double s = 1.0;
  const double v = v_c2.head<3>().norm(), w = v_c2.tail<3>().norm();
  if (max_linear > 0.0 && std::isfinite(max_linear) && v > max_linear) s = std::min(s, max_linear / v);
  if (max_angular > 0.0 && std::isfinite(max_angular) && w > max_angular) s = std::min(s, max_angular / w);
  if (saturated) *saturated = s < 1.0;
  return s < 1.0 ? Twist(v_c2 * s) : v_c2;
}

double centring_angle(const Eigen::Vector3d& p_cam_roi) { return roi_terms(p_cam_roi, 1.0).theta; }

// ------------------------------------------------------------------------------------------------
// Pipeline

std::string VinePipelineParams::validate() const {
  std::ostringstream os;
  if (every < 1) {
    os << "every = " << every << ": must be >= 1";
    return os.str();
  }
  if (!(ooi_range_m > 0.0)) {
    os << "ooi_range_m = " << ooi_range_m << ": must be positive (+inf: no limit)";
    return os.str();
  }
  if (threads < 0) {
    os << "threads = " << threads << ": must be >= 0";
    return os.str();
  }
  const std::string e = control.validate();
  return e.empty() ? e : "control." + e;
}

UnveilResult vine_v_c2(const Points& ooi, const Points& obstacles, const ControlParams& control, int threads) {
  // Frustum bins: the same pairs as the brute force, v_c2 summed in input order (prune.hpp).
  return unveil_velocity_pruned(ooi, obstacles, control, PruneMethod::frustum, threads);
}

PipelineResult run_vine_pipeline(const Cloud& frame, const VinePipelineParams& params) {
  const std::string err = params.validate();
  if (!err.empty()) throw Error("pipeline: " + err);
  const auto t0 = Clock::now();
  PipelineResult out;
  // Section VI: uniform 5x undersampling, then the colour segmentation of the red stalk with its
  // 0.5 m detection range (stages.hpp), then the pruned v_c2 of eq. (5)-(11) (prune.hpp).
  SegmentParams sp;
  sp.ooi_range_m = params.ooi_range_m;
  LabeledPoints pts = classify_frame(frame, params.every, sp);  // = split_by_label(segment(undersample(...)))
  out.v2 = vine_v_c2(pts.ooi, pts.obstacles, params.control, params.threads);
  out.ooi = std::move(pts.ooi);
  out.obstacles = std::move(pts.obstacles);
  out.ms = ms_since(t0);
  return out;
}

ClampShare clamp_share(const Points& ooi, const Points& obstacles, const ControlParams& control) {
  ClampShare s;
  const double reach = control.d_c + control.d_0;  // r_hat < d_0  <=>  distance to the ray < d_c + d_0
  const double reach_sq = reach * reach;            // squared distance
  for (const Eigen::Vector3d& p_i : ooi) {
    if (!is_valid_point(p_i)) continue;
    ++s.n;
    const double len = p_i.norm();
    const Eigen::Vector3d d = p_i / len;
    Eigen::Vector3d w_all = Eigen::Vector3d::Zero(), w_r = w_all, w_l = w_all, w_c = w_all;
    for (const Eigen::Vector3d& p_o : obstacles) {
      if (!is_valid_point(p_o)) continue;
      const double sp = d.dot(p_o);
      // A cheap superset of the contributing pairs of eq. (5)-(9): projection inside the segment
      // (with slack) and distance to the ray below the barrier's reach.
      if (sp <= -1e-9 || sp >= len + 1e-9) continue;
      if ((p_o - sp * d).squaredNorm() > reach_sq * (1 + 1e-9) + 1e-18) continue;
      const PairTerms t = pair_terms(p_i, p_o, control);
      if (!t.contributes) continue;
      ++s.pairs;
      const double wn = t.w.norm();
      w_all += t.w;
      s.w_sum += wn;
      if (t.r_hat_clamped) {
        ++s.r_hat_clamped;
        w_r += t.w;
        s.w_sum_r_hat += wn;
      }
      if (t.lever_clamped) {
        ++s.lever_clamped;
        w_l += t.w;
        s.w_sum_lever += wn;
      }
      if (t.r_hat_clamped || t.lever_clamped) {
        ++s.either_clamped;
        w_c += t.w;
        s.w_sum_clamped += wn;
      }
    }
    accumulate_point_term(p_i, w_all, control.k, s.v_c2);  // eq. (11)
    accumulate_point_term(p_i, w_r, control.k, s.v_c2_r_hat);
    accumulate_point_term(p_i, w_l, control.k, s.v_c2_lever);
    accumulate_point_term(p_i, w_c, control.k, s.v_c2_clamped);
  }
  return s;
}

// ------------------------------------------------------------------------------------------------
// Placement and inverse kinematics

Eigen::Isometry3d base_from_xyz_yaw(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

Eigen::Isometry3d default_T_world_base() {
  // A table top 0.45 m below the cluster, 0.4 m to the right of the approach and 0.6 m in front
  // of the vine; base x axis towards the vine (world +y).
  return base_from_xyz_yaw(0.40, -0.60, 0.75, kPi / 2);
}

namespace {
Eigen::Matrix<double, 6, 1> body_error(const Eigen::Isometry3d& T_cur, const Eigen::Isometry3d& T_goal) {
  const Eigen::Isometry3d T_err = T_cur.inverse() * T_goal;  // in the current camera frame
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = T_err.translation();
  const Eigen::AngleAxisd aa(T_err.rotation());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}
double wrap_pi(double a) { return std::remainder(a, 2 * kPi); }
}  // namespace

JointVector solve_camera_ik(const Ur5e& arm, const Eigen::Isometry3d& T_base_cam_goal, const StepperParams& limits) {
  const double pans[] = {0, kPi / 4, -kPi / 4, kPi / 2, -kPi / 2, 3 * kPi / 4, -3 * kPi / 4, kPi};
  const double shoulders[] = {-kPi / 4, -kPi / 2, -3 * kPi / 4};
  const double elbows[] = {kPi / 2, -kPi / 2};
  const double wrist2s[] = {kPi / 2, -kPi / 2};
  bool found = false;
  JointVector best = JointVector::Zero();
  double best_score = -1.0;
  for (double q1 : pans)
    for (double q2 : shoulders)
      for (double q3 : elbows)
        for (double q5 : wrist2s) {
          JointVector q;
          q << q1, q2, q3, -kPi / 2, q5, 0.0;
          bool ok = false;
          for (int it = 0; it < 300; ++it) {
            const Eigen::Matrix<double, 6, 1> e = body_error(arm.fk_cam(q), T_base_cam_goal);
            if (e.head<3>().norm() < 1e-10 && e.tail<3>().norm() < 1e-10) {
              ok = true;
              break;
            }
            const Jacobian6 J = arm.jacobian_cam(q);
            const double lambda2 = 1e-6;
            JointVector dq = J.transpose() * (J * J.transpose() + lambda2 * Jacobian6::Identity()).ldlt().solve(e);
            const double step = dq.cwiseAbs().maxCoeff();
            if (step > 0.5) dq *= 0.5 / step;
            q += dq;
          }
          if (!ok) continue;
          for (int i = 0; i < 6; ++i) q(i) = wrap_pi(q(i));
          bool inside = true;
          for (int i = 0; i < 6; ++i)
            inside = inside && q(i) > limits.q_min(i) + limits.limit_margin + 0.05 && q(i) < limits.q_max(i) - limits.limit_margin - 0.05;
          if (!inside) continue;
          // Conditioning: the smallest singular value of J_cam, sqrt(lambda_min(J' J)).
          const Jacobian6 J = arm.jacobian_cam(q);
          const Eigen::SelfAdjointEigenSolver<Jacobian6> eig(J.transpose() * J, Eigen::EigenvaluesOnly);
          const double score = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
          if (score > best_score) {
            best_score = score;
            best = q;
            found = true;
          }
        }
  if (!found) throw Error("inverse kinematics: no joint solution reaches the camera start pose (move the base or give --q0)");
  return best;
}

// ------------------------------------------------------------------------------------------------
// The loop

ControlParams vine_control_params() {
  ControlParams c;  // the paper's gains: d_c = 1e-3 m, d_0 = 0.01 m, k = 0.05, k_p = k_o = 5, r = 0.4 m
  // Lever arm clamp of eq. (9) for the closed loop: 5 cm instead of the library's 1 mm numerical
  // guard. w_ij grows like 1/|p_hat - p_i|, so on the vine the obstacles touching the stalk (the
  // cane it hangs from, the wire across it, the berries at its foot: lever arms of 0-5 cm, about a
  // quarter of the pairs) carry ~80 % of sum |w_ij| and steer the camera whatever the leaves do;
  // no camera motion inside the ROI separates them from the stalk. Above 5 cm, eq. (9) is exact.
  c.lever_min = kVineLeverMin;
  return c;
}

TwoRateLoopParams vine_loop_params() {
  TwoRateLoopParams p;
  p.control = vine_control_params();
  p.low_pass_input = LowPassInput::v_c2;
  return p;
}

std::string VineLoopConfig::validate() const {
  std::ostringstream os;
  os.precision(17);
  if (!std::isfinite(duration_s) || duration_s <= 0.0) {
    os << "duration_s = " << duration_s << ": must be finite and positive";
    return os.str();
  }
  if (!std::isfinite(camera_fps) || camera_fps <= 0.0) {
    os << "camera_fps = " << camera_fps << ": must be finite and positive";
    return os.str();
  }
  if (every < 1) {
    os << "every = " << every << ": must be >= 1";
    return os.str();
  }
  if (!(ooi_range_m > 0.0)) {
    os << "ooi_range_m = " << ooi_range_m << ": must be positive";
    return os.str();
  }
  if (latency_s && (!std::isfinite(*latency_s) || *latency_s < 0.0)) {
    os << "latency_s = " << *latency_s << ": must be finite and >= 0";
    return os.str();
  }
  if (threads < 0) {
    os << "threads = " << threads << ": must be >= 0";
    return os.str();
  }
  if (q0 && !q0->allFinite()) return "q0: not finite";
  for (const auto& w : camera_outages)
    if (!std::isfinite(w.first) || !std::isfinite(w.second) || w.first < 0.0 || w.second <= w.first) {
      os << "camera_outages: [" << w.first << ", " << w.second << "): must be finite with 0 <= t0 < t1";
      return os.str();
    }
  std::string e = loop.validate();
  if (!e.empty()) return "loop." + e;
  e = render.validate();
  if (!e.empty()) return "render." + e;
  e = persistent.validate();
  if (!e.empty()) return "persistent." + e;
  return {};
}

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t k = v.size() / 2;
  return v.size() % 2 ? v[k] : 0.5 * (v[k - 1] + v[k]);
}
// The q-quantile by the nearest rank: the smallest value with at least q of the values at or below it.
double quantile_nearest_rank(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double rank = std::ceil(q * static_cast<double>(v.size()));
  const std::size_t k = static_cast<std::size_t>(std::max(1.0, rank)) - 1;
  return v[std::min(k, v.size() - 1)];
}
// The sampled depth image of an (organized) undersampled frame, for the OOI memory's free-space
// test; empty when the frame is not organized.
DepthView depth_view(const Cloud& frame, const Intrinsics& full, int every) {
  DepthView d;
  if (frame.height <= 1 || frame.width == 0) return d;
  d.width = static_cast<int>(frame.width);
  d.height = static_cast<int>(frame.height);
  d.fx = full.fx / every;  // column j of the undersampled frame is pixel u = every j
  d.cx = full.cx / every;
  d.fy = full.fy;
  d.cy = full.cy;
  d.z.resize(frame.size());
  for (std::size_t k = 0; k < frame.size(); ++k) d.z[k] = frame[k].z;
  return d;
}
}  // namespace

VineSummary run_vine_loop(const VineScene& scene, const VineLoopConfig& config, VineLoopObserver* observer) {
  const std::string err = config.validate();
  if (!err.empty()) throw Error("vine loop: " + err);
  const auto wall0 = Clock::now();
  const Ur5e arm(config.T_flange_cam);
  const Eigen::Isometry3d T_base_world = config.T_world_base.inverse();
  const Eigen::Vector3d p_world_roi = scene.roi_center_world();
  const Eigen::Vector3d p_base_roi = T_base_world * p_world_roi;
  const JointVector q0 = config.q0 ? *config.q0 : solve_camera_ik(arm, T_base_world * scene.T_world_cam_start(), config.loop.stepper);
  TwoRateLoopParams lp = config.loop;
  lp.control.roi_radius = scene.roi_radius;  // the scene's ROI (0.4 m, Section VI)
  const bool persistent = config.controller == VineController::persistent;
  const PersistentParams& pers = config.persistent;
  if (persistent && pers.standoff) {
    lp.standoff_depth = pers.standoff_depth;
    lp.standoff_gain = pers.standoff_gain;
  }
  if (persistent) {
    lp.upright_gain = pers.upright_gain;
    lp.limit_avoid_gain = pers.limit_avoid_gain;
  }
  PersistentState pstate(pers);
  // Samples per steradian of the undersampled frame: every `every`-th column of the full frame.
  const double samples_per_sr = config.render.intrinsics.fx * config.render.intrinsics.fy / config.every;
  TwoRateLoop loop(arm, lp, q0, p_base_roi, 0.0);
  const ControlParams& control = lp.control;
  const StepperParams& sp = lp.stepper;

  // The camera. Column rendering: pixel u = every * j of the full frame looks along
  // ((every j - cx) / fx, ...) = ((j - cx/every) / (fx/every), ...), so a camera with fx/every,
  // cx/every and width/every renders exactly the rays that the undersampling keeps.
  RenderParams rp = config.render;
  const bool columns = config.render_columns && config.every > 1 && rp.intrinsics.width % config.every == 0;
  if (columns) {
    rp.intrinsics.fx /= config.every;
    rp.intrinsics.cx /= config.every;
    rp.intrinsics.width /= config.every;
  }
  VirtualRealSense cam(scene, rp);
  std::optional<VirtualRealSense> truth_cam;
  if (config.full_truth) truth_cam.emplace(scene, config.render);
  const auto full_truth = [&](const Eigen::Isometry3d& T_world_cam, double t) -> double {
    if (!truth_cam) return -1.0;
    truth_cam->params().time_s = t;
    return truth_cam->truth(T_world_cam).visible_fraction;
  };

  VinePipelineParams pp;
  pp.every = 1;  // the loop hands the pipeline the undersampled frame (and times the undersampling)
  pp.ooi_range_m = config.ooi_range_m;
  pp.control = control;
  pp.threads = config.threads;

  VineSummary sum;
  sum.controller = to_string(config.controller);
  sum.rate = to_string(config.rate);
  sum.duration_s = config.duration_s;
  sum.roi_radius_m = control.roi_radius;
  sum.roi_center_world = p_world_roi;
  sum.q0 = q0;
  sum.min_limit_margin_rad = std::numeric_limits<double>::infinity();
  sum.min_obstacle_distance_m = std::numeric_limits<double>::infinity();

  const double dt = lp.robot_period;
  const long cycles = std::lround(config.duration_s / dt);
  const double frame_period = 1.0 / config.camera_fps;
  int frame_index = 0;
  double next_capture = 0.0;
  std::vector<double> pipeline_ms;
  std::vector<long> visible;    // n per frame
  std::vector<double> frame_t;  // capture time per frame
  std::vector<double> dist(static_cast<std::size_t>(cycles) + 1), theta(dist.size());
  PipelineResult latest;
  Eigen::Isometry3d T_world_cam_latest = Eigen::Isometry3d::Identity();
  bool have_latest = false;
  Cloud undersampled;
  const double r = control.roi_radius;

  for (long i = 0; i < cycles; ++i) {
    const double t = static_cast<double>(i) * dt;
    const Eigen::Isometry3d T_base_cam = arm.fk_cam(loop.q());
    const Eigen::Isometry3d T_world_cam = config.T_world_base * T_base_cam;
    const bool due = t + 1e-9 >= next_capture;
    bool out_of_stream = false;
    for (const auto& w : config.camera_outages) out_of_stream = out_of_stream || (t >= w.first && t < w.second);
    if (due && out_of_stream) {  // the frame never arrives; the camera's clock goes on
      ++sum.frames_dropped;
      next_capture = (frame_index + sum.frames_dropped) * frame_period;
    }
    const bool capture = due && !out_of_stream;
    if (capture) {
      cam.params().time_s = t;  // the wind at the capture time
      cam.params().seed = config.render.seed + static_cast<std::uint64_t>(frame_index);
      const Frame& f = cam.render(T_world_cam);
      const auto p0 = Clock::now();
      undersampled = columns || config.every == 1 ? f.cloud : undersample_every(f.cloud, config.every);
      const double us_ms = columns ? 0.0 : ms_since(p0);
      latest = run_vine_pipeline(undersampled, pp);
      latest.ms += us_ms;
      T_world_cam_latest = T_world_cam;
      have_latest = true;
      const double latency = config.latency_s ? *config.latency_s : latest.ms / 1000.0;
      bool sat = false;
      const Twist v2 = saturate_v_c2(latest.v2.v_c2, config.v_c2_max_linear, config.v_c2_max_angular, &sat);
      sum.v_c2_saturated_frames += sat ? 1 : 0;
      sum.max_raw_v_c2_linear = std::max(sum.max_raw_v_c2_linear, latest.v2.v_c2.head<3>().norm());
      sum.max_raw_v_c2_angular = std::max(sum.max_raw_v_c2_angular, latest.v2.v_c2.tail<3>().norm());
      if (config.controller == VineController::paper && config.rate == V2Rate::paper) loop.submit_v_c2(v2, t, t + latency);
      if (persistent) {
        const DepthView dv = depth_view(undersampled, config.render.intrinsics, config.every);
        const PersistentStep ps = persistent_v_c2(latest.ooi, latest.obstacles, T_world_cam, p_world_roi, scene.roi_radius,
                                                  config.ooi_range_m, t, frame_index, dv.width > 0 ? &dv : nullptr,
                                                  control.d_c, samples_per_sr, pers, pstate);
        sum.search_frames += ps.searching ? 1 : 0;
        loop.submit_v_c2(ps.v_c2, t, t + latency);
        sum.hold_frames += ps.holding ? 1 : 0;
        sum.memory_voxels_final = static_cast<long>(ps.memory_size);
      }
      for (const Eigen::Vector3d& p : latest.obstacles)
        if (is_valid_point(p)) sum.min_obstacle_distance_m = std::min(sum.min_obstacle_distance_m, p.norm());
      pipeline_ms.push_back(latest.ms);
      visible.push_back(static_cast<long>(latest.v2.n));
      frame_t.push_back(t);
      sum.max_render_ms = std::max(sum.max_render_ms, f.ms);
      sum.pairs_total += latest.v2.pairs;
      sum.r_hat_clamped_total += latest.v2.r_hat_clamped;
      sum.lever_clamped_total += latest.v2.lever_clamped;
      if (frame_index == 0) sum.initial_visible_fraction = f.truth.visible_fraction;
      if (latest.v2.n > 0 && sum.time_detection_s < 0.0) {
        sum.time_detection_s = t;
        sum.visible_first_detection = static_cast<long>(latest.v2.n);
        sum.first_detection_visible_fraction = full_truth(T_world_cam, t);
      }
      if (observer) {
        FrameRecord fr;
        fr.index = frame_index;
        fr.t_capture = t;
        fr.t_arrival = t + latency;
        fr.q = loop.q();
        fr.T_world_cam = T_world_cam;
        fr.frame = &undersampled;
        fr.pipeline = &latest;
        fr.truth = f.truth;
        fr.render_ms = f.ms;
        observer->on_frame(fr);
      }
      ++frame_index;
      next_capture = (frame_index + sum.frames_dropped) * frame_period;
    }
    if (config.rate == V2Rate::every_cycle && config.controller == VineController::paper && have_latest) {
      // v_c2 recomputed this cycle: the latest frame's points moved into the current camera frame,
      // p_cam_now = T_cam_now_cam_capture p_cam_capture.
      const auto c0 = Clock::now();
      const Eigen::Isometry3d T_now_cap = T_world_cam.inverse() * T_world_cam_latest;
      Points ooi(latest.ooi.size()), obs(latest.obstacles.size());
      for (std::size_t k = 0; k < ooi.size(); ++k) ooi[k] = T_now_cap * latest.ooi[k];
      for (std::size_t k = 0; k < obs.size(); ++k) obs[k] = T_now_cap * latest.obstacles[k];
      const UnveilResult v2 = vine_v_c2(ooi, obs, control, config.threads);
      loop.submit_v_c2(saturate_v_c2(v2.v_c2, config.v_c2_max_linear, config.v_c2_max_angular), t, t);
      sum.max_every_cycle_ms = std::max(sum.max_every_cycle_ms, ms_since(c0));
    }

    const JointVector q_before = loop.q();
    const LoopStep s = loop.step(static_cast<double>(i + 1) * dt);
    dist[static_cast<std::size_t>(i)] = s.p_cam_roi.norm();
    theta[static_cast<std::size_t>(i)] = centring_angle(s.p_cam_roi);
    if (i == 0) {
      sum.start_distance_m = dist[0];
      sum.start_theta_rad = theta[0];
    }
    for (int j = 0; j < 6; ++j) {
      sum.max_joint_speed_ratio = std::max(sum.max_joint_speed_ratio, std::abs(s.result.qdot(j)) / sp.max_joint_speed(j));
      const double margin = std::min(loop.q()(j) - sp.q_min(j), sp.q_max(j) - loop.q()(j));
      sum.min_limit_margin_rad = std::min(sum.min_limit_margin_rad, margin);
    }
    sum.scaled_cycles += s.result.scaled ? 1 : 0;
    sum.singular_cycles += s.result.near_singularity ? 1 : 0;
    sum.limit_cycles += s.result.at_limit ? 1 : 0;
    sum.stale_cycles += s.result.v_c2_stale && have_latest ? 1 : 0;
    if (observer) {
      CycleRecord c;
      c.t = t;
      c.q = q_before;
      c.T_world_cam = T_world_cam;
      c.distance_m = dist[static_cast<std::size_t>(i)];
      c.theta_rad = theta[static_cast<std::size_t>(i)];
      c.v_c1 = s.v_c1;
      c.v_c2 = s.v_c2;
      c.u_c = s.u_c;
      c.u_c_filtered = s.u_c_filtered;
      c.qdot = s.result.qdot;
      c.capture = capture;
      observer->on_cycle(c);
    }
  }

  // The end state: FK of the final joints.
  const Eigen::Isometry3d T_world_cam_end = config.T_world_base * arm.fk_cam(loop.q());
  const Eigen::Vector3d p_cam_roi_end = T_world_cam_end.inverse() * p_world_roi;
  dist[static_cast<std::size_t>(cycles)] = p_cam_roi_end.norm();
  theta[static_cast<std::size_t>(cycles)] = centring_angle(p_cam_roi_end);
  sum.final_distance_m = dist.back();
  sum.final_theta_rad = theta.back();
  sum.q_final = loop.q();
  sum.cycles = cycles;
  sum.frames = frame_index;
  sum.final_visible_fraction = full_truth(T_world_cam_end, config.duration_s);
  if (sum.final_visible_fraction < 0.0) {  // no full-resolution truth: the rendered pixels
    cam.params().time_s = config.duration_s;
    sum.final_visible_fraction = cam.truth(T_world_cam_end).visible_fraction;
  }
  if (!visible.empty()) {
    sum.visible_final = visible.back();
    sum.visible_max = *std::max_element(visible.begin(), visible.end());
    double acc = 0.0;
    int cnt = 0;
    for (std::size_t k = 0; k < visible.size(); ++k)
      if (frame_t[k] >= config.duration_s - 1.0) {
        acc += static_cast<double>(visible[k]);
        ++cnt;
      }
    sum.visible_final_mean_1s = cnt ? acc / cnt : 0.0;
  }
  sum.max_pipeline_ms = pipeline_ms.empty() ? 0.0 : *std::max_element(pipeline_ms.begin(), pipeline_ms.end());
  sum.median_pipeline_ms = median(pipeline_ms);
  sum.p99_pipeline_ms = quantile_nearest_rank(pipeline_ms, 0.99);
  // Time to enter the ROI (first cycle within r + tol) and to settle (inside r + tol and centred
  // within settle_theta from then on to the end).
  const double r_tol = r + config.settle_tol_m;
  for (std::size_t k = 0; k < dist.size(); ++k)
    if (dist[k] <= r_tol) {
      sum.time_roi_s = static_cast<double>(k) * dt;
      break;
    }
  long last_bad = -1;
  for (std::size_t k = 0; k < dist.size(); ++k)
    if (dist[k] > r_tol || theta[k] >= config.settle_theta_rad) last_bad = static_cast<long>(k);
  if (last_bad < static_cast<long>(dist.size()) - 1) sum.time_settle_s = static_cast<double>(last_bad + 1) * dt;
  sum.limits_ok = sum.max_joint_speed_ratio <= 1.0 + 1e-9 && sum.min_limit_margin_rad >= 0.0;
  sum.wall_s = ms_since(wall0) / 1000.0;
  return sum;
}

}  // namespace unveil::sim
