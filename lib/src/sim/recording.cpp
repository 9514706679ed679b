#include "unveil/sim/recording.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "unveil/control/params.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"

namespace fs = std::filesystem;

namespace unveil::sim {

namespace {

// ---- number formatting: 17 significant digits round-trip every double exactly ----
void put(std::string& s, double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  if (!s.empty() && s.back() != '\n') s += ',';
  s += buf;
}
void put(std::string& s, long v) {
  if (!s.empty() && s.back() != '\n') s += ',';
  s += std::to_string(v);
}
template <int N>
void put(std::string& s, const Eigen::Matrix<double, N, 1>& v) {
  for (int i = 0; i < N; ++i) put(s, v(i));
}
void put(std::string& s, const Eigen::Quaterniond& q) {
  put(s, q.w());
  put(s, q.x());
  put(s, q.y());
  put(s, q.z());
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// A parsed CSV: the header's names and the rows, with a field reader that names file, line, column.
struct Csv {
  std::string name;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_of;

  Csv(const std::string& text, const std::string& name_, const std::string& expected_header) : name(name_) {
    std::istringstream is(text);
    std::string line;
    int ln = 0;
    bool first = true;
    while (std::getline(is, line)) {
      ++ln;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      if (first) {
        if (line != expected_header) throw Error(name + ":1: unexpected header (want '" + expected_header + "')");
        header = split(line);
        first = false;
        continue;
      }
      auto f = split(line);
      if (f.size() != header.size())
        throw Error(name + ":" + std::to_string(ln) + ": " + std::to_string(f.size()) + " fields, want " +
                    std::to_string(header.size()));
      rows.push_back(std::move(f));
      line_of.push_back(ln);
    }
    if (first) throw Error(name + ": empty (no header)");
  }
  double num(std::size_t r, std::size_t c) const {
    const std::string& t = rows[r][c];
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    // ERANGE also flags subnormal results, which are exact here: only overflow is an error.
    if (t.empty() || end != t.c_str() + t.size() || (errno == ERANGE && std::abs(v) == HUGE_VAL))
      throw Error(name + ":" + std::to_string(line_of[r]) + ": " + header[c] + " = '" + t + "' is not a number");
    return v;
  }
  long integer(std::size_t r, std::size_t c) const {
    const double v = num(r, c);
    if (v != std::floor(v)) throw Error(name + ":" + std::to_string(line_of[r]) + ": " + header[c] + " is not an integer");
    return static_cast<long>(v);
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vec(std::size_t r, std::size_t c) const {
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v(i) = num(r, c + static_cast<std::size_t>(i));
    return v;
  }
  Eigen::Quaterniond quat(std::size_t r, std::size_t c) const {
    return Eigen::Quaterniond(num(r, c), num(r, c + 1), num(r, c + 2), num(r, c + 3));
  }
};

std::string twist_names(const std::string& prefix) {
  return prefix + "_vx," + prefix + "_vy," + prefix + "_vz," + prefix + "_wx," + prefix + "_wy," + prefix + "_wz";
}
const std::string kPoseNames = "x,y,z,qw,qx,qy,qz";
const std::string kFramesHeader = "frame,file,t_capture,t_arrival,ms,n,m,pairs,r_hat_clamped,lever_clamped," +
                                  twist_names("v_c2") + "," + kPoseNames +
                                  ",stalk_pixels_visible,stalk_pixels_unoccluded,visible_fraction,render_ms";
const std::string kJointsHeader = "t,q1,q2,q3,q4,q5,q6," + kPoseNames + ",distance_m,theta_rad";
const std::string kTwistsHeader = "t," + twist_names("v_c1") + "," + twist_names("v_c2") + "," + twist_names("u_c") +
                                  "," + twist_names("u_f");

bool same_q(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.coeffs() == b.coeffs(); }

nlohmann::json iso_json(const Eigen::Isometry3d& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c));
    rows.push_back(row);
  }
  return rows;
}
Eigen::Isometry3d json_iso(const nlohmann::json& j) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = j.at(static_cast<std::size_t>(r)).at(static_cast<std::size_t>(c)).get<double>();
  return T;
}
nlohmann::json v3_json(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
nlohmann::json vq_json(const JointVector& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < 6; ++i) a.push_back(v(i));
  return a;
}
// JSON has no NaN/inf: -1 stands for "never" in the times already; other non-finite values are null.
nlohmann::json num_json(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

bool FrameRow::operator==(const FrameRow& o) const {
  return index == o.index && file == o.file && t_capture == o.t_capture && t_arrival == o.t_arrival && ms == o.ms &&
         n == o.n && m == o.m && pairs == o.pairs && r_hat_clamped == o.r_hat_clamped && lever_clamped == o.lever_clamped &&
         v_c2 == o.v_c2 && p_world_cam == o.p_world_cam && same_q(q_world_cam, o.q_world_cam) &&
         stalk_pixels_visible == o.stalk_pixels_visible && stalk_pixels_unoccluded == o.stalk_pixels_unoccluded &&
         visible_fraction == o.visible_fraction && render_ms == o.render_ms;
}
bool JointRow::operator==(const JointRow& o) const {
  return t == o.t && q == o.q && p_world_cam == o.p_world_cam && same_q(q_world_cam, o.q_world_cam) &&
         distance_m == o.distance_m && theta_rad == o.theta_rad;
}
bool TwistRow::operator==(const TwistRow& o) const {
  return t == o.t && v_c1 == o.v_c1 && v_c2 == o.v_c2 && u_c == o.u_c && u_c_filtered == o.u_c_filtered;
}
bool RecordingSetup::operator==(const RecordingSetup& o) const {
  const ControlParams& a = control;
  const ControlParams& b = o.control;
  return scene == o.scene && a.d_c == b.d_c && a.d_0 == b.d_0 && a.k == b.k && a.k_p == b.k_p && a.k_o == b.k_o &&
         a.roi_radius == b.roi_radius && a.r_hat_min == b.r_hat_min && a.lever_min == b.lever_min &&
         ooi_range_m == o.ooi_range_m && every == o.every && camera_fps == o.camera_fps &&
         robot_period == o.robot_period && low_pass_pole == o.low_pass_pole && low_pass_input == o.low_pass_input && rate == o.rate &&
         controller == o.controller && roi_center_world == o.roi_center_world &&
         T_world_base.matrix() == o.T_world_base.matrix() && T_flange_cam.matrix() == o.T_flange_cam.matrix() &&
         frame_every == o.frame_every && joints_every == o.joints_every;
}

std::string frame_file_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frames/%06d.pcd", index);
  return buf;
}

