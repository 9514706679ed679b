/// @file
/// The closed-loop benchmark of Section V: one run per scene of the `paper` preset, its metrics,
/// and the aggregate over many scenes, for three controllers on the same scenes:
///   paper        u_c = v_c1 + v_c2, eq. (1), low-pass filtered (pole -10) and applied as the body
///                twist of the free-flying camera;
///   reach-only   u_c = v_c1, eq. (3): the paper's controller without its contribution v_c2;
///   persistent-unveil  v_c1 + the persistent-unveil v_c2 (control/persistent.hpp) for a free-flying
///                camera: the memory of the OOI samples seen so far (addition 1) and the normalised
///                occlusion field (addition 2) over the sphere centres, evaluated every
///                persistent_period; the additions for an arm with a tool (stand-off, clearance,
///                joint-limit roll) and the search over a dense obstacle map do not apply here;
///   move-to-see  a 3D Move To See-style baseline (Lehnert et al., IROS 2019): a virtual 3x3 array
///                of cameras in the camera's x-y plane around the current pose, the gradient of the
///                visible OOI count estimated from them by finite differences (least squares), the
///                camera moved along it at a constant speed, plus v_c1 for reaching and centring.
///
/// Time stepping: fixed step dt; u_c is evaluated at the start of each step and held over it, the
/// filter is advanced exactly for that held input, and the camera moves with the exact mean of the
/// filter output over the step (the exact SE(3) screw of FreeCamera). What is recomputed when:
///   - field of view: every step, for every sample (one transform and two comparisons);
///   - occlusion by the spheres: per sample, only when the camera has moved by more than that
///     sample's clearance since the last test (the distance from a centre to the segment
///     camera -> point changes by at most the camera's displacement), so it is exact;
///   - v_c2: whenever the visible set changes, and otherwise when the camera position has moved by
///     more than a tolerance since the last evaluation (v_c2 expressed in the world frame depends
///     only on the camera position and the visible set, eq. (5)-(11) being rotation-equivariant);
///     the tolerance shrinks with the smallest r_hat of the scene so that it is fine near a barrier.
#pragma once
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "unveil/control/params.hpp"
#include "unveil/control/persistent.hpp"
#include "unveil/render/paper_scene.hpp"

