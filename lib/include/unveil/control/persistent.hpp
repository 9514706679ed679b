/// @file
/// The persistent-unveil controller: the paper's u_c = v_c1 + v_c2, eq. (1), with five switchable
/// additions where the paper's law fails on varied vines (docs/controller.md gives the measurements):
///
///  1. A memory of the OOI (OoiMemory): OOI points seen in past frames, fused into voxels in the
///     world frame through the arm's forward kinematics, bounded in size, and dropped when later
///     frames see through them. Eq. (5)-(9) hold for any OOI point p_i, visible or not; the paper
///     can use only the visible ones, so v_c2 = 0 once the camera loses the stalk (n = 0).
///  2. A normalised v_c2 (occlusion_field): eq. (8)'s push direction for each (ray, obstacle) pair,
///     weighted by the obstacle point's surface area and a bounded kernel of its distance to the
///     ray instead of the barrier's unbounded speed of eq. (7), averaged over the remembered OOI
///     voxels instead of summed over the visible points. Its size no longer grows with n, m or the
///     sampling density (the paper's sum reaches 1e5-1e6 on a 5x frame), and it goes to zero as the
///     neighbourhood of every OOI point clears. The camera translates along it, which is the
///     translation eq. (9)-(11) induce for each pair (|p_i| / L u_ij), and eq. (3) keeps it centred.
///  3. A stand-off (standoff_velocity and clearance_velocity): v_c1's translation, eq. (3), pulls
///     the camera in only while it is outside the ROI; the addition pushes it back out when it is
///     deeper than r - standoff_depth, so it settles on the ROI boundary, and the unveiling motion
///     is kept tangential to the ROI sphere. A repulsion from the obstacle points nearer than
///     clearance_zone keeps the camera (and a tool that follows it) clear of the leaves.
///  4. A patience budget (PatienceState): after budget_s of unveiling the motion goes back to the
///     best view seen (the most OOI points in a frame) and holds there, so the camera settles
///     even where pushes balance (a stalk behind the middle of a leaf).
///  5. A search along the ROI sphere (plan_view): where the local field of 2 stalls in a balance
///     of pushes, candidate views on the ROI sphere are scored by how many remembered OOI voxels
///     (and the stalk's line extended past them) they would see past the obstacle points of the
///     last frames (ObstacleMap), and the camera moves, tangentially, to the best one. With
///     search_sweep (5b) the camera sweeps a level arc instead and the hold of 4 takes the best
///     frame it saw.
///
/// Eigen only, like the rest of control/.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "unveil/control/types.hpp"

