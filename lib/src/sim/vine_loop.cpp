#include "unveil/sim/vine_loop.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "unveil/control/barrier.hpp"
#include "unveil/control/move_to_see.hpp"
#include "unveil/control/params.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/core/error.hpp"

#include "unveil/control/prune.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::sim {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

const char* to_string(V2Rate r) { return r == V2Rate::paper ? "paper" : "every-cycle"; }
const char* to_string(VineController c) {
  switch (c) {
    case VineController::paper: return "paper";
    case VineController::reach_only: return "reach-only";
    case VineController::persistent: return "persistent-unveil";
    case VineController::move_to_see: return "move-to-see";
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
  if (text == "move-to-see") return VineController::move_to_see;
  throw Error(what + ": '" + text + "' must be paper, reach-only, persistent-unveil or move-to-see");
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

// ------------------------------------------------------------------------------------------------
// The loop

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
  if (!std::isfinite(mts_spacing) || mts_spacing <= 0.0) return invalid_field("mts_spacing", mts_spacing, "finite and positive");
  if (!std::isfinite(mts_speed) || mts_speed <= 0.0) return invalid_field("mts_speed", mts_speed, "finite and positive");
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

double joint_limit_margin(const JointVector& q, const StepperParams& sp) {
  double margin = std::numeric_limits<double>::infinity();
  for (int j = 0; j < 6; ++j) margin = std::min({margin, q(j) - sp.q_min(j), sp.q_max(j) - q(j)});
  return margin;
}

Eigen::Vector3d arm_shoulder_world(const Eigen::Isometry3d& T_world_base) {
  return T_world_base * Ur5e().joint_frames(JointVector::Zero())[1].translation();
}

PersistentFrames::PersistentFrames(const PersistentParams& params, double d_c, const Eigen::Vector3d& p_world_roi,
                                   double roi_radius, double ooi_range_m, const Intrinsics& full, int every)
    : params_(params),
      d_c_(d_c),
      p_world_roi_(p_world_roi),
      roi_radius_(roi_radius),
      ooi_range_m_(ooi_range_m),
      full_(full),
      every_(every),
      samples_per_sr_(full.fx * full.fy / every),
      state_(params) {
  if (every < 1) throw Error("persistent-unveil: every = " + std::to_string(every) + ": must be at least 1");
}

PersistentStep PersistentFrames::step(const PipelineResult& pipeline, const Cloud& frame, const Eigen::Isometry3d& T_world_cam,
                                      double t, long frame_index) {
  const DepthView dv = depth_view(frame, full_, every_);
  return persistent_v_c2(pipeline.ooi, pipeline.obstacles, T_world_cam, p_world_roi_, roi_radius_, ooi_range_m_, t,
                         frame_index, dv.width > 0 ? &dv : nullptr, d_c_, samples_per_sr_, params_, state_);
}

namespace {
std::size_t count_valid(const Points& pts) {
  std::size_t n = 0;
  for (const Eigen::Vector3d& p : pts) n += is_valid_point(p) ? 1 : 0;
  return n;
}
}  // namespace

std::size_t vine_ooi_count(VirtualRealSense& cam, const Eigen::Isometry3d& T_world_cam, int every, double ooi_range_m) {
  SegmentParams seg;
  seg.ooi_range_m = ooi_range_m;
  return count_valid(classify_frame(cam.render(T_world_cam).cloud, every, seg).ooi);
}

MoveToSeeView vine_move_to_see(VirtualRealSense& cam, const Eigen::Isometry3d& T_world_cam, double spacing, int every,
                               double ooi_range_m, long centre) {
  MoveToSeeView v;
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b) {
      std::size_t& n = v.counts[mts_index(a, b)];
      if (a == 0 && b == 0 && centre >= 0) {
        n = static_cast<std::size_t>(centre);
        continue;
      }
      const Eigen::Vector3d offset(spacing * a, spacing * b, 0.0);
      n = vine_ooi_count(cam, T_world_cam * Eigen::Translation3d(offset), every, ooi_range_m);
    }
  v.direction = move_to_see_direction(v.counts, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), spacing);
  return v;
}