Eigen::Isometry3d pose_of(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

namespace {
// Rows are in time order: binary search for the first row at or after t - 1e-9.
const JointRow* row_at(const std::vector<JointRow>& rows, double t) {
  auto it = std::lower_bound(rows.begin(), rows.end(), t - 1e-9, [](const JointRow& r, double v) { return r.t < v; });
  if (it == rows.end() || std::abs(it->t - t) > 1e-9) return nullptr;
  return &*it;
}
}  // namespace

std::optional<Eigen::Isometry3d> pose_at(const std::vector<JointRow>& rows, double t) {
  const JointRow* r = row_at(rows, t);
  if (!r) return std::nullopt;
  return pose_of(r->p_world_cam, r->q_world_cam);
}

std::optional<JointVector> joints_at(const std::vector<JointRow>& rows, double t) {
  const JointRow* r = row_at(rows, t);
  if (!r) return std::nullopt;
  return r->q;
}

// ---- CSV ----

std::string frames_csv_header() { return kFramesHeader; }
std::string joints_csv_header() { return kJointsHeader; }
std::string twists_csv_header() { return kTwistsHeader; }

std::string frames_csv_row(const FrameRow& r) {
  std::string s;
  put(s, static_cast<long>(r.index));
  s += ',';
  s += r.file;
  put(s, r.t_capture);
  put(s, r.t_arrival);
  put(s, r.ms);
  put(s, r.n);
  put(s, r.m);
  put(s, r.pairs);
  put(s, r.r_hat_clamped);
  put(s, r.lever_clamped);
  put<6>(s, r.v_c2);
  put<3>(s, r.p_world_cam);
  put(s, r.q_world_cam);
  put(s, r.stalk_pixels_visible);
  put(s, r.stalk_pixels_unoccluded);
  put(s, r.visible_fraction);
  put(s, r.render_ms);
  s += '\n';
  return s;
}

std::string joints_csv_row(const JointRow& r) {
  std::string s;
  put(s, r.t);
  put<6>(s, r.q);
  put<3>(s, r.p_world_cam);
  put(s, r.q_world_cam);
  put(s, r.distance_m);
  put(s, r.theta_rad);
  s += '\n';
  return s;
}

std::string twists_csv_row(const TwistRow& r) {
  std::string s;
  put(s, r.t);
  put<6>(s, r.v_c1);
  put<6>(s, r.v_c2);
  put<6>(s, r.u_c);
  put<6>(s, r.u_c_filtered);
  s += '\n';
  return s;
}

std::string frames_csv(const std::vector<FrameRow>& rows) {
  std::string s = kFramesHeader + "\n";
  for (const FrameRow& r : rows) s += frames_csv_row(r);
  return s;
}

std::string joints_csv(const std::vector<JointRow>& rows) {
  std::string s = kJointsHeader + "\n";
  for (const JointRow& r : rows) s += joints_csv_row(r);
  return s;
}

std::string twists_csv(const std::vector<TwistRow>& rows) {
  std::string s = kTwistsHeader + "\n";
  for (const TwistRow& r : rows) s += twists_csv_row(r);
  return s;
}

std::vector<FrameRow> parse_frames_csv(const std::string& text, const std::string& name) {
  const Csv csv(text, name, kFramesHeader);
  std::vector<FrameRow> out;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    FrameRow f;
    f.index = static_cast<int>(csv.integer(r, 0));
    f.file = csv.rows[r][1];
    f.t_capture = csv.num(r, 2);
    f.t_arrival = csv.num(r, 3);
    f.ms = csv.num(r, 4);
    f.n = csv.integer(r, 5);
    f.m = csv.integer(r, 6);
    f.pairs = csv.integer(r, 7);
    f.r_hat_clamped = csv.integer(r, 8);
    f.lever_clamped = csv.integer(r, 9);
    f.v_c2 = csv.vec<6>(r, 10);
    f.p_world_cam = csv.vec<3>(r, 16);
    f.q_world_cam = csv.quat(r, 19);
    f.stalk_pixels_visible = csv.integer(r, 23);
    f.stalk_pixels_unoccluded = csv.integer(r, 24);
    f.visible_fraction = csv.num(r, 25);
    f.render_ms = csv.num(r, 26);
    out.push_back(f);
  }
  return out;
}

