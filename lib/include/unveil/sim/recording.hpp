/// @file
/// The recording of a vine run (`unveil vine --out DIR`) and its reader (`unveil replay DIR`).
///
///   DIR/frames/NNNNNN.pcd  camera frame NNNNNN (from 0) as the camera gave it, 5x undersampled
///                          (organized 256 x 720, invalid points as (0,0,0)), x y z rgb label
///                          (label = the renderer's truth, 1 = stalk; the pipeline ignores it and
///                          segments by colour), binary_compressed. With --frame-every N only every
///                          N-th frame is written.
///   DIR/frames.csv         one row per camera frame: index, file (empty if not written), capture and
///                          arrival time, pipeline ms, n, m, pairs, clamp counts, the v_c2 the loop
///                          computed, the camera pose at capture, the truth on the rendered pixels.
///   DIR/joints.csv         t, q1..q6 [rad], camera pose T_world_cam (x y z [m], qw qx qy qz),
///                          distance to the ROI centre [m], theta of eq. (4) [rad]; every robot cycle
///                          (2 ms) or every --joints-every cycles, and always at the capture cycles.
///   DIR/twists.csv         t, v_c1, v_c2 (held, as used), u_c = v_c1 + v_c2 (eq. (1)), u_c after the
///                          low-pass filter (what the stepper got); same rows as joints.csv.
///   DIR/summary.json       the set-up (to process the frames again) and the figures of merit.
///
/// Times are seconds from the start; a row's pose is the one its cycle computed v_c1 at. Twists are
/// camera body twists [v; w]. Numbers are written with 17 significant digits (read back exactly).
///
/// Surviving a kill (SIGKILL, power cut of the process, crash) at any instant:
/// - each frame PCD is written to a temporary name and renamed into place, *then* its row is
///   appended to frames.csv: a row in frames.csv always names a complete PCD;
/// - the CSV headers are written (atomically) when the writer starts; rows are appended as the run
///   goes (one write(2) per batch, no stdio buffering left behind): joints.csv and twists.csv rows
///   are handed to the kernel before every frame row and at least every checkpoint_s of simulated
///   time, so a killed run loses at most the last moments of joints/twists, never a reported frame;
/// - a kill can cut the last appended line short: a line counts only once its `\n` is there, and
///   read_recording() drops an unterminated tail (Recording::torn_lines says how many files had one);
/// - summary.json is written at the start ("complete": false, with the set-up) and replaced at the
///   end ("complete": true, the figures); `unveil replay` works from either.
/// Nothing is kept in memory per row: a recording of any length costs the same memory.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"
#include "unveil/robot/ur5e.hpp"
#include "unveil/sim/vine_loop.hpp"

