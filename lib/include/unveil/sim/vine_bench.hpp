/// @file
/// The closed loop of Section VI (vine_loop.hpp) on many random vine scenes (random_scene(seed)),
/// one loop per scene, scenes in parallel, with per-scene figures of merit and their aggregate
/// (`unveil vine-bench`).
///
/// Per scene (seed S): run_vine_loop(random_scene(S), config) with a fixed v_c2 latency (the
/// benchmark does not depend on the machine's speed), one pipeline thread, full-resolution truth.
/// An observer records, besides the VineSummary:
///   - the camera speed over the last second, from consecutive robot-cycle poses (CycleRecord
///     T_world_cam, 2 ms apart, and the final pose FK(q_final)): linear |p_k+1 - p_k| / dt and
///     angular angle(R_k^T R_k+1) / dt, the maximum over the intervals starting at t >= T - 1 s;
///   - the obstacle clearance: the smallest |p| (distance from the camera centre) over every valid
///     point whose ground-truth label is not the stalk's, over every rendered frame. The frames are
///     the D435's, so surfaces nearer than its minimum depth (0.1 m) read as invalid and are not
///     seen: a clearance near 0.1 m means "0.1 m or less";
///   - the per-frame truth visible fraction (on the rendered pixels) over time.
/// The flags are functions of those values (vine_bench_flags):
///   detected            time_detection_s >= 0 (a frame in which the pipeline found a stalk point);
///   unveiled            final_visible_fraction >= 0.9 (full-resolution truth at the end);
///   lost                detected and final_visible_fraction < 0.05;
///   settled             last-second linear speed < 0.01 m/s and angular speed < 0.05 rad/s;
///   on_boundary_centred final distance to the ROI centre in [r - 0.1 m, r + 5 mm] and final
///                       theta (eq. (4)) < 0.05 rad.
///
/// Ceiling (optional): the best full-resolution truth visible fraction over a fixed grid of camera
/// views (vine_ceiling_candidates), at the run's end time (the leaves where the wind has them
/// then), among the views solve_camera_ik reaches within the stepper's limits: the most that
/// any controller ending in one of those views could unveil.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "unveil/sim/vine_loop.hpp"