std::vector<JointRow> parse_joints_csv(const std::string& text, const std::string& name) {
  const Csv csv(text, name, kJointsHeader);
  std::vector<JointRow> out;
  out.reserve(csv.rows.size());
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    JointRow j;
    j.t = csv.num(r, 0);
    j.q = csv.vec<6>(r, 1);
    j.p_world_cam = csv.vec<3>(r, 7);
    j.q_world_cam = csv.quat(r, 10);
    j.distance_m = csv.num(r, 14);
    j.theta_rad = csv.num(r, 15);
    out.push_back(j);
  }
  return out;
}

std::vector<TwistRow> parse_twists_csv(const std::string& text, const std::string& name) {
  const Csv csv(text, name, kTwistsHeader);
  std::vector<TwistRow> out;
  out.reserve(csv.rows.size());
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    TwistRow w;
    w.t = csv.num(r, 0);
    w.v_c1 = csv.vec<6>(r, 1);
    w.v_c2 = csv.vec<6>(r, 7);
    w.u_c = csv.vec<6>(r, 13);
    w.u_c_filtered = csv.vec<6>(r, 19);
    out.push_back(w);
  }
  return out;
}

// ---- summary.json ----

std::string summary_json(const RecordingSetup& setup, const VineSummary* s) {
  nlohmann::json j;
  j["complete"] = s != nullptr;
  nlohmann::json st;
  st["scene"] = setup.scene;
  st["d_c"] = setup.control.d_c;
  st["d_0"] = setup.control.d_0;
  st["k"] = setup.control.k;
  st["k_p"] = setup.control.k_p;
  st["k_o"] = setup.control.k_o;
  st["roi_radius"] = setup.control.roi_radius;
  st["r_hat_min"] = setup.control.r_hat_min;
  st["lever_min"] = setup.control.lever_min;
  st["ooi_range_m"] = setup.ooi_range_m;
  st["every"] = setup.every;
  st["camera_fps"] = setup.camera_fps;
  st["robot_period"] = setup.robot_period;
  st["low_pass_pole"] = setup.low_pass_pole;
  st["low_pass_input"] = setup.low_pass_input;
  st["rate"] = setup.rate;
  st["controller"] = setup.controller;
  st["roi_center_world"] = v3_json(setup.roi_center_world);
  st["T_world_base"] = iso_json(setup.T_world_base);
  st["T_flange_cam"] = iso_json(setup.T_flange_cam);
  st["frame_every"] = setup.frame_every;
  st["joints_every"] = setup.joints_every;
  j["setup"] = st;
  if (s) {
    j["controller"] = s->controller;
    j["rate"] = s->rate;
    j["duration_s"] = s->duration_s;
    j["roi_radius_m"] = s->roi_radius_m;
    j["roi_center_world"] = v3_json(s->roi_center_world);
    j["start_distance_m"] = s->start_distance_m;
    j["final_distance_m"] = s->final_distance_m;
    j["start_theta_rad"] = s->start_theta_rad;
    j["final_theta_rad"] = s->final_theta_rad;
    j["visible_first_detection"] = s->visible_first_detection;
    j["visible_final"] = s->visible_final;
    j["visible_final_mean_1s"] = s->visible_final_mean_1s;
    j["visible_max"] = s->visible_max;
    j["first_detection_visible_fraction"] = num_json(s->first_detection_visible_fraction);
    j["initial_visible_fraction"] = s->initial_visible_fraction;
    j["final_visible_fraction"] = s->final_visible_fraction;
    j["time_detection_s"] = s->time_detection_s;
    j["time_roi_s"] = s->time_roi_s;
    j["time_settle_s"] = s->time_settle_s;
    j["max_pipeline_ms"] = s->max_pipeline_ms;
    j["median_pipeline_ms"] = s->median_pipeline_ms;
    j["p99_pipeline_ms"] = s->p99_pipeline_ms;
    j["max_render_ms"] = s->max_render_ms;
    j["max_every_cycle_ms"] = s->max_every_cycle_ms;
    j["frames"] = s->frames;
    j["frames_dropped"] = s->frames_dropped;
    j["cycles"] = s->cycles;
    j["wall_s"] = s->wall_s;
    j["max_joint_speed_ratio"] = s->max_joint_speed_ratio;
    j["min_limit_margin_rad"] = s->min_limit_margin_rad;
    j["limits_ok"] = s->limits_ok;
    j["v_c2_saturated_frames"] = s->v_c2_saturated_frames;
    j["max_raw_v_c2_linear"] = s->max_raw_v_c2_linear;
    j["max_raw_v_c2_angular"] = s->max_raw_v_c2_angular;
    j["scaled_cycles"] = s->scaled_cycles;
    j["singular_cycles"] = s->singular_cycles;
    j["limit_cycles"] = s->limit_cycles;
    j["stale_cycles"] = s->stale_cycles;
    j["pairs_total"] = s->pairs_total;
    j["r_hat_clamped_total"] = s->r_hat_clamped_total;
    j["lever_clamped_total"] = s->lever_clamped_total;
    j["q0"] = vq_json(s->q0);
    j["q_final"] = vq_json(s->q_final);
    j["memory_voxels_final"] = s->memory_voxels_final;
    j["hold_frames"] = s->hold_frames;
    j["search_frames"] = s->search_frames;
    j["min_obstacle_distance_m"] = num_json(s->min_obstacle_distance_m);
  }
  return j.dump(2) + "\n";
}