namespace {

/// One closed-loop run: the state shared by its steps (setup, capture, per-cycle v_c2, robot
/// cycle, end state), each a member function.
class VineRun {
 public:
  VineRun(const VineScene& scene, const VineLoopConfig& config, VineLoopObserver* observer);
  VineSummary run();

 private:
  static TwoRateLoopParams loop_params(const VineScene& scene, const VineLoopConfig& config);
  static RenderParams camera_params(const VineLoopConfig& config);
  double full_truth(const Eigen::Isometry3d& T_world_cam, double t);
  void init_summary();
  void capture_frame(double t, const Eigen::Isometry3d& T_world_cam);
  void submit_frame_v_c2(double t, double latency, const Eigen::Isometry3d& T_world_cam);
  void record_frame(double t, double latency, const Eigen::Isometry3d& T_world_cam, const Frame& f);
  void every_cycle_v_c2(double t, const Eigen::Isometry3d& T_world_cam);
  Eigen::Vector3d move_to_see_step(const Eigen::Isometry3d& T_world_cam);
  void robot_cycle(long i, double t, const Eigen::Isometry3d& T_world_cam, bool capture);
  void finish();
  void timing_figures();

  const VineScene& scene_;
  const VineLoopConfig& config_;
  VineLoopObserver* observer_;
  Clock::time_point wall0_ = Clock::now();
  const Ur5e arm_;
  const Eigen::Vector3d p_world_roi_;
  const JointVector q0_;
  const TwoRateLoopParams lp_;
  std::optional<PersistentFrames> persistent_;
  PersistentStep last_persistent_;  // the persistent-unveil step of the latest frame
  TwoRateLoop loop_;
  const ControlParams& control_;
  const StepperParams& sp_;
  const bool columns_;
  VirtualRealSense cam_;
  std::optional<VirtualRealSense> truth_cam_;
  std::optional<VirtualRealSense> mts_cam_;  // move-to-see's virtual cameras
  VinePipelineParams pp_;
  VineSummary sum_;
  const double dt_;
  const long cycles_;
  const double frame_period_;
  int frame_index_ = 0;
  double next_capture_ = 0.0;
  std::vector<double> pipeline_ms_;
  std::vector<long> visible_;    // n per frame
  std::vector<double> frame_t_;  // capture time per frame
  std::vector<double> dist_, theta_;
  PipelineResult latest_;
  Eigen::Isometry3d T_world_cam_latest_ = Eigen::Isometry3d::Identity();
  bool have_latest_ = false;
  Cloud undersampled_;
};

JointVector start_joints(const Ur5e& arm, const VineScene& scene, const VineLoopConfig& config) {
  if (config.q0) return *config.q0;
  return solve_camera_ik(arm, config.T_world_base.inverse() * scene.T_world_cam_start(), config.loop.stepper);
}

TwoRateLoopParams VineRun::loop_params(const VineScene& scene, const VineLoopConfig& config) {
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
    lp.limit_avoid_dead_zone = pers.limit_avoid_dead_zone;
    lp.limit_avoid_soft = pers.limit_avoid_soft;
    lp.limit_avoid_park_near = pers.limit_avoid_park ? pers.limit_avoid_park_near : 0.0;
    lp.hold_servo_gain = pers.hold_servo_gain;
    lp.hold_servo_speed = pers.search_speed;
    lp.stepper.singular_threshold = pers.singular_threshold;
    lp.stepper.damping_max = pers.singular_threshold;
    lp.stepper.limit_resolve = pers.limit_resolve;
    lp.stepper.limit_resolve_roll_weight = pers.limit_resolve_roll_weight;
    lp.stepper.limit_resolve_length = pers.limit_resolve_length;
  }
  return lp;
}

