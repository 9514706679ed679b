/// @file
/// The closed loop of Section VI on the virtual rig: a UR5e (2 ms cycle) with an eye-in-hand
/// D435 approaches the mock vine, and the perception pipeline (undersample 5x, segment, prune, v_c2)
/// turns every camera frame (15 fps) into the active-perception twist v_c2, eq. (5)-(11), which the
/// robot adds to the ROI reaching and centring twist v_c1, eq. (2)-(4), as u_c = v_c1 + v_c2, eq. (1).
///
///   every 2 ms     : v_c1 from FK at the current joints (TwoRateLoop), held v_c2 low-passed (-2.5),
///                    DLS stepper with the joint speed and position limits;
///   every 1/15 s   : the camera renders from the pose at that cycle (the capture time), with the
///                    leaves where the wind has them at that time; the pipeline runs on the frame;
///                    its v_c2 arrives capture + measured compute time later and is held
///                    (V2Rate::paper), or it is recomputed every cycle from the latest frame's
///                    classified points moved into the current camera frame (V2Rate::every_cycle).
///
/// Frames: `world` is the scene frame (z up, vine_scene.hpp); `base` the UR5e DH base frame, placed
/// in the world by T_world_base; `cam` the camera optical frame (z forward, x right, y down).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "unveil/control/params.hpp"
#include "unveil/control/persistent.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/perception/cloud.hpp"
#include "unveil/robot/two_rate_loop.hpp"
#include "unveil/robot/ur5e.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil::sim {

/// When v_c2 is computed (Section VI: at the camera rate, sample-and-hold).
enum class V2Rate {
  paper,        ///< once per frame; arrives after the measured compute time and is held
  every_cycle,  ///< every robot cycle, from the latest frame's points in the current camera frame
};
/// The controller: the paper's u_c = v_c1 + v_c2 (eq. (1)); v_c1 alone (eq. (3)); or the
/// persistent-unveil controller, the paper's structure with the additions of control/persistent.hpp
/// (memory of the OOI, normalised v_c2, stand-off and clearance, patience); or move-to-see, the
/// Section V baseline's rule (3D Move To See, control/move_to_see.hpp) in place of v_c2: nine
/// cameras (a 3x3 array around the in-hand one, in its image plane, mts_spacing apart) rendered
/// and classified by the same pipeline, the camera moved at mts_speed along the least-squares
/// gradient of their OOI counts, with v_c1 as for the other controllers.
enum class VineController { paper, reach_only, persistent, move_to_see };

///@{
/// The name of a rate or controller, as parse_v2_rate() and parse_vine_controller() read it.
const char* to_string(V2Rate r);
const char* to_string(VineController c);
///@}
/// "paper" / "every-cycle"; throws Error naming `what` and the text otherwise.
V2Rate parse_v2_rate(const std::string& text, const std::string& what = "--rate");
/// "paper" / "reach-only" / "persistent-unveil" / "move-to-see"; throws Error naming `what` and the text otherwise.
VineController parse_vine_controller(const std::string& text, const std::string& what = "--controller");