RecordingSetup parse_setup_json(const std::string& text, const std::string& name, bool* complete) {
  RecordingSetup st;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (complete) *complete = j.value("complete", false);
    const nlohmann::json& s = j.at("setup");
    st.scene = s.at("scene").get<std::string>();
    st.control.d_c = s.at("d_c").get<double>();
    st.control.d_0 = s.at("d_0").get<double>();
    st.control.k = s.at("k").get<double>();
    st.control.k_p = s.at("k_p").get<double>();
    st.control.k_o = s.at("k_o").get<double>();
    st.control.roi_radius = s.at("roi_radius").get<double>();
    st.control.r_hat_min = s.at("r_hat_min").get<double>();
    st.control.lever_min = s.at("lever_min").get<double>();
    st.ooi_range_m = s.at("ooi_range_m").get<double>();
    st.every = s.at("every").get<int>();
    st.camera_fps = s.at("camera_fps").get<double>();
    st.robot_period = s.at("robot_period").get<double>();
    st.low_pass_pole = s.at("low_pass_pole").get<double>();
    st.low_pass_input = s.at("low_pass_input").get<std::string>();
    if (st.low_pass_input != "v_c2" && st.low_pass_input != "u_c")
      throw Error(name + ": setup.low_pass_input = '" + st.low_pass_input + "': must be v_c2 or u_c");
    st.rate = s.at("rate").get<std::string>();
    st.controller = s.at("controller").get<std::string>();
    const auto& c = s.at("roi_center_world");
    st.roi_center_world = Eigen::Vector3d(c.at(0).get<double>(), c.at(1).get<double>(), c.at(2).get<double>());
    st.T_world_base = json_iso(s.at("T_world_base"));
    st.T_flange_cam = json_iso(s.at("T_flange_cam"));
    st.frame_every = s.at("frame_every").get<int>();
    st.joints_every = s.at("joints_every").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(name + ": " + e.what());
  }
  const std::string err = st.control.validate();
  if (!err.empty()) throw Error(name + ": setup." + err);
  return st;
}