RenderParams VineRun::camera_params(const VineLoopConfig& config) {
  // Column rendering: pixel u = every * j of the full frame looks along
  // ((every j - cx) / fx, ...) = ((j - cx/every) / (fx/every), ...), so a camera with fx/every,
  // cx/every and width/every renders exactly the rays that the undersampling keeps.
  RenderParams rp = config.render;
  const bool columns = config.render_columns && config.every > 1 && rp.intrinsics.width % config.every == 0;
  if (columns) {
    rp.intrinsics.fx /= config.every;
    rp.intrinsics.cx /= config.every;
    rp.intrinsics.width /= config.every;
  }
  return rp;
}

VineRun::VineRun(const VineScene& scene, const VineLoopConfig& config, VineLoopObserver* observer)
    : scene_(scene),
      config_(config),
      observer_(observer),
      arm_(config.T_flange_cam),
      p_world_roi_(scene.roi_center_world()),
      q0_(start_joints(arm_, scene, config)),
      lp_(loop_params(scene, config)),
      loop_(arm_, lp_, q0_, config.T_world_base.inverse() * p_world_roi_, 0.0),
      control_(lp_.control),
      sp_(lp_.stepper),
      columns_(config.render_columns && config.every > 1 && config.render.intrinsics.width % config.every == 0),
      cam_(scene, camera_params(config)),
      dt_(lp_.robot_period),
      cycles_(std::lround(config.duration_s / lp_.robot_period)),
      frame_period_(1.0 / config.camera_fps),
      dist_(static_cast<std::size_t>(cycles_) + 1),
      theta_(dist_.size()) {
  if (config.full_truth) truth_cam_.emplace(scene, config.render);
  if (config.controller == VineController::persistent) {
    persistent_.emplace(config.persistent, lp_.control.d_c, p_world_roi_, scene.roi_radius, config.ooi_range_m,
                        config.render.intrinsics, config.every);
    persistent_->set_shoulder(arm_shoulder_world(config.T_world_base));
  }
  if (config.controller == VineController::move_to_see) mts_cam_.emplace(scene, camera_params(config));
  pp_.every = 1;  // the loop hands the pipeline the undersampled frame (and times the undersampling)
  pp_.ooi_range_m = config.ooi_range_m;
  pp_.control = control_;
  pp_.threads = config.threads;
  init_summary();
}

double VineRun::full_truth(const Eigen::Isometry3d& T_world_cam, double t) {
  if (!truth_cam_) return -1.0;
  truth_cam_->params().time_s = t;
  return truth_cam_->truth(T_world_cam).visible_fraction;
}

void VineRun::init_summary() {
  sum_.controller = to_string(config_.controller);
  sum_.rate = to_string(config_.rate);
  sum_.duration_s = config_.duration_s;
  sum_.roi_radius_m = control_.roi_radius;
  sum_.roi_center_world = p_world_roi_;
  sum_.q0 = q0_;
  sum_.min_limit_margin_rad = std::numeric_limits<double>::infinity();
  sum_.min_obstacle_distance_m = std::numeric_limits<double>::infinity();
}

VineSummary VineRun::run() {
  for (long i = 0; i < cycles_; ++i) {
    const double t = static_cast<double>(i) * dt_;
    const Eigen::Isometry3d T_world_cam = config_.T_world_base * arm_.fk_cam(loop_.q());
    const bool due = t + 1e-9 >= next_capture_;
    bool out_of_stream = false;
    for (const auto& w : config_.camera_outages) out_of_stream = out_of_stream || (t >= w.first && t < w.second);
    if (due && out_of_stream) {  // the frame never arrives; the camera's clock goes on
      ++sum_.frames_dropped;
      next_capture_ = (frame_index_ + sum_.frames_dropped) * frame_period_;
    }
    const bool capture = due && !out_of_stream;
    if (capture) capture_frame(t, T_world_cam);
    if (config_.rate == V2Rate::every_cycle && config_.controller == VineController::paper && have_latest_)
      every_cycle_v_c2(t, T_world_cam);
    robot_cycle(i, t, T_world_cam, capture);
  }
  finish();
  return sum_;
}