namespace unveil::sim {

/// The thresholds of the per-scene flags (see the file comment).
struct VineBenchThresholds {
  /// unveiled: final_visible_fraction at least this.
  double unveiled_fraction = 0.9;
  /// lost: detected and final_visible_fraction below this.
  double lost_fraction = 0.05;
  /// settled: last-window linear camera speed below this [m/s] ...
  double settled_linear_m_s = 0.01;
  /// ... and angular speed below this [rad/s] ...
  double settled_angular_rad_s = 0.05;
  /// ... over the last settle_window_s of the run [s].
  double settle_window_s = 1.0;
  double boundary_inside_m = 0.1;  ///< final distance >= r - this
  double boundary_outside_m = 0.005;  ///< final distance <= r + this
  /// on_boundary_centred: final theta of eq. (4) below this [rad].
  double centred_theta_rad = 0.05;
};

/// What `unveil vine-bench` runs on every scene.
struct VineBenchParams {
  /// The controller of every scene's loop.
  VineController controller = VineController::paper;
  std::optional<double> latency_s = 0.05;  ///< fixed v_c2 latency [s]; nullopt: the measured pipeline time
  double duration_s = 10.0;                ///< simulated time per scene [s]
  bool ceiling = false;                    ///< also compute the ceiling per scene
  /// The loop's control parameters (eq. (2)-(11) gains and clamps; vine_control_params()).
  ControlParams control = vine_control_params();
  /// The persistent-unveil additions (used by VineController::persistent only).
  PersistentParams persistent;
  /// The thresholds of the flags.
  VineBenchThresholds thresholds;
  /// Empty when usable, else one line naming the field and the value.
  std::string validate() const;
  /// The loop configuration of one scene: VineLoopConfig's defaults with these fields, threads 1,
  /// full truth on.
  VineLoopConfig loop_config() const;
};

/// The truth visible fraction of one frame.
struct VisibleSample {
  double t = 0.0;                 ///< capture time [s]
  double visible_fraction = 0.0;  ///< GroundTruth on the rendered pixels
  long ooi_points = 0;            ///< stalk points the pipeline found (n)
};

/// One scene's result: its seed, the figures of its VineSummary and observer, and its flags.
struct VineBenchScene {
  /// The scene's seed (random_scene(seed)).
  std::uint64_t seed = 0;
  /// False when no joint solution reaches the scene's approach start (the IK of the loop fails):
  /// the scene is not run, and the summary counts it apart instead of in any rate.
  bool start_reachable = true;
  // From the VineSummary.
  ///@{
  /// The VineSummary figure of the same name.
  double roi_radius_m = 0.0;
  double initial_visible_fraction = 0.0;
  double first_detection_visible_fraction = 0.0;
  double final_visible_fraction = 0.0;
  double time_detection_s = -1.0;
  double time_settle_s = -1.0;
  double final_distance_m = 0.0;
  double final_theta_rad = 0.0;
  ///@}
  double max_joint_speed_ratio = 0.0;  ///< max over cycles and joints of |qdot_i| / limit_i
  double min_limit_margin_rad = 0.0;   ///< min over cycles and joints of the distance to q_min/q_max
  bool limits_ok = true;               ///< ratio <= 1 and margin >= 0 (VineSummary::limits_ok)
  /// Camera frames delivered.
  int frames = 0;
  // From the observer.
  double last_second_linear_m_s = 0.0;   ///< max camera linear speed over the last second
  double last_second_angular_rad_s = 0.0;  ///< max camera angular speed over the last second
  /// Smallest camera-to-obstacle-point distance over every rendered frame [m]; +inf: none seen.
  double min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  // Flags (vine_bench_flags).
  ///@{
  /// The flags of the file comment, set by vine_bench_flags().
  bool detected = false, unveiled = false, lost = false, settled = false, on_boundary_centred = false;
  ///@}
  // Ceiling (with VineBenchParams::ceiling; else ceiling = -1 and the counts 0).
  double ceiling = -1.0;       ///< best reachable candidate's truth visible fraction
  int ceiling_candidates = 0;  ///< candidates within the detection range (rendered)
  int ceiling_ik_solves = 0;   ///< IK solves until the best reachable one was found
  /// Wall-clock time of the scene's run [s].
  double wall_s = 0.0;
  std::vector<VisibleSample> visible;  ///< one per frame
};

/// Sets the five flags of `s` from its values (the definitions in the file comment).
void vine_bench_flags(VineBenchScene& s, const VineBenchThresholds& th);

/// One scene: the loop on random_scene(seed), the observer's values, the flags, the ceiling.
VineBenchScene run_vine_bench_scene(std::uint64_t seed, const VineBenchParams& params);

/// The seeds first_seed + k for k in [begin, end), on `jobs` worker threads (one scene each at a
/// time); results in seed order and the same for any jobs. `progress(done, total)` is called from
/// the calling thread about every 0.5 s while the run lasts. Throws the first scene's error.
std::vector<VineBenchScene> run_vine_bench(std::uint64_t first_seed, std::size_t begin, std::size_t end,
                                           const VineBenchParams& params, int jobs,
                                           const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The aggregate over the scenes of a benchmark (summary JSON).
struct VineBenchSummary {
  std::size_t scenes = 0;       ///< scenes run (start reachable)
  std::size_t unreachable = 0;  ///< scenes whose approach start no joint solution reaches
  ///@{
  /// Scenes with each flag set (of `scenes`).
  std::size_t detected = 0, unveiled = 0, lost = 0, settled = 0, on_boundary_centred = 0;
  ///@}
  ///@{
  std::pair<double, double> unveiled_ci95{0.0, 1.0}, lost_ci95{0.0, 1.0};  ///< Wilson
  ///@}
  ///@{
  /// Mean and minimum of final_visible_fraction over the scenes.
  double final_visible_mean = 0.0, final_visible_min = 0.0;
  ///@}
  /// Smallest obstacle clearance over the scenes [m].
  double min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  bool limits_ok = true;  ///< every scene's
  // Ceiling (with VineBenchParams::ceiling).
  std::size_t ceiling_reached = 0;  ///< scenes whose ceiling is >= the unveiled fraction
  /// Mean ceiling over the scenes.
  double ceiling_mean = 0.0;
  double final_over_ceiling_mean = 0.0;  ///< mean of final / ceiling over scenes with ceiling > 0
  std::size_t ceiling_positive = 0;      ///< scenes with ceiling > 0
  /// k / n, and 0 for n = 0.
  static double rate(std::size_t k, std::size_t n) { return n ? static_cast<double>(k) / static_cast<double>(n) : 0.0; }
};
/// The aggregate of the scenes' results, with the thresholds of the flags.
VineBenchSummary summarize_vine_bench(const std::vector<VineBenchScene>& scenes, const VineBenchThresholds& th = {});

/// scenes.csv: a header line and one row per scene (every value of VineBenchScene but the
/// per-frame samples); rows of consecutive shards concatenate.
///@{
std::string vine_bench_csv_header(bool ceiling);
std::string vine_bench_csv_row(const VineBenchScene& s, const std::string& controller, bool ceiling);
///@}
/// visible.csv: seed,t,visible_fraction,ooi_points, one row per frame.
///@{
std::string vine_visible_csv_header();
std::string vine_visible_csv_rows(const VineBenchScene& s);
///@}

/// The ceiling's candidate views of a scene, before the reachability test: the ROI centre c,
/// the approach axis a = (approach start eye - c) / |...|, and camera positions c + rho d looking
/// at c (look_at) for rho in {0.20, 0.25, ..., 0.40} m (clipped to the ROI radius) and unit
/// directions d with angle alpha = 0, 15, ..., 90 deg from a (the hemisphere facing the
/// approach start) at round(14 sin alpha) (at least 1) equally spaced azimuths: 62 directions,
/// 310 views for r = 0.4. Only the views within the stalk's detection range (distance from the
/// stalk centre <= ooi_range_m) are kept. (Each costs a full-resolution truth render, ~40 ms.)
std::vector<Eigen::Isometry3d> vine_ceiling_candidates(const VineScene& scene, double ooi_range_m);

/// The ceiling of one scene (see the file comment).
struct VineCeiling {
  double visible_fraction = 0.0;  ///< best reachable candidate (0 when none is reachable)
  /// The best reachable view's camera pose.
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  /// Candidate views rendered.
  int candidates = 0;
  /// IK solves until the best reachable one was found.
  int ik_solves = 0;
  /// Whether any candidate view is reachable.
  bool reachable = false;
};
/// Renders every candidate with the full-resolution truth camera (config.render) at `time_s`,
/// then tries solve_camera_ik (config.T_world_base, config.T_flange_cam, config.loop.stepper) in
/// decreasing order of visible fraction (ties: grid order) until one solves: the best reachable
/// candidate, found with as few IK solves as possible. When no candidate shows any of the stalk
/// the ceiling is 0 without an IK solve.
VineCeiling vine_ceiling(const VineScene& scene, const VineLoopConfig& config, double time_s);

}  // namespace unveil::sim