namespace unveil {

/// Parameters of the persistent-unveil additions (YAML section `persistent:`, same names).
struct PersistentParams {
  // 1. Memory of the OOI.
  bool memory = true;              ///< use remembered OOI points (false: only the visible ones)
  double memory_voxel = 0.004;     ///< voxel edge of the memory [m]
  int memory_max_voxels = 4000;    ///< bound on the memory; the least recently seen go first
  double memory_see_through = 0.015;  ///< a pixel that sees this far behind a remembered point contradicts it [m]
  int memory_contradictions = 3;   ///< frames that must contradict a voxel before it is dropped
  // 2. Normalised v_c2.
  double kernel = 0.03;            ///< reach of an obstacle point from a ray [m] (beyond d_c)
  double neighbour = 0.02;         ///< obstacles within this depth of p_i along its ray are its neighbours, not occluders [m]
  double v_max = 0.08;             ///< speed of the unveiling motion for a fully occluded stalk edge [m/s]
  double dead_zone = 0.02;         ///< |field| below this is taken as unveiled (no motion)
  /// Average a_i over the OOI points that an obstacle pushes (a_i != 0) instead of over all of
  /// them: the push does not fade as most of the OOI clears while a few points stay hidden.
  bool mean_over_pushed = false;
  // 3. Stand-off and clearance.
  /// Use addition 3 (false: v_c1 of eq. (3) alone, no clearance push).
  bool standoff = true;
  double standoff_depth = 0.06;    ///< the camera settles between r - standoff_depth and r [m]
  double standoff_gain = 2.0;      ///< [1/s] of the outward push
  double upright_gain = 0.0;       ///< [1/s] of the roll that keeps the image upright (0: off)
  double limit_avoid_gain = 1.0;   ///< gain of the roll that keeps the joints from their limits (0: off)
  double limit_avoid_dead_zone = 0.2;  ///< a joint-limit roll below this is not applied [rad/s]
  /// The joint-limit roll above the dead zone less the dead zone, continuous (false: the roll
  /// itself once it reaches the dead zone; TwoRateLoopParams::limit_avoid_soft).
  bool limit_avoid_soft = false;
  /// Parking: the joint-limit roll fades as the hold's servo brings the camera to its held view,
  /// none within limit_avoid_park_near of it, all of it beyond twice that
  /// (TwoRateLoopParams::limit_avoid_park_near; needs hold_servo). Off: a camera holding its view
  /// with a joint within 1 rad of its limit keeps turning about its axis for seconds.
  bool limit_avoid_park = false;
  double limit_avoid_park_near = 0.02;  ///< [m]
  /// The arm's damped inverse for this controller: the smallest singular value of J_cam below
  /// which the damping grows, and the damping reached at a singularity (StepperParams'
  /// singular_threshold and damping_max; the paper's law keeps the stepper's 0.04). Seen from the
  /// approach side of the ROI, the camera looks nearly along joint 2's axis, the UR5e's wrist
  /// singularity (q5 = 0 or pi): there 0.04 damps the camera's motion along its optical axis to a
  /// stall, off the ROI boundary, or to a crawl.
  double singular_threshold = 0.04;
  /// The arm's inverse at a joint limit (StepperParams' limit_resolve and its roll weight): with
  /// a joint stopped at its limit the other five are solved again for the camera twist, the roll
  /// about the optical axis given up first. Off: the stopped joint's share of the twist is lost,
  /// and a camera holding a view with wrist 1 at its limit turns about its axis instead of
  /// reaching the view.
  bool limit_resolve = false;
  double limit_resolve_roll_weight = 0.1;  ///< weight of the roll in that solve, in [0, 1]
  double limit_resolve_length = 0.1;  ///< [m] a translation of this per second weighs as 1 rad/s
  double clearance = 0.06;         ///< no obstacle point nearer than this [m]
  double clearance_zone = 0.12;    ///< obstacle points nearer than this push the camera away [m]
  double clearance_speed = 0.15;   ///< push at the clearance distance [m/s]
  // 4. Patience.
  /// Use addition 4.
  bool patience = true;
  double budget_s = 4.0;           ///< unveiling time from the first detection before the hold [s]
  /// [1/s] towards the best view during the hold. Through the loop's low-pass of v_c2 (pole -2.5,
  /// tau = 0.4 s) the hold is damped with zeta = 1 / (2 sqrt(tau hold_gain)): 0.88 at 0.8; 2.5
  /// (zeta 0.5) leaves the camera swinging at 1-2 cm/s for seconds.
  double hold_gain = 0.8;
  /// The hold's pull runs in the robot cycle instead (TwoRateLoopParams::hold_servo_gain): the
  /// controller reports the held view's position (PersistentStep::p_world_hold) and leaves the
  /// pull out of v_c2, and the loop moves the camera there from the arm's current pose at
  /// hold_servo_gain, at most search_speed, unfiltered like eq. (3). Through the low-pass the
  /// return from a view 0.3 m away takes 4-5 s at hold_gain 0.8; the servo at 2.5 /s about 2 s.
  /// Needs patience.
  bool hold_servo = false;
  double hold_servo_gain = 2.5;  ///< [1/s]
  /// Score the candidate views of the hold by the length of the stalk they saw: the number of
  /// bins of hold_bin along the memory's principal axis that the view's OOI points within
  /// hold_axis_radius of the axis fall in (false: the share of the memory's voxels the view saw).
  bool hold_by_length = false;
  /// Score the candidate views of the hold by the stalk surface they saw: the sum of z^2 over the
  /// view's OOI points (a pixel at depth z covers z^2 / (f_x f_y) of a surface facing the camera),
  /// so that a view's score does not depend on what the memory holds when the hold begins.
  bool hold_by_area = false;
  /// Weigh each candidate's score by the share of the memory's voxels that a camera at the
  /// candidate, looking at the ROI centre, would see past the obstacle map of the search
  /// (addition 5, the last search_frames frames) when the hold begins. A swaying leaf that the
  /// frames saw cross the line of sight at other moments then counts against a view that one
  /// frame saw clear. Needs search.
  bool hold_clear = false;
  /// Leave a held view that the frames at it see covered (a leaf that sways across its line of
  /// sight for part of each swing): once the camera is within hold_sway_near of the held view
  /// (along the ROI sphere), hold_sway_frames frames in a row with fewer than hold_sway_fraction
  /// of the OOI points the view saw mark it covered, and the hold chooses again among the
  /// candidates farther than hold_sway_radius from every covered view (at most hold_sway_max
  /// views are marked covered; with no candidate left the hold keeps the view). Needs patience.
  bool hold_sway = false;
  double hold_sway_fraction = 0.2;  ///< share of the view's OOI count below which a frame is covered
  int hold_sway_frames = 10;        ///< covered frames in a row that leave the view (0.67 s at 15 fps)
  double hold_sway_radius = 0.05;   ///< [m] candidates this near a covered view are not chosen
  int hold_sway_max = 2;            ///< views marked covered at most
  double hold_sway_near = 0.02;     ///< [m] the camera is at the view (its distance along the sphere)
  double hold_bin = 0.001;          ///< [m] bin along the axis (a row of the image is 0.44 mm at 0.4 m)
  double hold_axis_radius = 0.015;  ///< [m] OOI points farther from the axis do not count
  // 5. Search along the ROI sphere.
  /// Use addition 5.
  bool search = true;
  double search_voxel = 0.005;     ///< voxel edge of the obstacle map [m]
  int search_frames = 60;          ///< frames the obstacle map keeps (the 4 s budget at 15 fps)
  double search_radius = 0.03;     ///< candidate views at r - search_radius from the ROI centre [m]
  double search_max_angle = 0.7;   ///< candidates up to this angle from the approach direction [rad]
  int search_rings = 5;            ///< rings of candidates (8 per ring, plus the axis)
  double search_extend = 0.03;     ///< the stalk's line is extended this far past the seen voxels [m]
  double search_margin = 0.1;      ///< a candidate must see this share of the voxels more than the current view
  double search_speed = 0.2;       ///< top speed towards the chosen view [m/s]
  double search_gain = 2.0;        ///< [1/s] towards the chosen view
  /// Candidates on a level arc instead of the rings: at search_band_elevation above the ROI
  /// centre's height (world z is up), at azimuths (about world z) from search_band_min_azimuth to
  /// search_max_angle either side of the approach, every search_band_step. The stalk hangs from
  /// a level cane with wires along it: from the ROI centre's height the camera looks up at the
  /// stalk and the wires' shadows fall into the cane, and from around the row it looks along them.
  bool search_band = false;
  double search_band_elevation = 0.0;    ///< [rad] of the arc above the ROI centre's height
  double search_band_min_azimuth = 0.0;  ///< [rad] nearest candidate azimuth from the approach
  double search_band_step = 0.1;         ///< [rad] between candidate azimuths
  /// Candidates farther than this from the arm's shoulder (PersistentState::p_world_shoulder,
  /// when the caller sets it) are not candidates: the arm would reach them with its elbow
  /// straight (0: no such test) [m].
  double search_reach = 0.0;
  /// With search_band: sweep the arc instead of planning on it. Once the camera is on the ROI
  /// boundary it travels along the arc (r - search_radius from the centre) at up to search_speed
  /// to its end on the side the arm reaches farther (in steps of search_band_step, out to
  /// search_max_angle, within search_reach of the shoulder), and the hold (addition 4) returns
  /// to the best frame it saw. The planner's predicted share counts unseen space as free and
  /// keeps the camera near the approach; the sweep looks.
  bool search_sweep = false;
  /// [rad] the sweep ends where it brings a joint this near its limit (PersistentState::joint_margin).
  double search_sweep_margin = 0.1;