namespace unveil::sim {

/// One row of frames.csv: a camera frame, what the pipeline made of it and where the camera was.
struct FrameRow {
  /// Frame number, from 0 in capture order.
  int index = 0;
  std::string file;  ///< relative to DIR ("frames/000012.pcd"); empty when not written
  ///@{
  /// Capture time and arrival time of v_c2 [s] (simulated), and the pipeline's time [ms].
  double t_capture = 0.0, t_arrival = 0.0, ms = 0.0;
  ///@}
  ///@{
  /// The counts of UnveilResult: OOI points n, obstacle points m, contributing pairs, pairs at r_hat_min,
  /// pairs at lever_min.
  long n = 0, m = 0, pairs = 0, r_hat_clamped = 0, lever_clamped = 0;
  ///@}
  Twist v_c2 = Twist::Zero();  ///< as the live loop computed it from this frame
  /// Camera position at capture, world frame [m].
  Eigen::Vector3d p_world_cam = Eigen::Vector3d::Zero();
  /// Camera orientation at capture, world frame.
  Eigen::Quaterniond q_world_cam = Eigen::Quaterniond::Identity();
  ///@{
  /// Stalk pixels in the frame: visible, and those the stalk would cover without occluders (ground truth).
  long stalk_pixels_visible = 0, stalk_pixels_unoccluded = 0;
  ///@}
  /// stalk_pixels_visible / stalk_pixels_unoccluded.
  double visible_fraction = 0.0;
  /// Time the virtual camera took to render the frame [ms].
  double render_ms = 0.0;
  /// Field-by-field equality (the round trip of the CSV).
  bool operator==(const FrameRow& o) const;
};

/// One row of joints.csv: the arm's state at the end of a robot cycle.
struct JointRow {
  /// Time [s].
  double t = 0.0;
  /// Joint angles [rad], base to wrist 3.
  JointVector q = JointVector::Zero();
  /// Camera position, world frame [m].
  Eigen::Vector3d p_world_cam = Eigen::Vector3d::Zero();
  /// Camera orientation, world frame.
  Eigen::Quaterniond q_world_cam = Eigen::Quaterniond::Identity();
  ///@{
  /// Distance from the camera to the ROI centre [m] and the centring angle theta of eq. (4) [rad].
  double distance_m = 0.0, theta_rad = 0.0;
  ///@}
  /// Field-by-field equality (the round trip of the CSV).
  bool operator==(const JointRow& o) const;
};

/// One row of twists.csv: the loop's twists in a robot cycle (camera frame, [v; w]).
struct TwistRow {
  /// Time [s].
  double t = 0.0;
  ///@{
  /// v_c1 of eq. (3), the held v_c2, u_c = v_c1 + v_c2 of eq. (1), and the twist sent to the stepper
  /// (LoopStep).
  Twist v_c1 = Twist::Zero(), v_c2 = Twist::Zero(), u_c = Twist::Zero(), u_c_filtered = Twist::Zero();
  ///@}
  /// Field-by-field equality (the round trip of the CSV).
  bool operator==(const TwistRow& o) const;
};

/// What it takes to process the frames again, and how they were recorded (summary.json "setup").
struct RecordingSetup {
  std::string scene = "default";  ///< scene description (file, "default", "random:SEED")
  ControlParams control;          ///< d_c, d_0, k, k_p, k_o, r, clamps
  /// OOI detection range of the segmentation [m] (SegmentParams::ooi_range_m).
  double ooi_range_m = 0.5;
  int every = 5;                  ///< undersampling already applied to the recorded frames
  ///@{
  /// Camera rate [1/s], robot cycle [s] and low-pass pole [1/s] of the loop.
  double camera_fps = 15.0, robot_period = 0.002, low_pass_pole = -2.5;
  ///@}
  std::string low_pass_input = "v_c2";  ///< what the low-pass smooths: "v_c2" or "u_c" (two_rate_loop.hpp)
  ///@{
  /// The loop's v_c2 rate and controller, by name (V2Rate, VineController).
  std::string rate = "paper", controller = "paper";
  ///@}
  /// ROI centre, world frame [m].
  Eigen::Vector3d roi_center_world = Eigen::Vector3d::Zero();
  /// Pose of the arm's base in the world.
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  /// Camera mount on the flange.
  Eigen::Isometry3d T_flange_cam = Eigen::Isometry3d::Identity();
  ///@{
  /// RecordingOptions::frame_every and joints_every of the run.
  int frame_every = 1, joints_every = 1;
  ///@}
  /// Field-by-field equality (the round trip of summary.json).
  bool operator==(const RecordingSetup& o) const;
};

/// How much of a run RecordingWriter writes.
struct RecordingOptions {
  int frame_every = 1;        ///< write every N-th frame's PCD
  int joints_every = 1;       ///< joints.csv / twists.csv every N robot cycles (capture cycles always)
  double checkpoint_s = 1.0;  ///< append the buffered joints/twists rows at least this often (simulated s)
  /// Empty when usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// A file opened for appending whole lines with write(2): what append() returns from is in the
/// kernel's hands (it survives the process being killed). Throws Error on failure.
class AppendFile {
 public:
  /// Not open.
  AppendFile() = default;
  /// Opens (creates) `path` for appending.
  explicit AppendFile(const std::string& path);
  /// Takes over `o`'s file; `o` is left closed.
  AppendFile(AppendFile&& o) noexcept;
  /// Closes this file and takes over `o`'s.
  AppendFile& operator=(AppendFile&& o) noexcept;
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;
  /// Closes the file.
  ~AppendFile();
  /// Writes all of `bytes` at the end of the file; throws Error on failure.
  void append(const std::string& bytes);
  /// Whether a file is open.
  bool is_open() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
  std::string path_;
};

/// Writes a recording while the loop runs (it is the loop's observer). Progress on stderr is the
/// caller's business: frames_written() says how many frames are complete on disk (PCD and row).
class RecordingWriter : public VineLoopObserver {
 public:
  /// Creates DIR and DIR/frames; writes summary.json with the set-up and "complete": false, and
  /// the three CSVs with their header line (replacing any older ones).
  RecordingWriter(std::string dir, const RecordingSetup& setup, RecordingOptions options = {});
  /// Appends what is buffered (a run that ends by an exception keeps its rows).
  ~RecordingWriter() override;
  /// Buffers the cycle's joints and twists rows (every joints_every cycles, and at captures).
  void on_cycle(const CycleRecord& c) override;
  /// Writes the frame's PCD (every frame_every frames) and appends its frames.csv row.
  void on_frame(const FrameRecord& f) override;
  /// Appends the rest of the rows and writes summary.json (complete: true) with the figures of merit.
  void finish(const VineSummary& summary);
  /// Frames complete on disk (PCD and row).
  int frames_written() const { return frames_written_; }
  int frames_recorded() const { return frames_recorded_; }  ///< rows in frames.csv
  /// The recording's directory DIR.
  const std::string& dir() const { return dir_; }