void VineRun::capture_frame(double t, const Eigen::Isometry3d& T_world_cam) {
  cam_.params().time_s = t;  // the wind at the capture time
  cam_.params().seed = config_.render.seed + static_cast<std::uint64_t>(frame_index_);
  const Frame& f = cam_.render(T_world_cam);
  auto front = [&] {
    undersampled_ = columns_ || config_.every == 1 ? f.cloud : undersample_every(f.cloud, config_.every);
  };
  if (frame_index_ == 0) {
    // Once, untimed, before the first timed frame, as a robot's loop warms up before its camera
    // streams: the work pool's helper threads start and the buffers the pipeline fills are first
    // touched (3.8-4.5 ms on the first frame otherwise). The result is not used.
    front();
    (void)run_vine_pipeline(undersampled_, pp_);
  }
  const auto p0 = Clock::now();
  front();
  const double us_ms = columns_ ? 0.0 : ms_since(p0);
  latest_ = run_vine_pipeline(undersampled_, pp_);
  latest_.ms += us_ms;
  T_world_cam_latest_ = T_world_cam;
  have_latest_ = true;
  const double latency = config_.latency_s ? *config_.latency_s : latest_.ms / 1000.0;
  submit_frame_v_c2(t, latency, T_world_cam);
  for (const Eigen::Vector3d& p : latest_.obstacles)
    if (is_valid_point(p)) sum_.min_obstacle_distance_m = std::min(sum_.min_obstacle_distance_m, p.norm());
  pipeline_ms_.push_back(latest_.ms);
  visible_.push_back(static_cast<long>(latest_.v2.n));
  frame_t_.push_back(t);
  sum_.max_render_ms = std::max(sum_.max_render_ms, f.ms);
  sum_.pairs_total += latest_.v2.pairs;
  sum_.r_hat_clamped_total += latest_.v2.r_hat_clamped;
  sum_.lever_clamped_total += latest_.v2.lever_clamped;
  if (frame_index_ == 0) sum_.initial_visible_fraction = f.truth.visible_fraction;
  if (latest_.v2.n > 0 && sum_.time_detection_s < 0.0) {
    sum_.time_detection_s = t;
    sum_.visible_first_detection = static_cast<long>(latest_.v2.n);
    sum_.first_detection_visible_fraction = full_truth(T_world_cam, t);
  }
  record_frame(t, latency, T_world_cam, f);
  ++frame_index_;
  next_capture_ = (frame_index_ + sum_.frames_dropped) * frame_period_;
}

void VineRun::submit_frame_v_c2(double t, double latency, const Eigen::Isometry3d& T_world_cam) {
  bool sat = false;
  const Twist v2 = saturate_v_c2(latest_.v2.v_c2, config_.v_c2_max_linear, config_.v_c2_max_angular, &sat);
  sum_.v_c2_saturated_frames += sat ? 1 : 0;
  sum_.max_raw_v_c2_linear = std::max(sum_.max_raw_v_c2_linear, latest_.v2.v_c2.head<3>().norm());
  sum_.max_raw_v_c2_angular = std::max(sum_.max_raw_v_c2_angular, latest_.v2.v_c2.tail<3>().norm());
  if (config_.controller == VineController::paper && config_.rate == V2Rate::paper) loop_.submit_v_c2(v2, t, t + latency);
  if (persistent_) {
    persistent_->set_joint_margin(joint_limit_margin(loop_.q(), sp_));  // the joint state at capture
    last_persistent_ = persistent_->step(latest_, undersampled_, T_world_cam, t, frame_index_);
    const PersistentStep& ps = last_persistent_;
    sum_.search_frames += ps.searching ? 1 : 0;
    std::optional<Eigen::Vector3d> p_base_hold;
    if (ps.p_world_hold) p_base_hold = config_.T_world_base.inverse() * *ps.p_world_hold;
    loop_.submit_v_c2(ps.v_c2, t, t + latency, p_base_hold);
    sum_.hold_frames += ps.holding ? 1 : 0;
    sum_.memory_voxels_final = static_cast<long>(ps.memory_size);
  }
  if (config_.controller == VineController::move_to_see) {
    Twist v = Twist::Zero();
    v.head<3>() = move_to_see_step(T_world_cam);
    loop_.submit_v_c2(v, t, t + latency);
  }
}