  /// Empty when usable; else "<field> = <value>: must be ...".
  std::string validate() const;
};

/// A camera's sampled depth image (row-major, z [m]; 0 or NaN: no return), for the memory's
/// free-space test. fx, cx are those of the sampled grid (fx / every for column undersampling).
struct DepthView {
  ///@{
  /// Size of the sampled grid [px].
  int width = 0, height = 0;
  ///@}
  ///@{
  /// Focal lengths and principal point of the sampled grid [px].
  double fx = 0, fy = 0, cx = 0, cy = 0;
  ///@}
  /// Depth per sample, row-major [m].
  std::vector<float> z;
};

/// OOI points remembered in the world frame, fused into voxels (centroid of every point that fell
/// in the voxel). Deterministic: points come out in voxel order.
class OoiMemory {
 public:
  /// An empty memory with the voxel edge, bound and contradiction count of `params`.
  explicit OoiMemory(const PersistentParams& params = {});
  /// Adds the OOI points of a frame (camera frame at capture, pose T_world_cam from the joint
  /// state) and, when `depth` is given, counts a contradiction against every remembered voxel that
  /// the frame sees through (a return more than memory_see_through behind it on its pixel) and is
  /// not an OOI point of this frame; a voxel is dropped after memory_contradictions of them, and a
  /// consistent or OOI observation resets its count. `frame` orders the voxels for the bound.
  void update(const Points& ooi_cam, const Eigen::Isometry3d& T_world_cam, const DepthView* depth, long frame);
  /// The voxel centroids in the frame of the camera at T_world_cam.
  Points points_in(const Eigen::Isometry3d& T_world_cam) const;
  /// Voxels that an OOI point of the last update fell in.
  std::size_t seen_last() const { return seen_last_.size(); }
  /// The voxels an OOI point of the last update fell in, as keys (see contains()).
  const std::vector<std::tuple<long, long, long>>& seen_keys() const { return seen_last_; }
  /// Whether the voxel with this key is remembered.
  bool contains(const std::tuple<long, long, long>& key) const { return voxels_.count(key) > 0; }
  /// Voxels remembered.
  std::size_t size() const { return voxels_.size(); }
  /// Forgets every voxel.
  void clear() { voxels_.clear(); }

