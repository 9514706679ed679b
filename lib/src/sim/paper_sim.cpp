#include "unveil/control/params.hpp"
#include "unveil/sim/paper_sim.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <mutex>
#include <thread>

#include "unveil/control/filters.hpp"
#include "unveil/control/move_to_see.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/render/free_camera.hpp"

namespace unveil {

const char* controller_name(SimController c) {
  switch (c) {
    case SimController::paper: return "paper";
    case SimController::reach_only: return "reach-only";
    case SimController::move_to_see: return "move-to-see";
    case SimController::persistent: return "persistent-unveil";
  }
  return "?";
}

SimController parse_controller(const std::string& name) {
  if (name == "paper") return SimController::paper;
  if (name == "reach-only") return SimController::reach_only;
  if (name == "move-to-see") return SimController::move_to_see;
  if (name == "persistent-unveil") return SimController::persistent;
  throw std::invalid_argument("controller '" + name + "': must be paper, reach-only, move-to-see or persistent-unveil");
}

ControlParams paper_control_params() {
  ControlParams p;
  p.d_c = 0.1;          // Section V
  p.d_0 = 0.3;
  p.k = 0.04;
  p.k_p = 5.0;
  p.k_o = 200.0;
  p.roi_radius = 3.262;
  p.r_hat_min = 1e-2;   // see the header
  p.lever_min = 1e-6;
  return p;
}

PersistentParams paper_persistent_params() {
  PersistentParams p;
  p.kernel = 0.3;
  p.neighbour = 0.1;
  p.v_max = 1.2;
  p.dead_zone = 0.0;
  p.memory_voxel = 0.01;  // below the samples' spacing: one sample per voxel
  p.mean_over_pushed = true;
  return p;
}

namespace {
// One wording for every validate() of the project (see control/params.hpp).
std::string bad(const std::string& field, double value, const char* must) { return invalid_field(field, value, must); }
}  // namespace

std::string SimParams::validate() const {
  const std::string c = control.validate();
  if (!c.empty()) return c;
  if (!std::isfinite(pole) || pole >= 0.0) return bad("pole", pole, "finite and negative");
  struct F { const char* n; double v; };
  const F pos[] = {{"dt", dt},
                   {"t_max", t_max},
                   {"settle_linear", settle_linear},
                   {"settle_angular", settle_angular},
                   {"v_c2_tolerance", v_c2_tolerance},
                   {"v_c2_tolerance_fraction", v_c2_tolerance_fraction},
                   {"mts_spacing", mts_spacing},
                   {"mts_speed", mts_speed},
                   {"mts_period", mts_period},
                   {"persistent_period", persistent_period},
                   {"persistent_samples_per_sr", persistent_samples_per_sr}};
  for (const F& f : pos)
    if (!std::isfinite(f.v) || f.v <= 0.0) return bad(f.n, f.v, "finite and positive");
  if (!std::isfinite(settle_hold) || settle_hold < 0.0) return bad("settle_hold", settle_hold, "non-negative");
  if (dt > 0.05) return bad("dt", dt, "at most 0.05 s");
  if (const std::string e = persistent.validate(); !e.empty()) return "persistent." + e;
  return {};
}

namespace {

Twist to_world(const Pose& T, const Twist& v_cam) {
  Twist w;
  w.head<3>() = T.R * v_cam.head<3>();
  w.tail<3>() = T.R * v_cam.tail<3>();
  return w;
}
Twist to_cam(const Pose& T, const Twist& v_world) {
  Twist c;
  c.head<3>() = T.R.transpose() * v_world.head<3>();
  c.tail<3>() = T.R.transpose() * v_world.tail<3>();
  return c;
}

/// Visibility of the OOI samples, with the occlusion test redone per sample only when the camera
/// has moved by more than that sample's clearance since its last test (exact: the distance from a
/// centre to the segment camera -> point changes by at most the camera's displacement). Keeps the
/// per-pair distances of the last test, which bound the current ones for pruning v_c2's pairs.
class VisibilityTracker {
 public:
  explicit VisibilityTracker(const Scene& s) : s_(s), m_(s.p_world_obstacles.size()) {
    const std::size_t n = s.p_world_ooi.size();
    occluded_.assign(n, 0);
    margin_.assign(n, -1.0);  // forces a test at the first update
    c_ref_.assign(n, Eigen::Vector3d::Zero());
    visible_.assign(n, 0);
    dist_.assign(n * m_, 0.0);
  }
  /// Updates for the pose; returns true when the visible set changed (always on the first call).
  bool update(const Pose& T) {
    bool changed = first_;
    first_ = false;
    count_ = 0;
    const double rho = s_.visibility_radius;
    for (std::size_t i = 0; i < s_.p_world_ooi.size(); ++i) {
      const Eigen::Vector3d& P = s_.p_world_ooi[i];
      if (margin_[i] < 0.0 || (T.p - c_ref_[i]).squaredNorm() >= margin_[i] * margin_[i]) {
        bool occ = false;
        double keep = std::numeric_limits<double>::infinity();  // clearance while visible
        double deepest = 0.0;                                     // depth of the deepest block
        for (std::size_t j = 0; j < m_; ++j) {
          const double d = point_segment_distance(T.p, P, s_.p_world_obstacles[j]);
          dist_[i * m_ + j] = d;
          if (d < rho) {
            occ = true;
            deepest = std::max(deepest, rho - d);
          } else {
            keep = std::min(keep, d - rho);
          }
        }
        occluded_[i] = occ ? 1 : 0;
        margin_[i] = occ ? deepest : keep;
        c_ref_[i] = T.p;
      }
      const char vis = (!occluded_[i] && in_field_of_view(T.to_cam(P), s_.tan_half_fov_x, s_.tan_half_fov_y)) ? 1 : 0;
      if (vis != visible_[i]) changed = true;
      visible_[i] = vis;
      count_ += vis;
    }
    return changed;
  }
  const std::vector<char>& visible() const { return visible_; }
  std::size_t count() const { return count_; }
  /// A lower bound of the current distance from obstacle j to the segment camera -> sample i.
  double distance_lower_bound(std::size_t i, std::size_t j, const Eigen::Vector3d& c) const {
    return dist_[i * m_ + j] - (c - c_ref_[i]).norm();
  }
  double moved_since_test(std::size_t i, const Eigen::Vector3d& c) const { return (c - c_ref_[i]).norm(); }
  double distance_at_test(std::size_t i, std::size_t j) const { return dist_[i * m_ + j]; }