// ---- writer ----

std::string RecordingOptions::validate() const {
  if (frame_every < 1) return field_message("frame_every", std::to_string(frame_every), "must be >= 1");
  if (joints_every < 1) return field_message("joints_every", std::to_string(joints_every), "must be >= 1");
  if (!(checkpoint_s > 0.0)) return invalid_field("checkpoint_s", checkpoint_s, "positive");
  return {};
}

AppendFile::AppendFile(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) throw Error(path + ": cannot open for appending (" + std::strerror(errno) + ")");
}
AppendFile::AppendFile(AppendFile&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) { o.fd_ = -1; }
AppendFile& AppendFile::operator=(AppendFile&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}
AppendFile::~AppendFile() {
  if (fd_ >= 0) ::close(fd_);
}
void AppendFile::append(const std::string& bytes) {
  if (fd_ < 0) throw Error(path_ + ": not open");
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t w = ::write(fd_, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw Error(path_ + ": write failed (" + std::strerror(errno) + ")");
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
}

RecordingWriter::RecordingWriter(std::string dir, const RecordingSetup& setup, RecordingOptions options)
    : dir_(std::move(dir)), setup_(setup), options_(options) {
  const std::string e = options_.validate();
  if (!e.empty()) throw Error("recording: " + e);
  setup_.frame_every = options_.frame_every;
  setup_.joints_every = options_.joints_every;
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "frames", ec);
  if (ec) throw Error(dir_ + ": cannot create the directory: " + ec.message());
  const fs::path d(dir_);
  write_file_atomic((d / "summary.json").string(), summary_json(setup_, nullptr));
  // Headers first, atomically (a kill never leaves a CSV without its header), then append rows.
  write_file_atomic((d / "frames.csv").string(), kFramesHeader + "\n");
  write_file_atomic((d / "joints.csv").string(), kJointsHeader + "\n");
  write_file_atomic((d / "twists.csv").string(), kTwistsHeader + "\n");
  frames_csv_ = AppendFile((d / "frames.csv").string());
  joints_csv_ = AppendFile((d / "joints.csv").string());
  twists_csv_ = AppendFile((d / "twists.csv").string());
}

RecordingWriter::~RecordingWriter() {
  try {
    flush_cycles();
  } catch (const std::exception&) {
    // a destructor must not throw; the rows already appended stay
  }
}

void RecordingWriter::flush_cycles() {
  if (!joints_buf_.empty()) joints_csv_.append(joints_buf_);
  if (!twists_buf_.empty()) twists_csv_.append(twists_buf_);
  joints_buf_.clear();
  twists_buf_.clear();
}