 private:
  struct Voxel {
    Eigen::Vector3d sum_world = Eigen::Vector3d::Zero();
    long count = 0;
    long last_seen = 0;
    int contradictions = 0;
  };
  using Key = std::tuple<long, long, long>;
  Key key_of(const Eigen::Vector3d& p_world) const;
  PersistentParams params_;
  std::map<Key, Voxel> voxels_;
  std::vector<Key> seen_last_;
};

/// The normalised occlusion field of addition 2. For OOI point p_i (unit ray d = p_i / |p_i|) and
/// obstacle point p_o with projection s = d'p_o on the ray, eq. (5): the pair counts when
/// 0 < s < |p_i| - neighbour; rho = |p_hat - p_o| - d_c (eq. (6)'s r_hat, at least 0) must be
/// below kernel. Its push is eq. (8)'s direction e_hat = (p_hat - p_o) / |p_hat - p_o| with weight
///   A_o (1 - rho / kernel)^2,   A_o = |p_o|^2 / samples_per_sr  (the surface a sample stands for),
/// and a_i = 6 / kernel^2 sum_o weight e_hat, which is 1 for a straight occluding edge through the
/// ray and 0 when nothing is near it (or the ray is surrounded evenly). The field is the mean of
/// a_i over the OOI points, so it does not depend on how densely either set is sampled.
struct OcclusionField {
  Eigen::Vector3d mean_push = Eigen::Vector3d::Zero();  ///< mean over i of a_i (camera frame)
  std::size_t n = 0;         ///< OOI points used
  std::size_t m = 0;         ///< obstacle points used
  std::size_t pairs = 0;     ///< pairs inside the kernel
  std::size_t occluded = 0;  ///< OOI points with an obstacle within d_c of their ray (hidden)
};
/// `samples_per_sr`: samples per steradian of the obstacle cloud (fx fy / every for a camera with
/// focal lengths fx, fy undersampled every `every` columns).
OcclusionField occlusion_field(const Points& ooi, const Points& obstacles, double d_c, double samples_per_sr,
                               const PersistentParams& params);

/// Addition 2's unveiling motion: the camera-frame linear velocity v_max (|a| - dead_zone) / |a| a
/// for the mean push a of the field (zero inside the dead zone), at most v_max.
Eigen::Vector3d field_velocity(const OcclusionField& field, const PersistentParams& params);

/// Addition 3, beside eq. (3): the outward push k_s (r - depth - |p_r|) (-p_r / |p_r|) when the
/// camera is deeper than r - depth in the ROI (p_r: ROI centre, camera frame); zero otherwise and
/// when depth <= 0 (off).
Twist standoff_velocity(const Eigen::Vector3d& p_cam_roi, double roi_radius, double depth, double gain);

/// Addition 3: the push away from the obstacle points nearer than clearance_zone, each weighted by
/// its area and by how far it is inside the zone, saturated at clearance_speed (at the clearance
/// distance a single surface pushes at full speed). Returns the linear velocity (camera frame)
/// and, in *nearest, the nearest obstacle distance.
Eigen::Vector3d clearance_velocity(const Points& obstacles, double samples_per_sr, const PersistentParams& params,
                                   double* nearest = nullptr);

/// The roll error of a camera with orientation R_base_cam: the signed angle about the optical
/// axis z from the camera's y axis (image down) to the projection of base -z on the image plane
/// (0 when the optical axis is vertical and the projection vanishes).
double upright_roll_error(const Eigen::Matrix3d& R_base_cam);

/// The removal from v of its component along p_r (ROI centre, camera frame): motion tangential
/// to the ROI sphere.
Eigen::Vector3d tangential(const Eigen::Vector3d& v, const Eigen::Vector3d& p_cam_roi);

class ObstacleMap;

/// Addition 4: the best view so far and the budget.
/// The best view is the frame, taken on the ROI boundary, that saw the largest share of the voxels
/// the memory holds when the hold begins (or, without the memory, the most OOI points; with
/// hold_by_area, the largest sum of z^2 over its OOI points).
struct PatienceState {
  double t_detect = -1.0;             ///< capture time of the first frame with an OOI point
  bool chosen = false;                ///< the best view has been chosen (the hold has begun)
  Eigen::Vector3d p_world_best = Eigen::Vector3d::Zero();  ///< camera position of the best view
  /// One candidate for the best view.
  struct View {
    /// Camera position of the frame, world frame.
    Eigen::Vector3d p_world_cam;
    std::vector<std::tuple<long, long, long>> seen;  ///< memory voxels it saw
    std::size_t n = 0;                                ///< OOI points it saw
    Points ooi_world;                                 ///< its OOI points, world frame
    double area = 0.0;                                ///< sum of z^2 over its OOI points [m^2]
  };
  std::vector<View> views;            ///< the frames on the ROI boundary since the detection
  /// Records a frame: n OOI points (the memory voxels `seen`) from p_world_cam at time t;
  /// `on_boundary` frames are candidates for the best view.
  void observe(double t, std::size_t n, std::vector<std::tuple<long, long, long>> seen, const Eigen::Vector3d& p_world_cam,
               bool on_boundary, Points ooi_world = {}, double area = 0.0);
  /// True once the budget after the first detection has run out.
  bool holding(double t, const PersistentParams& params) const;
  /// Chooses the best view against the memory as it is now (once; later calls keep it): by the
  /// share of its voxels each view saw or, with params.hold_by_length, by the length of the
  /// stalk it saw (hold_bin, hold_axis_radius); params.hold_by_area, by the surface it saw, wins
  /// over both.
  /// With params.hold_clear and a map, each score is weighed by the share of the memory's voxels
  /// a camera at the view, looking at p_world_roi, would see past the map (within `range`).
  /// Candidates within hold_sway_radius of a view in `covered` are not chosen (hold_sway).
  void choose(const OoiMemory* memory, const PersistentParams& params = {}, const ObstacleMap* map = nullptr,
              const Eigen::Vector3d& p_world_roi = Eigen::Vector3d::Zero(), double range = 0.0);
  std::size_t n_best = 0;              ///< OOI points the chosen view saw
  std::vector<Eigen::Vector3d> covered;  ///< camera positions of the views left as covered (hold_sway)
  int covered_run = 0;                 ///< covered frames in a row at the held view
  /// hold_sway: counts a frame with n OOI points from p_world_cam while holding and, when the
  /// held view is covered, chooses again (the arguments of choose()). True when the view changed.
  bool leave_if_covered(std::size_t n, const Eigen::Vector3d& p_world_cam, const OoiMemory* memory,
                        const PersistentParams& params, const ObstacleMap* map, const Eigen::Vector3d& p_world_roi,
                        double range);
};

/// Obstacle points of the last search_frames frames, voxelised in the world frame (addition 5).
class ObstacleMap {
 public:
  /// An empty map with the voxel edge and frame count of `params`.
  explicit ObstacleMap(const PersistentParams& params = {});
  /// Adds a frame's obstacle points (camera frame, pose T_world_cam); the oldest frame beyond search_frames
  /// leaves.
  void add_frame(const Points& obstacles_cam, const Eigen::Isometry3d& T_world_cam);
  /// Whether the voxel of p_world holds an obstacle point of the kept frames.
  bool occupied(const Eigen::Vector3d& p_world) const;
  /// Nearest occupied voxel centre within `radius` of p_world (inf when none).
  double nearest(const Eigen::Vector3d& p_world, double radius) const;
  /// Occupied voxels.
  std::size_t size() const { return count_.size(); }