 private:
  const Scene& s_;
  std::size_t m_;
  std::vector<char> occluded_, visible_;
  std::vector<double> margin_, dist_;
  std::vector<Eigen::Vector3d> c_ref_;
  std::size_t count_ = 0;
  bool first_ = true;
};

/// Visible OOI count from a camera at position c with orientation R (move-to-see's objective).
std::size_t visible_count_at(const Scene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& c) {
  Pose T;
  T.R = R;
  T.p = c;
  std::size_t n = 0;
  for (const auto& P : s.p_world_ooi) n += point_visible(T, P, s) ? 1 : 0;
  return n;
}

/// The 3D Move To See step: the linear velocity (world frame) along the finite-difference gradient
/// of the visible count over a 3x3 array of virtual cameras in the camera's x-y plane; zero at a
/// local maximum (no neighbour sees more than the centre) or when every sample is visible.
Eigen::Vector3d move_to_see_velocity(const Scene& s, const Pose& T, const SimParams& prm) {
  const std::size_t n = s.p_world_ooi.size();
  std::array<std::size_t, 9> counts{};
  counts[mts_index(0, 0)] = visible_count_at(s, T.R, T.p);
  if (counts[mts_index(0, 0)] == n) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d ex = T.R.col(0), ey = T.R.col(1);
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      if (a != 0 || b != 0) counts[mts_index(a, b)] = visible_count_at(s, T.R, T.p + prm.mts_spacing * (a * ex + b * ey));
  return prm.mts_speed * move_to_see_direction(counts, ex, ey, prm.mts_spacing);
}

}  // namespace

namespace {

/// One Section V run: the state shared by its steps (the held term, the Heun step, the end).
class SceneRun {
 public:
  SceneRun(const Scene& scene, SimController controller, const SimParams& prm, std::vector<TrajectorySample>* trajectory,
           double record_period);
  SceneResult run(std::vector<char>* final_mask);