/// The perception pipeline of Section VI from a camera frame to v_c2.
struct VinePipelineParams {
  /// Uniform undersampling (keep every `every`-th point, row-major). 1 for frames that are
  /// already undersampled (the recorded ones, and the live loop's column renders).
  int every = 1;
  /// OOI detection range [m] (Section VI: the stalk is detected only within 0.5 m).
  double ooi_range_m = 0.5;
  ControlParams control;  ///< d_c, d_0, k and the clamps of eq. (5)-(11)
  int threads = 0;        ///< OpenMP threads of segmentation and v_c2 (0: all)
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// What the pipeline made of one frame.
struct PipelineResult {
  UnveilResult v2;   ///< v_c2 of eq. (10)-(11) and its n, m, pairs, clamp counts
  Points ooi;        ///< the classified OOI points, camera frame at capture (label 1)
  Points obstacles;  ///< the other valid points
  double ms = 0.0;   ///< wall time of undersample + segment + prune + v_c2 [ms]
};

/// Undersample, segment (colour, OOI within ooi_range_m), prune and v_c2 (eq. (5)-(11)) on one
/// frame in the camera optical frame. Deterministic: the same frame gives the same v_c2 bits,
/// whatever the thread count. The live loop and `unveil replay` both call this.
PipelineResult run_vine_pipeline(const Cloud& frame, const VinePipelineParams& params);

/// v_c2 only (no segmentation) for already classified points, with the same pruned evaluation.
UnveilResult vine_v_c2(const Points& ooi, const Points& obstacles, const ControlParams& control, int threads);

/// How much of v_c2 the clamps of ControlParams carry on one classified frame: v_c2 summed over
/// every contributing pair (eq. (10)-(11)), and over the pairs evaluated at r_hat_min or lever_min.
struct ClampShare {
  Twist v_c2 = Twist::Zero();          ///< all pairs (equals the pruned v_c2 up to summation order)
  Twist v_c2_r_hat = Twist::Zero();    ///< only pairs with r_hat < r_hat_min
  Twist v_c2_lever = Twist::Zero();    ///< only pairs with |p_hat - p_i| < lever_min
  Twist v_c2_clamped = Twist::Zero();  ///< pairs with either clamp
  /// |w_ij| summed over the pairs of each group: the share of the push, independent of cancellation.
  ///@{
  double w_sum = 0.0, w_sum_r_hat = 0.0, w_sum_lever = 0.0, w_sum_clamped = 0.0;
  ///@}
  ///@{
  /// Valid OOI points, contributing pairs, and the pairs at r_hat_min, at lever_min and at either.
  std::size_t n = 0, pairs = 0, r_hat_clamped = 0, lever_clamped = 0, either_clamped = 0;
  ///@}
};
/// The ClampShare of one classified frame (camera frame), by brute force over every pair.
ClampShare clamp_share(const Points& ooi, const Points& obstacles, const ControlParams& control);

/// The default placement of the UR5e base in the vine world: on a table beside the approach, so
/// that the approach start and the whole ROI near side are well inside the arm's reach.
Eigen::Isometry3d default_T_world_base();
/// T_world_base from X,Y,Z [m] and a yaw about world z [rad].
Eigen::Isometry3d base_from_xyz_yaw(double x, double y, double z, double yaw);


/// The vine loop's gains, inverse kinematics and two-rate parameters live with the controller and
/// the robot (control/params.hpp, robot/stepper.hpp, robot/two_rate_loop.hpp); these names keep
/// them reachable as sim:: too.
using unveil::solve_camera_ik;
using unveil::vine_control_params;
using unveil::vine_loop_params;


/// The arm's shoulder in the world (joint 2's origin, on joint 1's axis, whatever q1): what
/// PersistentFrames::set_shoulder takes, in the live loop and in `unveil replay`.
Eigen::Vector3d arm_shoulder_world(const Eigen::Isometry3d& T_world_base);
/// The smallest distance of any joint of q from its limit in `sp` [rad]
/// (PersistentFrames::set_joint_margin takes it, in the live loop and in `unveil replay`).
double joint_limit_margin(const JointVector& q, const StepperParams& sp);

/// The persistent-unveil controller frame by frame, as the live loop runs it (and `unveil replay
/// --controller persistent-unveil` on a recording): its state (the OOI memory, the obstacle map,
/// the patience and the search) is built from the frames before, in capture order.
class PersistentFrames {
 public:
  /// `full`: the camera's full-resolution intrinsics; `every`: the column undersampling of the
  /// frames (column j is pixel u = every j; rows are kept); `roi_radius`: the scene's r.
  PersistentFrames(const PersistentParams& params, double d_c, const Eigen::Vector3d& p_world_roi, double roi_radius,
                   double ooi_range_m, const Intrinsics& full, int every);
  /// v_c2 of one frame: its pipeline result (the classified points), the undersampled frame itself
  /// (organized: its depth image is the memory's free-space test), the camera pose and time at
  /// capture, and the frame number.
  PersistentStep step(const PipelineResult& pipeline, const Cloud& frame, const Eigen::Isometry3d& T_world_cam, double t,
                      long frame_index);
  /// The arm's shoulder in the world frame (the search's reach test).
  void set_shoulder(const Eigen::Vector3d& p_world_shoulder) { state_.p_world_shoulder = p_world_shoulder; }
  /// The arm's smallest joint-limit margin at the next frame's capture [rad] (the sweep's end).
  void set_joint_margin(double margin_rad) { state_.joint_margin = margin_rad; }