 private:
  std::int64_t key_of(const Eigen::Vector3d& p) const;
  std::int64_t key_of(long i, long j, long k) const;
  PersistentParams params_;
  std::vector<std::vector<std::int64_t>> frames_;
  std::unordered_map<std::int64_t, int> count_;
};

/// The views the search considers, and the one it chose.
struct ViewPlan {
  /// A target was chosen (false: no candidate was clear).
  bool valid = false;
  Eigen::Vector3d p_world_target = Eigen::Vector3d::Zero();  ///< chosen camera position
  double score_target = 0.0;   ///< share of the (extended) OOI points it would see
  double score_current = 0.0;  ///< the same from the current camera position
  int candidates = 0;          ///< candidates scored (clear of obstacles)
};
/// Scores the candidate views (rings around `approach_dir_world`, the unit direction from the ROI
/// centre to the camera at the first detection) by the share of `ooi_world` (and of the points
/// on its principal line, extended by search_extend) whose segment from the view is free of
/// occupied voxels, except within `neighbour` of the OOI point; a point must also be within
/// `range` of the view and within 20 degrees of its optical axis (which looks at the ROI centre).
/// Views nearer than `clearance` to an occupied voxel are not candidates.
ViewPlan plan_view(const Points& ooi_world, const ObstacleMap& map, const Eigen::Vector3d& p_world_roi,
                   const Eigen::Vector3d& approach_dir_world, const Eigen::Vector3d& p_world_cam, double roi_radius,
                   double range, const PersistentParams& params, const Eigen::Vector3d* p_world_shoulder = nullptr);

/// One frame of the persistent-unveil controller: v_c2 of additions 1-4 from the frame's
/// classified points and the camera pose at capture.
struct PersistentStep {
  /// The controller's v_c2 for this frame (camera frame).
  Twist v_c2 = Twist::Zero();
  /// The occlusion field of addition 2.
  OcclusionField field;
  /// The search of addition 5 (valid when it ran).
  ViewPlan plan;
  /// Nearest obstacle point of the frame [m] (clearance_velocity()).
  double nearest_obstacle = 0.0;
  /// The patience budget has run out: the camera holds at the best view.
  bool holding = false;
  /// The camera moves towards the view chosen by the search.
  bool searching = false;
  /// With hold_servo, while holding: the held view's camera position (world frame) for the loop's servo.
  std::optional<Eigen::Vector3d> p_world_hold;
  /// Voxels in the OOI memory after this frame.
  std::size_t memory_size = 0;
};
/// The controller's state across frames.
struct PersistentState {
  /// A fresh state: empty memory and obstacle map, no detection yet.
  explicit PersistentState(const PersistentParams& params = {}) : memory(params), obstacles(params) {}
  /// Addition 1.
  OoiMemory memory;
  /// The obstacle map of addition 5.
  ObstacleMap obstacles;
  /// Addition 4.
  PatienceState patience;
  Eigen::Vector3d approach_dir_world = Eigen::Vector3d::Zero();  ///< set at the first detection
  ViewPlan plan;  ///< the search's current target
  /// The arm's shoulder (the centre of joint 2's travel) in the world frame, for search_reach;
  /// unset: no reach test.
  std::optional<Eigen::Vector3d> p_world_shoulder;
  /// The arm's smallest distance from a joint limit at the frame's capture [rad], when the caller
  /// knows the joint state; the sweep ends where it falls below search_sweep_margin.
  std::optional<double> joint_margin;
  /// The sweep of search_sweep, planned when the camera first reaches the ROI boundary.
  struct Sweep {
    bool planned = false;       ///< its end has been chosen
    bool done = false;          ///< it has ended
    double end = 0.0;           ///< signed azimuth of its end from the approach [rad]
    double start_margin = 0.0;  ///< the joint margin when it began [rad]
  };
  Sweep sweep;  ///< the sweep's progress
};
/// `roi_radius` and `range` (the OOI detection range) are the scene's.
PersistentStep persistent_v_c2(const Points& ooi_cam, const Points& obstacles_cam, const Eigen::Isometry3d& T_world_cam,
                               const Eigen::Vector3d& p_world_roi, double roi_radius, double range, double t, long frame,
                               const DepthView* depth, double d_c, double samples_per_sr, const PersistentParams& params,
                               PersistentState& state);

}  // namespace unveil