 private:
  void record(const Pose& T, double frac);
  void update_held(const Pose& T, bool set_changed);
  void paper_v_c2(const Pose& T);
  void persistent_v_c2(const Pose& T);
  bool integrate(const Pose& T, Twist u1, std::size_t step);
  void finish(std::vector<char>* final_mask);

  const Scene& scene_;
  const SimController controller_;
  const SimParams& prm_;
  std::vector<TrajectorySample>* trajectory_;
  const double record_period_;
  SceneResult res_;
  const std::size_t n_ooi_;
  const double n_ooi_d_;
  FreeCamera cam_;
  LowPassFilter filter_;
  VisibilityTracker vis_;
  const ControlParams& cp_;
  const double decay_, mean_weight_, ramp_weight_;
  // v_c2 (or move-to-see's velocity) held in the world frame, and where v_c2 was evaluated.
  Twist held_world_ = Twist::Zero();
  Eigen::Vector3d c_v2_ = Eigen::Vector3d::Zero();
  double v2_tol_ = -1.0;  // < 0: evaluate at the next step
  Points ooi_cam_, obs_cam_;
  double t_mts_ = -1e9;
  OoiMemory memory_;  // persistent-unveil: the samples seen so far, world frame
  long frame_ = 0;
  double t_ = 0.0;
  double below_since_ = 0.0;  // the filtered twist starts at 0, below the thresholds
  bool below_ = true;
  double next_record_ = 0.0;
};

SceneRun::SceneRun(const Scene& scene, SimController controller, const SimParams& prm,
                   std::vector<TrajectorySample>* trajectory, double record_period)
    : scene_(scene),
      controller_(controller),
      prm_(prm),
      trajectory_(trajectory),
      record_period_(record_period),
      n_ooi_(scene.p_world_ooi.size()),
      n_ooi_d_(static_cast<double>(std::max<std::size_t>(scene.p_world_ooi.size(), 1))),
      cam_(scene.T_world_cam0),
      filter_(prm.pole),
      vis_(scene),
      cp_(prm.control),
      decay_(std::exp(prm.pole * prm.dt)),
      mean_weight_((decay_ - 1.0) / (prm.pole * prm.dt)),  // mean of exp(a s) over the step / 1
      ramp_weight_((1.0 - mean_weight_) / (1.0 - decay_)),  // -> 1/2 as dt -> 0
      memory_(prm.persistent) {
  res_.index = scene.index;
  ooi_cam_.reserve(n_ooi_);
  obs_cam_.reserve(scene.p_world_obstacles.size());
}

void SceneRun::record(const Pose& T, double frac) {
  if (!trajectory_) return;
  TrajectorySample smp;
  smp.t = t_;
  smp.p_world_cam = T.p;
  smp.z_world_cam = T.R.col(2);
  smp.visible = frac;
  trajectory_->push_back(smp);
}

SceneResult SceneRun::run(std::vector<char>* final_mask) {
  const std::size_t max_steps = static_cast<std::size_t>(std::ceil(prm_.t_max / prm_.dt - 1e-9));
  for (std::size_t step = 0;; ++step) {
    const Pose& T = cam_.pose();
    const bool set_changed = vis_.update(T);
    const double frac = static_cast<double>(vis_.count()) / n_ooi_d_;
    if (step == 0) res_.initial_visible = frac;
    const double dist_roi = (T.p - scene_.p_world_roi).norm();
    res_.max_distance_roi = std::max(res_.max_distance_roi, dist_roi);
    if (trajectory_ && t_ >= next_record_ - 1e-12) {
      record(T, frac);
      next_record_ += record_period_;
    }
    if (step >= max_steps) break;

    // u_c, eq. (1), at the start of the step. v_c2 (and move-to-see's velocity) is held in the
    // world frame between its evaluations (see the header).
    Twist u1 = roi_velocity(T.to_cam(scene_.p_world_roi), cp_);  // v_c1, eq. (3)-(4)
    update_held(T, set_changed);
    u1 += to_cam(T, held_world_);  // u_c = v_c1 + v_c2, eq. (1)
    if (integrate(T, u1, step)) break;
  }
  finish(final_mask);
  return res_;
}

void SceneRun::update_held(const Pose& T, bool set_changed) {
  if (controller_ == SimController::paper) {
    if (set_changed || v2_tol_ < 0.0 || (T.p - c_v2_).squaredNorm() > v2_tol_ * v2_tol_) paper_v_c2(T);
  } else if (controller_ == SimController::move_to_see) {
    if (t_ - t_mts_ >= prm_.mts_period - 1e-12) {
      held_world_.setZero();
      held_world_.head<3>() = move_to_see_velocity(scene_, T, prm_);
      t_mts_ = t_;
    }
  } else if (controller_ == SimController::persistent) {
    if (t_ - t_mts_ >= prm_.persistent_period - 1e-12) {
      persistent_v_c2(T);
      t_mts_ = t_;
    }
  }
}

void SceneRun::persistent_v_c2(const Pose& T) {
  // Additions 1 and 2 of control/persistent.hpp: the visible samples join the memory (no depth
  // image, so nothing contradicts a sample: they do not move), and the normalised field of every
  // remembered sample against the sphere centres gives the unveiling motion.
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  T_world_cam.linear() = T.R;
  T_world_cam.translation() = T.p;
  ooi_cam_.clear();
  for (std::size_t i = 0; i < n_ooi_; ++i)
    if (vis_.visible()[i]) ooi_cam_.push_back(T.to_cam(scene_.p_world_ooi[i]));
  const PersistentParams& pp = prm_.persistent;
  if (pp.memory) memory_.update(ooi_cam_, T_world_cam, nullptr, frame_++);
  const Points pts = pp.memory ? memory_.points_in(T_world_cam) : ooi_cam_;
  obs_cam_.clear();
  for (const auto& o : scene_.p_world_obstacles) obs_cam_.push_back(T.to_cam(o));
  const OcclusionField f = occlusion_field(pts, obs_cam_, cp_.d_c, prm_.persistent_samples_per_sr, pp);
  Twist v = Twist::Zero();
  v.head<3>() = field_velocity(f, pp);
  held_world_ = to_world(T, v);
  ++res_.v_c2_evaluations;
}

void SceneRun::paper_v_c2(const Pose& T) {
  // v_c2 = k sum_i [S(p_i); I] sum_j w_ij, eq. (10)-(11), is a sum over (i, j) pairs, so it is
  // evaluated obstacle by obstacle over the visible samples whose pair can contribute
  // (r_hat < d_0, eq. (7)); pairs whose distance bound rules that out add exactly zero.
  Twist v_c2 = Twist::Zero();
  std::size_t clamped = 0;
  double r_hat_smallest = std::numeric_limits<double>::infinity();  // lower bound, pairs with r_hat < d_0
  for (std::size_t j = 0; j < scene_.p_world_obstacles.size(); ++j) {
    ooi_cam_.clear();
    for (std::size_t i = 0; i < n_ooi_; ++i) {
      if (!vis_.visible()[i]) continue;
      const double r_hat_low = vis_.distance_lower_bound(i, j, T.p) - cp_.d_c;  // r_hat = |p_hat - p_o| - d_c
      if (r_hat_low >= cp_.d_0) continue;
      r_hat_smallest = std::min(r_hat_smallest, r_hat_low);
      ooi_cam_.push_back(T.to_cam(scene_.p_world_ooi[i]));
    }
    if (ooi_cam_.empty()) continue;
    obs_cam_.assign(1, T.to_cam(scene_.p_world_obstacles[j]));
    const UnveilResult r = unveil_velocity_brute(ooi_cam_, obs_cam_, cp_);  // eq. (5)-(11)
    v_c2 += r.v_c2;
    clamped += r.r_hat_clamped + r.lever_clamped;
  }
  ++res_.v_c2_evaluations;
  if (clamped > 0) ++res_.clamped_evaluations;
  held_world_ = to_world(T, v_c2);
  c_v2_ = T.p;
  v2_tol_ = std::isfinite(r_hat_smallest)
                ? std::min(prm_.v_c2_tolerance, prm_.v_c2_tolerance_fraction * std::max(r_hat_smallest, cp_.r_hat_min))
                : prm_.v_c2_tolerance;
}

bool SceneRun::integrate(const Pose& T, Twist u1, std::size_t step) {
  // Second-order (Heun) step on SE(3) x R^6. Predictor: input held, filter exact, camera moved
  // with the filter's exact mean output. Corrector: u_c again at the predicted pose (v_c1
  // re-evaluated, the held term re-expressed), the input taken as the ramp u1 -> u2 over the
  // step, for which the filter's exact response equals its response to the held input
  // u1 + c (u2 - u1), c = (1 - (e^{a dt} - 1) / (a dt)) / (1 - e^{a dt}); the camera moves with
  // the trapezoidal mean of the filter output. Keeps the fast k_o = 200 centring loop accurate.
  const Twist y0 = filter_.output();
  FreeCamera pred(T);
  pred.step(u1 + (y0 - u1) * mean_weight_, prm_.dt);
  const Pose& Tp = pred.pose();
  const Twist u2 = roi_velocity(Tp.to_cam(scene_.p_world_roi), cp_) + to_cam(Tp, held_world_);
  const Twist& y1 = filter_.step(u1 + ramp_weight_ * (u2 - u1), prm_.dt);
  const Eigen::Vector3d p_before = T.p;
  cam_.step(0.5 * (y0 + y1), prm_.dt);
  res_.path_length += (cam_.pose().p - p_before).norm();
  ++res_.steps;
  t_ = static_cast<double>(step + 1) * prm_.dt;

  const bool now_below = y1.head<3>().norm() < prm_.settle_linear && y1.tail<3>().norm() < prm_.settle_angular;
  if (now_below && !below_) below_since_ = t_;
  below_ = now_below;
  if (below_ && t_ - below_since_ >= prm_.settle_hold - 1e-12) {
    res_.settled = true;
    res_.duration = below_since_;
    return true;  // one more visibility update at the final pose happens in finish()
  }
  return false;
}

void SceneRun::finish(std::vector<char>* final_mask) {
  res_.end_time = t_;
  const Pose& Tf = cam_.pose();
  std::vector<char> mask;
  const std::size_t nf = visible_mask(Tf, scene_, mask);  // a full test at the final pose
  res_.final_visible = static_cast<double>(nf) / n_ooi_d_;
  res_.success = n_ooi_ > 0 && nf == n_ooi_;
  res_.final_distance_roi = (Tf.p - scene_.p_world_roi).norm();
  res_.max_distance_roi = std::max(res_.max_distance_roi, res_.final_distance_roi);
  res_.stayed_in_roi = res_.max_distance_roi <= scene_.roi_radius;
  res_.p_world_cam_final = Tf.p;
  if (trajectory_ && (trajectory_->empty() || trajectory_->back().t < t_)) record(Tf, res_.final_visible);
  if (final_mask) *final_mask = mask;
}

}  // namespace

SceneResult run_scene(const Scene& scene, SimController controller, const SimParams& prm,
                      std::vector<TrajectorySample>* trajectory, double record_period,
                      std::vector<char>* final_mask) {
  const std::string err = prm.validate();
  if (!err.empty()) throw std::invalid_argument("sim parameters: " + err);
  return SceneRun(scene, controller, prm, trajectory, record_period).run(final_mask);
}

std::pair<std::size_t, std::size_t> shard_range(std::size_t scenes, std::size_t shard_index, std::size_t shard_count) {
  if (shard_count == 0 || shard_index < 1 || shard_index > shard_count)
    throw std::invalid_argument("shard " + std::to_string(shard_index) + "/" + std::to_string(shard_count) +
                                ": must be I/K with 1 <= I <= K");
  // 128-bit-safe for any realistic N: N * K stays far below 2^64.
  const std::size_t first = scenes * (shard_index - 1) / shard_count;
  const std::size_t last = scenes * shard_index / shard_count;
  return {first, last};
}

std::vector<SceneResult> run_benchmark(const PaperPreset& preset, std::uint64_t seed, std::size_t first,
                                       std::size_t last, SimController controller, const SimParams& params,
                                       int jobs, const std::function<void(std::size_t, std::size_t)>& progress) {
  if (last < first) throw std::invalid_argument("scene range is empty or reversed");
  {
    const std::string e1 = preset.validate();
    if (!e1.empty()) throw std::invalid_argument("paper preset: " + e1);
    const std::string e2 = params.validate();
    if (!e2.empty()) throw std::invalid_argument("sim parameters: " + e2);
  }
  const std::size_t total = last - first;
  std::vector<SceneResult> out(total);
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::string failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    for (;;) {
      const std::size_t k = next.fetch_add(1);
      if (k >= total || failed) return;
      try {
        const Scene s = generate_paper_scene(preset, seed, first + k);
        out[k] = run_scene(s, controller, params);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failed) failure = e.what();
        failed = true;
        return;
      }
      ++done;
    }
  };
  const int n_threads = std::max(1, std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(total, 1))));
  std::vector<std::thread> pool;
  for (int i = 0; i < n_threads; ++i) pool.emplace_back(worker);
  if (progress) {
    while (done.load() + (failed ? total : 0) < total) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      if (done.load() < total && !failed) progress(done.load(), total);
    }
  }
  for (auto& th : pool) th.join();
  if (failed) throw std::runtime_error(failure);
  return out;
}