 private:
  PersistentParams params_;
  double d_c_;
  Eigen::Vector3d p_world_roi_;
  double roi_radius_, ooi_range_m_;
  Intrinsics full_;
  int every_;
  double samples_per_sr_;  // samples per steradian of the undersampled frame
  PersistentState state_;
};

/// The closed loop of Section VI on the virtual rig: rates, controller, camera and arm set-up.
struct VineLoopConfig {
  double duration_s = 10.0;   ///< simulated time [s]
  double camera_fps = 15.0;   ///< Section VI: 15 fps
  /// When v_c2 is computed.
  V2Rate rate = V2Rate::paper;
  /// Which controller drives the camera.
  VineController controller = VineController::paper;
  /// 2 ms cycle, pole -2.5 on v_c2 only (v_c1 of eq. (3) is continuous and goes to the stepper
  /// unfiltered; filtering it made the fast approach overshoot the ROI by 0.17 m, into the leaves),
  /// paper gains (k_p = k_o = 5, r = 0.4), limits, v_c2 timeout. loop.control is also the
  /// pipeline's control: d_c = 1e-3, d_0 = 0.01, k = 0.05, r_hat_min = 1e-4 and lever_min = 5 cm
  /// (vine_control_params(); docs/results.md gives the measurements behind both choices).
  TwoRateLoopParams loop = vine_loop_params();
  double ooi_range_m = 0.5;   ///< detection range of the stalk [m], Section VI
  int every = 5;              ///< uniform undersampling of the 1280x720 frame, Section VI
  int threads = 0;            ///< pipeline threads (0: all)
  /// Render only the columns the undersampling keeps (u = every * j: the same rays, `every`
  /// times fewer pixels); false renders the full frame and undersamples it in the pipeline.
  bool render_columns = true;
  RenderParams render;        ///< D435 intrinsics and noise; time_s is set by the loop
  /// Fixed v_c2 latency [s] instead of the measured pipeline time (deterministic runs).
  std::optional<double> latency_s;
  /// Pose of the arm's base in the vine world.
  Eigen::Isometry3d T_world_base = default_T_world_base();
  /// Camera mount on the flange.
  Eigen::Isometry3d T_flange_cam = default_d435_mount();
  std::optional<JointVector> q0;  ///< start joints; else IK to the scene's approach start
  /// Saturation of v_c2 before it is added to v_c1 (not in the paper; see docs/results.md): v_c2 is
  /// scaled by min(1, v_c2_max_linear / |v|, v_c2_max_angular / |w|), which keeps its direction
  /// (the same rotation about the same pivots, eq. (9)-(11)). On dense clouds the paper's gains give
  /// |v_c2| of 1e5-1e6; unscaled, the stepper's uniform speed scaling then drowns v_c1 and the
  /// camera leaves the ROI. <= 0 or +inf: no saturation.
  double v_c2_max_linear = 0.1;   ///< [m/s]
  double v_c2_max_angular = 0.5;  ///< [rad/s]
  /// The additions of the persistent-unveil controller (used only by VineController::persistent,
  /// whose v_c2 is bounded by construction and not saturated).
  PersistentParams persistent;
  /// move-to-see: spacing of the 3x3 array of virtual cameras [m] and the camera's speed along
  /// the gradient [m/s]; Section V's 0.1 m and 0.3 m/s scaled by the ROI radii (0.4 / 3.262).
  ///@{
  double mts_spacing = 0.012;
  double mts_speed = 0.037;
  ///@}
  /// Settling: distance to the ROI centre at most r + settle_tol_m and theta below settle_theta.
  ///@{
  double settle_tol_m = 0.005;
  double settle_theta_rad = 0.05;
  ///@}
  /// Ground truth (visible fraction) of the stalk at full resolution at the first detection and
  /// at the end (one extra render each); the per-frame truth is on the rendered pixels.
  bool full_truth = true;
  /// Camera outages [t0, t1) [s]: frames due in them are never delivered (a dropped stream), so
  /// the held v_c2 goes stale after the stepper's timeout and is picked up again by the next frame.
  std::vector<std::pair<double, double>> camera_outages;
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// One robot cycle, for the recorder. Pose and twists are those the cycle computed v_c1 with.
struct CycleRecord {
  double t = 0.0;  ///< start of the cycle (the pose's time) [s]
  /// Joint angles at the start of the cycle [rad].
  JointVector q = JointVector::Zero();
  /// Camera pose at the start of the cycle.
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  double distance_m = 0.0;  ///< |p_cam_roi|
  double theta_rad = 0.0;   ///< eq. (4)
  ///@{
  /// v_c1 of eq. (3), the held v_c2, u_c = v_c1 + v_c2 of eq. (1), and the twist sent to the stepper
  /// (LoopStep).
  Twist v_c1 = Twist::Zero(), v_c2 = Twist::Zero(), u_c = Twist::Zero(), u_c_filtered = Twist::Zero();
  ///@}
  JointVector qdot = JointVector::Zero();  ///< applied over the cycle
  bool capture = false;     ///< a frame was captured at this cycle
};

/// One camera frame, for the recorder.
struct FrameRecord {
  int index = 0;            ///< camera frame number from 0
  double t_capture = 0.0;   ///< [s], a robot cycle start
  double t_arrival = 0.0;   ///< when its v_c2 is used from [s]
  /// Joint angles at capture [rad].
  JointVector q = JointVector::Zero();
  /// Camera pose at capture.
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  const Cloud* frame = nullptr;  ///< the undersampled frame (organized, camera frame, rgb, truth label)
  /// What the pipeline made of the frame (v_c2 and the classified points).
  const PipelineResult* pipeline = nullptr;
  /// The persistent-unveil controller's step on the frame (its v_c2; null for the other controllers).
  const PersistentStep* persistent = nullptr;
  GroundTruth truth;        ///< on the rendered pixels
  /// Time the virtual camera took to render the frame [ms].
  double render_ms = 0.0;
};

/// Receives every robot cycle and camera frame of run_vine_loop() (RecordingWriter is one).
struct VineLoopObserver {
  /// Virtual: observers are used through this base.
  virtual ~VineLoopObserver() = default;
  /// Called at the end of every robot cycle; does nothing by default.
  virtual void on_cycle(const CycleRecord&) {}
  /// Called for every delivered camera frame, after the pipeline; does nothing by default.
  virtual void on_frame(const FrameRecord&) {}
};

/// The run's figures of merit (summary.json).
struct VineSummary {
  ///@{
  /// The controller and the v_c2 rate, by name.
  std::string controller, rate;
  ///@}
  /// Simulated time [s].
  double duration_s = 0.0;
  /// ROI radius r [m].
  double roi_radius_m = 0.0;
  /// ROI centre, world frame [m].
  Eigen::Vector3d roi_center_world = Eigen::Vector3d::Zero();
  ///@{
  /// Distance from the camera to the ROI centre at the start and at the end [m].
  double start_distance_m = 0.0, final_distance_m = 0.0;
  ///@}
  ///@{
  /// Centring angle theta of eq. (4) at the start and at the end [rad].
  double start_theta_rad = 0.0, final_theta_rad = 0.0;
  ///@}
  long visible_first_detection = 0;  ///< OOI points the pipeline found in the first frame with any
  long visible_final = 0;            ///< ... in the last frame
  double visible_final_mean_1s = 0.0;  ///< mean over the frames of the last second
  /// Most OOI points the pipeline found in one frame.
  long visible_max = 0;
  double first_detection_visible_fraction = 0.0;  ///< truth (full resolution) at first detection
  double final_visible_fraction = 0.0;            ///< truth (full resolution) at the end
  double initial_visible_fraction = 0.0;          ///< truth on the first frame's pixels
  double time_detection_s = -1.0;  ///< capture time of the first frame with an OOI point (-1: never)
  double time_roi_s = -1.0;        ///< first cycle with distance <= r + settle_tol (-1: never)
  double time_settle_s = -1.0;     ///< from then on inside r + tol and theta < settle_theta (-1: never)
  ///@{
  /// Pipeline time per frame: maximum, median and 99th percentile, and the longest render [ms].
  double max_pipeline_ms = 0.0, median_pipeline_ms = 0.0, p99_pipeline_ms = 0.0, max_render_ms = 0.0;
  ///@}
  double max_every_cycle_ms = 0.0;  ///< every-cycle mode: worst per-cycle v_c2 time
  /// Camera frames delivered.
  int frames = 0;
  int frames_dropped = 0;  ///< frames due in a camera outage (not delivered)
  /// Robot cycles run.
  long cycles = 0;
  /// Wall-clock time of the run [s].
  double wall_s = 0.0;
  double max_joint_speed_ratio = 0.0;  ///< max over cycles and joints of |qdot_i| / limit_i
  double min_limit_margin_rad = 0.0;   ///< min over cycles and joints of the distance to q_min/q_max
  bool limits_ok = true;               ///< speed ratio <= 1 and every q inside [q_min, q_max]
  int v_c2_saturated_frames = 0;       ///< frames whose v_c2 was scaled down by the saturation
  ///@{
  double max_raw_v_c2_linear = 0.0, max_raw_v_c2_angular = 0.0;  ///< before the saturation
  ///@}
  ///@{
  /// Robot cycles whose step was speed-scaled, near a singularity, at a joint limit, or without a fresh v_c2.
  long scaled_cycles = 0, singular_cycles = 0, limit_cycles = 0, stale_cycles = 0;
  ///@}
  ///@{
  /// Contributing pairs, and those at r_hat_min and at lever_min, summed over the frames.
  std::size_t pairs_total = 0, r_hat_clamped_total = 0, lever_clamped_total = 0;
  ///@}
  ///@{
  /// Joint angles at the start and at the end [rad].
  JointVector q0 = JointVector::Zero(), q_final = JointVector::Zero();
  ///@}
  /// persistent-unveil: remembered OOI voxels at the end, frames in the hold, nearest obstacle point
  /// seen by the pipeline over the run [m] (inf: none).
  ///@{
  long memory_voxels_final = 0;
  int hold_frames = 0;
  int search_frames = 0;  ///< frames moving towards a view chosen by the search
  double min_obstacle_distance_m = 0.0;
  ///@}
};

/// OOI points (valid, label 1) the pipeline's classification finds in the frame `cam` renders from
/// T_world_cam at its params() (time, seed); `every`: the undersampling applied first (1 for a
/// camera that renders only the kept columns).
std::size_t vine_ooi_count(VirtualRealSense& cam, const Eigen::Isometry3d& T_world_cam, int every, double ooi_range_m);

/// move-to-see's view of one frame: the OOI counts of the 3x3 array of virtual cameras at
/// T_world_cam * (spacing a, spacing b, 0) (mts_index(a, b) order) and the camera-frame unit
/// direction move_to_see_direction gives (zero at a local maximum).
struct MoveToSeeView {
  std::array<std::size_t, 9> counts{};  ///< OOI count of each virtual camera, mts_index(a, b) order
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  ///< unit direction (camera frame), or zero
};
/// Renders the eight virtual cameras around T_world_cam with `cam` (same time and seed); the
/// centre's count is `centre` when >= 0 (the in-hand frame's own), else rendered as well.
MoveToSeeView vine_move_to_see(VirtualRealSense& cam, const Eigen::Isometry3d& T_world_cam, double spacing, int every,
                               double ooi_range_m, long centre = -1);

/// Runs the loop on `scene`. The observer, if any, sees every cycle and every frame.
VineSummary run_vine_loop(const VineScene& scene, const VineLoopConfig& config, VineLoopObserver* observer = nullptr);

/// v_c2 scaled by min(1, max_linear / |v|, max_angular / |w|) (limits <= 0 or inf: not applied).
Twist saturate_v_c2(const Twist& v_c2, double max_linear, double max_angular, bool* saturated = nullptr);

/// theta of eq. (4) for the ROI centre in the camera frame.
double centring_angle(const Eigen::Vector3d& p_cam_roi);

}  // namespace unveil::sim