namespace unveil {

/// The controller a simulated run uses.
enum class SimController { paper, reach_only, move_to_see, persistent };

/// "paper", "reach-only", "move-to-see", "persistent-unveil".
const char* controller_name(SimController c);
/// Inverse of controller_name; throws std::invalid_argument naming the bad text.
SimController parse_controller(const std::string& name);

/// The control gains of Section V: d_c = 0.1, d_0 = 0.3, k = 0.04, k_p = 5, k_o = 200, r = 3.262.
/// Clamps (see ControlParams): lever_min = 1e-6 m and r_hat_min = 0.01 m. In these scenes the
/// lever arm |p_hat - p_i| is about 1 m (obstacles ~1.8 m away, OOI ~3.2 m), so lever_min never
/// acts. r_hat_min acts for visible rays passing within d_c + 0.01 m of an obstacle centre. The
/// paper rules these out (|p_hat - p_o| >= d_c "by definition"), but the calibrated visibility
/// radius (0.0754 m < d_c, see PaperPreset) lets rays between 0.0754 m and 0.1 m from a centre be
/// visible, where eq. (6)-(8) is undefined (log of a negative number). With r_hat_min = 1e-3 the
/// clamped push is so large (~5000 per pair, before k) that runs are violent and do not converge
/// in dt (success 62-65 % for dt = 2, 1, 0.5 ms on 1000 scenes); with 0.01 they do (99.0-99.4 %).
/// With the FOV limit off and the radius calibrated to 0.1082 >= d_c, no clamp ever acts.
ControlParams paper_control_params();

/// The persistent-unveil parameters for Section V's scale (ROI 3.262 m, d_0 = 0.3 m): kernel d_0,
/// neighbour 0.1 m, v_max 0.3 m/s (move-to-see's speed), no dead zone (success needs every sample).
PersistentParams paper_persistent_params();

/// The settings of one simulated run of a paper scene.
struct SimParams {
  /// The control gains and clamps (paper_control_params()).
  ControlParams control = paper_control_params();
  double pole = -10.0;          ///< low-pass pole on u_c, Section V
  double dt = 2e-3;             ///< step [s]; halving it changes the success rate by < 1 %
  double t_max = 10.0;          ///< time limit [s]; a scene not settled by then is "not settled"
  /// Settled: |v| < settle_linear [m/s] and |w| < settle_angular [rad/s] of the filtered twist,
  /// continuously for settle_hold [s]; the duration is the start of that interval, the run stops
  /// at its end.
  ///@{
  double settle_linear = 0.01;
  double settle_angular = 0.01;
  double settle_hold = 0.5;
  ///@}
  /// v_c2 is re-evaluated when the camera has moved by more than
  /// min(v_c2_tolerance, v_c2_tolerance_fraction * max(smallest r_hat, r_hat_min)) [m].
  ///@{
  double v_c2_tolerance = 1e-3;
  double v_c2_tolerance_fraction = 0.02;
  ///@}
  double mts_spacing = 0.1;     ///< move-to-see: spacing of the 3x3 virtual camera array [m]
  double mts_speed = 0.3;       ///< move-to-see: camera speed along the gradient [m/s]
  double mts_period = 0.02;     ///< move-to-see: the gradient is re-estimated every mts_period [s]
  /// persistent-unveil: its parameters scaled to Section V (paper_persistent_params()), the period
  /// of its v_c2 [s] and the samples per steradian that make a sphere centre's weight A_o of
  /// eq. (8)'s extension kernel^2 / 6 at 1.8 m (a sphere on the ray pushes at full speed).
  ///@{
  PersistentParams persistent = paper_persistent_params();
  double persistent_period = 0.02;
  double persistent_samples_per_sr = 216.0;
  ///@}

  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// One sample of a recorded camera path.
struct TrajectorySample {
  /// Time [s].
  double t = 0.0;
  /// Camera position, world frame.
  Eigen::Vector3d p_world_cam = Eigen::Vector3d::Zero();
  Eigen::Vector3d z_world_cam = Eigen::Vector3d::UnitZ();  ///< optical axis
  double visible = 0.0;                                      ///< visible fraction
};

/// One scene's run: visibility, success, settling, path and cost.
struct SceneResult {
  /// The scene's index in the preset.
  std::uint64_t index = 0;
  double initial_visible = 0.0;  ///< visible fraction at t = 0, in [0, 1]
  double final_visible = 0.0;    ///< visible fraction when the run ends
  bool success = false;          ///< final_visible == 1 (every OOI sample visible)
  /// The filtered twist settled before t_max (see SimParams).
  bool settled = false;
  double duration = std::numeric_limits<double>::quiet_NaN();  ///< [s], NaN when not settled
  double path_length = 0.0;          ///< camera path length [m]
  double final_distance_roi = 0.0;   ///< |p_c - p_r| at the end [m]
  double max_distance_roi = 0.0;     ///< largest |p_c - p_r| along the run [m]
  bool stayed_in_roi = false;        ///< max_distance_roi <= r
  double end_time = 0.0;             ///< simulated time [s]
  /// Time steps taken.
  std::size_t steps = 0;
  /// Times v_c2 was evaluated (see the file comment).
  std::size_t v_c2_evaluations = 0;
  std::size_t clamped_evaluations = 0;  ///< v_c2 evaluations in which r_hat_min or lever_min acted
  /// Camera position at the end, world frame.
  Eigen::Vector3d p_world_cam_final = Eigen::Vector3d::Zero();
};

/// Runs one scene. With `trajectory`, records a sample every `record_period` seconds (and the
/// first and last). `final_mask`, if given, receives the per-sample visibility at the end.
SceneResult run_scene(const Scene& scene, SimController controller, const SimParams& params,
                      std::vector<TrajectorySample>* trajectory = nullptr, double record_period = 0.01,
                      std::vector<char>* final_mask = nullptr);

/// The scenes [first, last) of shard I of K (1-based I): [floor(N (I-1) / K), floor(N I / K)).
/// Throws std::invalid_argument unless 1 <= I <= K.
std::pair<std::size_t, std::size_t> shard_range(std::size_t scenes, std::size_t shard_index, std::size_t shard_count);

/// Runs scenes [first, last) of the run `seed` on `jobs` threads (results in index order, the
/// same for any jobs). `progress(done, total)` is called from the calling thread about every
/// 0.2 s while the run lasts.
std::vector<SceneResult> run_benchmark(const PaperPreset& preset, std::uint64_t seed, std::size_t first,
                                       std::size_t last, SimController controller, const SimParams& params,
                                       int jobs, const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Wilson score interval for a binomial proportion (z = 1.96: 95 %); [0, 1] when n = 0.
std::pair<double, double> wilson_interval(std::size_t successes, std::size_t n, double z = 1.959963984540054);

/// The aggregate over the scenes of a benchmark (the summary JSON of `unveil sim`).
struct Summary {
  /// Scenes run.
  std::size_t scenes = 0;
  /// Scenes with success.
  std::size_t successes = 0;
  /// successes / scenes.
  double success_rate = 0.0;
  /// Wilson 95 % interval of success_rate.
  std::pair<double, double> success_rate_ci95{0.0, 1.0};
  /// Mean initial_visible over the scenes.
  double initial_visible_mean = 0.0;
  /// Mean final_visible over the scenes.
  double final_visible_mean = 0.0;
  /// Scenes that settled.
  std::size_t settled = 0;
  double duration_mean_s = std::numeric_limits<double>::quiet_NaN();    ///< over settled scenes
  double duration_median_s = std::numeric_limits<double>::quiet_NaN();  ///< over settled scenes
  std::size_t zero_initial = 0;            ///< scenes with no OOI sample visible at the start
  std::size_t visible_start = 0;           ///< the others
  /// Successes among the visible_start scenes.
  std::size_t successes_visible_start = 0;
  /// successes_visible_start / visible_start.
  double success_rate_visible_start = 0.0;
  /// Wilson 95 % interval of success_rate_visible_start.
  std::pair<double, double> success_rate_visible_start_ci95{0.0, 1.0};
  /// Mean path_length [m].
  double path_length_mean = 0.0;
  /// Mean final_distance_roi [m].
  double final_distance_roi_mean = 0.0;
  /// Share of the scenes that stayed_in_roi.
  double stayed_in_roi_rate = 0.0;
  std::size_t scenes_with_clamping = 0;    ///< scenes in which a clamp of ControlParams acted
  /// Mean v_c2_evaluations per scene.
  double v_c2_evaluations_mean = 0.0;
  /// Mean steps per scene.
  double steps_mean = 0.0;
};

/// The Summary of the scenes' results.
Summary summarize(const std::vector<SceneResult>& results);

}  // namespace unveil