std::pair<double, double> wilson_interval(std::size_t successes, std::size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(successes) / nn;
  const double z2 = z * z;
  const double den = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / den;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn)) / den;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

Summary summarize(const std::vector<SceneResult>& results) {
  Summary s;
  s.scenes = results.size();
  std::vector<double> durations;
  double iv = 0, fv = 0, pl = 0, fd = 0, v2 = 0, st = 0;
  std::size_t in_roi = 0;
  for (const auto& r : results) {
    s.successes += r.success ? 1 : 0;
    iv += r.initial_visible;
    fv += r.final_visible;
    pl += r.path_length;
    fd += r.final_distance_roi;
    v2 += static_cast<double>(r.v_c2_evaluations);
    st += static_cast<double>(r.steps);
    in_roi += r.stayed_in_roi ? 1 : 0;
    s.scenes_with_clamping += r.clamped_evaluations > 0 ? 1 : 0;
    if (r.settled) durations.push_back(r.duration);
    if (r.initial_visible <= 0.0) {
      ++s.zero_initial;
    } else {
      ++s.visible_start;
      s.successes_visible_start += r.success ? 1 : 0;
    }
  }
  s.settled = durations.size();
  if (s.scenes > 0) {
    const double n = static_cast<double>(s.scenes);
    s.success_rate = static_cast<double>(s.successes) / n;
    s.initial_visible_mean = iv / n;
    s.final_visible_mean = fv / n;
    s.path_length_mean = pl / n;
    s.final_distance_roi_mean = fd / n;
    s.stayed_in_roi_rate = static_cast<double>(in_roi) / n;
    s.v_c2_evaluations_mean = v2 / n;
    s.steps_mean = st / n;
  }
  s.success_rate_ci95 = wilson_interval(s.successes, s.scenes);
  if (s.visible_start > 0) s.success_rate_visible_start = static_cast<double>(s.successes_visible_start) / static_cast<double>(s.visible_start);
  s.success_rate_visible_start_ci95 = wilson_interval(s.successes_visible_start, s.visible_start);
  if (!durations.empty()) {
    double sum = 0;
    for (double d : durations) sum += d;
    s.duration_mean_s = sum / static_cast<double>(durations.size());
    std::sort(durations.begin(), durations.end());
    const std::size_t m = durations.size();
    s.duration_median_s = m % 2 ? durations[m / 2] : 0.5 * (durations[m / 2 - 1] + durations[m / 2]);
  }
  return s;
}

}  // namespace unveil