Eigen::Vector3d VineRun::move_to_see_step(const Eigen::Isometry3d& T_world_cam) {
  // The centre's count is the in-hand frame's; the virtual cameras render at its time and seed.
  mts_cam_->params().time_s = cam_.params().time_s;
  mts_cam_->params().seed = cam_.params().seed;
  const long centre = static_cast<long>(count_valid(latest_.ooi));
  const MoveToSeeView v =
      vine_move_to_see(*mts_cam_, T_world_cam, config_.mts_spacing, columns_ ? 1 : config_.every, config_.ooi_range_m, centre);
  return config_.mts_speed * v.direction;
}

void VineRun::record_frame(double t, double latency, const Eigen::Isometry3d& T_world_cam, const Frame& f) {
  if (!observer_) return;
  FrameRecord fr;
  fr.index = frame_index_;
  fr.t_capture = t;
  fr.t_arrival = t + latency;
  fr.q = loop_.q();
  fr.T_world_cam = T_world_cam;
  fr.frame = &undersampled_;
  fr.pipeline = &latest_;
  fr.persistent = persistent_ ? &last_persistent_ : nullptr;
  fr.truth = f.truth;
  fr.render_ms = f.ms;
  observer_->on_frame(fr);
}

void VineRun::every_cycle_v_c2(double t, const Eigen::Isometry3d& T_world_cam) {
  // v_c2 recomputed this cycle: the latest frame's points moved into the current camera frame,
  // p_cam_now = T_cam_now_cam_capture p_cam_capture.
  const auto c0 = Clock::now();
  const Eigen::Isometry3d T_now_cap = T_world_cam.inverse() * T_world_cam_latest_;
  Points ooi(latest_.ooi.size()), obs(latest_.obstacles.size());
  for (std::size_t k = 0; k < ooi.size(); ++k) ooi[k] = T_now_cap * latest_.ooi[k];
  for (std::size_t k = 0; k < obs.size(); ++k) obs[k] = T_now_cap * latest_.obstacles[k];
  const UnveilResult v2 = vine_v_c2(ooi, obs, control_, config_.threads);
  loop_.submit_v_c2(saturate_v_c2(v2.v_c2, config_.v_c2_max_linear, config_.v_c2_max_angular), t, t);
  sum_.max_every_cycle_ms = std::max(sum_.max_every_cycle_ms, ms_since(c0));
}

void VineRun::robot_cycle(long i, double t, const Eigen::Isometry3d& T_world_cam, bool capture) {
  const std::size_t k = static_cast<std::size_t>(i);
  const JointVector q_before = loop_.q();
  const LoopStep s = loop_.step(static_cast<double>(i + 1) * dt_);
  dist_[k] = s.p_cam_roi.norm();
  theta_[k] = centring_angle(s.p_cam_roi);
  if (i == 0) {
    sum_.start_distance_m = dist_[0];
    sum_.start_theta_rad = theta_[0];
  }
  for (int j = 0; j < 6; ++j)
    sum_.max_joint_speed_ratio = std::max(sum_.max_joint_speed_ratio, std::abs(s.result.qdot(j)) / sp_.max_joint_speed(j));
  sum_.min_limit_margin_rad = std::min(sum_.min_limit_margin_rad, joint_limit_margin(loop_.q(), sp_));
  sum_.scaled_cycles += s.result.scaled ? 1 : 0;
  sum_.singular_cycles += s.result.near_singularity ? 1 : 0;
  sum_.limit_cycles += s.result.at_limit ? 1 : 0;
  sum_.stale_cycles += s.result.v_c2_stale && have_latest_ ? 1 : 0;
  if (!observer_) return;
  CycleRecord c;
  c.t = t;
  c.q = q_before;
  c.T_world_cam = T_world_cam;
  c.distance_m = dist_[k];
  c.theta_rad = theta_[k];
  c.v_c1 = s.v_c1;
  c.v_c2 = s.v_c2;
  c.u_c = s.u_c;
  c.u_c_filtered = s.u_c_filtered;
  c.qdot = s.result.qdot;
  c.capture = capture;
  observer_->on_cycle(c);
}