void RecordingWriter::on_cycle(const CycleRecord& c) {
  if (c.capture || cycle_ % options_.joints_every == 0) {
    JointRow j;
    j.t = c.t;
    j.q = c.q;
    j.p_world_cam = c.T_world_cam.translation();
    j.q_world_cam = Eigen::Quaterniond(c.T_world_cam.rotation());
    j.distance_m = c.distance_m;
    j.theta_rad = c.theta_rad;
    joints_buf_ += joints_csv_row(j);
    TwistRow w;
    w.t = c.t;
    w.v_c1 = c.v_c1;
    w.v_c2 = c.v_c2;
    w.u_c = c.u_c;
    w.u_c_filtered = c.u_c_filtered;
    twists_buf_ += twists_csv_row(w);
  }
  ++cycle_;
  if (c.t - last_flush_t_ >= options_.checkpoint_s || joints_buf_.size() > (1u << 20)) {
    last_flush_t_ = c.t;
    flush_cycles();
  }
}

void RecordingWriter::on_frame(const FrameRecord& f) {
  FrameRow r;
  r.index = f.index;
  r.t_capture = f.t_capture;
  r.t_arrival = f.t_arrival;
  if (f.pipeline) {
    r.ms = f.pipeline->ms;
    r.n = static_cast<long>(f.pipeline->v2.n);
    r.m = static_cast<long>(f.pipeline->v2.m);
    r.pairs = static_cast<long>(f.pipeline->v2.pairs);
    r.r_hat_clamped = static_cast<long>(f.pipeline->v2.r_hat_clamped);
    r.lever_clamped = static_cast<long>(f.pipeline->v2.lever_clamped);
    r.v_c2 = f.pipeline->v2.v_c2;
  }
  r.p_world_cam = f.T_world_cam.translation();
  r.q_world_cam = Eigen::Quaterniond(f.T_world_cam.rotation());
  r.stalk_pixels_visible = f.truth.stalk_pixels_visible;
  r.stalk_pixels_unoccluded = f.truth.stalk_pixels_unoccluded;
  r.visible_fraction = f.truth.visible_fraction;
  r.render_ms = f.render_ms;
  const bool with_pcd = f.frame && f.index % options_.frame_every == 0;
  if (with_pcd) {
    r.file = frame_file_name(f.index);
    write_pcd((fs::path(dir_) / r.file).string(), *f.frame, true, true, PcdFormat::binary_compressed);
  }
  // The cycles so far, then the frame's row: the row appears only once its PCD is complete on disk.
  flush_cycles();
  frames_csv_.append(frames_csv_row(r));
  ++frames_recorded_;
  if (with_pcd) ++frames_written_;
}

void RecordingWriter::finish(const VineSummary& summary) {
  flush_cycles();
  write_file_atomic((fs::path(dir_) / "summary.json").string(), summary_json(setup_, &summary));
}

// ---- reader ----

namespace {
/// The text up to and including its last '\n': a line without one was cut short by a kill.
std::string complete_lines(std::string text, int& torn) {
  const auto last = text.find_last_of('\n');
  const std::size_t keep = last == std::string::npos ? 0 : last + 1;
  if (keep < text.size()) {
    ++torn;
    text.resize(keep);
  }
  return text;
}
}  // namespace

Recording read_recording(const std::string& dir) {
  Recording rec;
  const fs::path d(dir);
  if (!fs::is_directory(d)) throw Error(dir + ": not a directory");
  const std::string sj = (d / "summary.json").string();
  rec.summary_json = read_file_bytes(sj);
  rec.setup = parse_setup_json(rec.summary_json, sj, &rec.complete);
  const std::string fc = (d / "frames.csv").string();
  rec.frames = parse_frames_csv(complete_lines(read_file_bytes(fc), rec.torn_lines), fc);
  const fs::path jc = d / "joints.csv", tc = d / "twists.csv";
  if (fs::exists(jc)) rec.joints = parse_joints_csv(complete_lines(read_file_bytes(jc.string()), rec.torn_lines), jc.string());
  if (fs::exists(tc)) rec.twists = parse_twists_csv(complete_lines(read_file_bytes(tc.string()), rec.torn_lines), tc.string());
  return rec;
}

}  // namespace unveil::sim