 private:
  void flush_cycles();
  std::string dir_;
  RecordingSetup setup_;
  RecordingOptions options_;
  AppendFile frames_csv_, joints_csv_, twists_csv_;
  std::string joints_buf_, twists_buf_;  ///< rows not yet appended
  long cycle_ = 0;
  double last_flush_t_ = 0.0;
  int frames_written_ = 0, frames_recorded_ = 0;
};

/// A recording as read back by read_recording().
struct Recording {
  /// frames.csv
  std::vector<FrameRow> frames;
  /// joints.csv (empty if absent)
  std::vector<JointRow> joints;
  /// twists.csv (empty if absent)
  std::vector<TwistRow> twists;
  /// summary.json's "setup"
  RecordingSetup setup;
  bool complete = false;       ///< summary.json says the run finished
  int torn_lines = 0;          ///< CSVs whose last line was cut short (a killed run); dropped
  std::string summary_json;    ///< summary.json as text
};

/// "frames/NNNNNN.pcd".
std::string frame_file_name(int index);

/// The CSV header lines (no `\n`) and rows (`\n`-terminated).
///@{
std::string frames_csv_header();
std::string joints_csv_header();
std::string twists_csv_header();
std::string frames_csv_row(const FrameRow& r);
std::string joints_csv_row(const JointRow& r);
std::string twists_csv_row(const TwistRow& r);
///@}
/// The CSV texts (header line + rows) and their parsers; parse errors throw Error naming
/// `name`, the line and the column.
///@{
std::string frames_csv(const std::vector<FrameRow>& rows);
std::string joints_csv(const std::vector<JointRow>& rows);
std::string twists_csv(const std::vector<TwistRow>& rows);
std::vector<FrameRow> parse_frames_csv(const std::string& text, const std::string& name);
std::vector<JointRow> parse_joints_csv(const std::string& text, const std::string& name);
std::vector<TwistRow> parse_twists_csv(const std::string& text, const std::string& name);
///@}

/// summary.json text: {"complete", "setup": {...}, the VineSummary keys (final_distance_m, ...)}.
std::string summary_json(const RecordingSetup& setup, const VineSummary* summary);
/// The set-up of a summary.json text; `complete` (if given) receives its "complete" flag. Throws Error naming
/// `name`.
RecordingSetup parse_setup_json(const std::string& text, const std::string& name, bool* complete = nullptr);

/// Reads DIR: summary.json (required, for the set-up), frames.csv (required), joints.csv and
/// twists.csv (if present). An unterminated last line of a CSV (a run killed mid-append) is
/// dropped and counted in torn_lines. Throws Error naming the file.
Recording read_recording(const std::string& dir);

/// The camera pose of the joints row at time t (within 1e-9 s), if there is one.
std::optional<Eigen::Isometry3d> pose_at(const std::vector<JointRow>& rows, double t);
/// The joint angles of the row logged at time t (within 1 ns), if any.
std::optional<JointVector> joints_at(const std::vector<JointRow>& rows, double t);
/// The pose with translation p and rotation q.
Eigen::Isometry3d pose_of(const Eigen::Vector3d& p, const Eigen::Quaterniond& q);

}  // namespace unveil::sim