void VineRun::finish() {
  // The end state: FK of the final joints.
  const Eigen::Isometry3d T_world_cam_end = config_.T_world_base * arm_.fk_cam(loop_.q());
  const Eigen::Vector3d p_cam_roi_end = T_world_cam_end.inverse() * p_world_roi_;
  dist_[static_cast<std::size_t>(cycles_)] = p_cam_roi_end.norm();
  theta_[static_cast<std::size_t>(cycles_)] = centring_angle(p_cam_roi_end);
  sum_.final_distance_m = dist_.back();
  sum_.final_theta_rad = theta_.back();
  sum_.q_final = loop_.q();
  sum_.cycles = cycles_;
  sum_.frames = frame_index_;
  sum_.final_visible_fraction = full_truth(T_world_cam_end, config_.duration_s);
  if (sum_.final_visible_fraction < 0.0) {  // no full-resolution truth: the rendered pixels
    cam_.params().time_s = config_.duration_s;
    sum_.final_visible_fraction = cam_.truth(T_world_cam_end).visible_fraction;
  }
  if (!visible_.empty()) {
    sum_.visible_final = visible_.back();
    sum_.visible_max = *std::max_element(visible_.begin(), visible_.end());
    double acc = 0.0;
    int cnt = 0;
    for (std::size_t k = 0; k < visible_.size(); ++k)
      if (frame_t_[k] >= config_.duration_s - 1.0) {
        acc += static_cast<double>(visible_[k]);
        ++cnt;
      }
    sum_.visible_final_mean_1s = cnt ? acc / cnt : 0.0;
  }
  timing_figures();
  sum_.limits_ok = sum_.max_joint_speed_ratio <= 1.0 + 1e-9 && sum_.min_limit_margin_rad >= 0.0;
  sum_.wall_s = ms_since(wall0_) / 1000.0;
}

void VineRun::timing_figures() {
  sum_.max_pipeline_ms = pipeline_ms_.empty() ? 0.0 : *std::max_element(pipeline_ms_.begin(), pipeline_ms_.end());
  sum_.median_pipeline_ms = median(pipeline_ms_);
  sum_.p99_pipeline_ms = quantile_nearest_rank(pipeline_ms_, 0.99);
  // Time to enter the ROI (first cycle within r + tol) and to settle (inside r + tol and centred
  // within settle_theta from then on to the end).
  const double r_tol = control_.roi_radius + config_.settle_tol_m;
  for (std::size_t k = 0; k < dist_.size(); ++k)
    if (dist_[k] <= r_tol) {
      sum_.time_roi_s = static_cast<double>(k) * dt_;
      break;
    }
  long last_bad = -1;
  for (std::size_t k = 0; k < dist_.size(); ++k)
    if (dist_[k] > r_tol || theta_[k] >= config_.settle_theta_rad) last_bad = static_cast<long>(k);
  if (last_bad < static_cast<long>(dist_.size()) - 1) sum_.time_settle_s = static_cast<double>(last_bad + 1) * dt_;
}

}  // namespace

VineSummary run_vine_loop(const VineScene& scene, const VineLoopConfig& config, VineLoopObserver* observer) {
  const std::string err = config.validate();
  if (!err.empty()) throw Error("vine loop: " + err);
  return VineRun(scene, config, observer).run();
}

}  // namespace unveil::sim
