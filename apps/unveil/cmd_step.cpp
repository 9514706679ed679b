// unveil step: one stepper step of the UR5e, q_dot = J^+(q) u_c (Section III), with the
// stepper's damping, speed scaling and position limits.
#include <cmath>
#include <iostream>
#include <iterator>
#include <limits>
#include <sstream>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/robot/stepper.hpp"

namespace unveil::app {
namespace {


std::string list_text(const double* v, std::size_t n) {
  std::ostringstream os;
  os.precision(10);
  for (std::size_t i = 0; i < n; ++i) os << (i ? "," : "") << v[i];
  return os.str();
}

// The stepper options are empty unless given, so that the library's defaults are used exactly;
// their help text shows those defaults.
struct Options {
  std::string q, twist, dt;
  std::string mount;
  std::string max_speed_deg, q_min, q_max, margin, threshold, damping;
  Options() {
    const auto m = default_d435_mount_xyz_rotvec();
    mount = list_text(m.data(), m.size());
  }
};

/// The u_c field of the JSON object on stdin (as `unveil velocity` prints it). JSON null entries
/// (how a non-finite number is written) become NaN, so the stepper rejects them with a status.
Twist twist_from_stdin() {
  const std::string text((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw Error("--twist -: <stdin> is not a JSON object");
  }
  if (!j.is_object()) throw Error("--twist -: <stdin> is not a JSON object");
  if (!j.contains("u_c")) throw Error("--twist -: the JSON object on <stdin> has no u_c field");
  const nlohmann::json& u = j["u_c"];
  if (!u.is_array() || u.size() != 6) throw Error("--twist -: u_c is not an array of 6 numbers");
  Twist t;
  for (int i = 0; i < 6; ++i) {
    if (u[i].is_null()) t(i) = std::numeric_limits<double>::quiet_NaN();
    else if (u[i].is_number()) t(i) = u[i].get<double>();
    else throw Error("--twist -: u_c[" + std::to_string(i) + "] is not a number");
  }
  return t;
}

int run(const Options& o) {
  // Parse everything before any output, so malformed input prints nothing on stdout.
  const auto qv = parse_number_list(o.q, 6, "--q");
  const double dt = parse_number(o.dt, "--dt");
  const auto mv = parse_number_list(o.mount, 6, "--mount");
  StepperParams p;
  if (!o.max_speed_deg.empty())
    p.max_joint_speed.setConstant(parse_number(o.max_speed_deg, "--max-joint-speed") * kPi / 180.0);
  if (!o.q_min.empty()) p.q_min = Eigen::Map<const JointVector>(parse_number_list(o.q_min, 6, "--q-min").data());
  if (!o.q_max.empty()) p.q_max = Eigen::Map<const JointVector>(parse_number_list(o.q_max, 6, "--q-max").data());
  if (!o.margin.empty()) p.limit_margin = parse_number(o.margin, "--limit-margin");
  if (!o.threshold.empty()) p.singular_threshold = parse_number(o.threshold, "--singular-threshold");
  if (!o.damping.empty()) p.damping_max = parse_number(o.damping, "--damping-max");
  const std::string err = p.validate();
  if (!err.empty()) throw Error("bad parameter: " + err);
  if (!(dt > 0.0)) throw Error("--dt: '" + o.dt + "' must be positive");
  Twist u_c;
  if (o.twist == "-") {
    u_c = twist_from_stdin();
  } else {
    const auto tv = parse_number_list(o.twist, 6, "--twist");
    u_c = Eigen::Map<const Twist>(tv.data());
  }
  const JointVector q = Eigen::Map<const JointVector>(qv.data());

  const Stepper stepper(Ur5e(mount_from_xyz_rotvec(mv[0], mv[1], mv[2], mv[3], mv[4], mv[5])), p);
  const StepResult r = stepper.step(q, u_c, dt);
  if (r.invalid) std::cerr << "unveil step: " << r.reason << "; the arm holds still\n";
  nlohmann::json j;
  j["q"] = vec_json(r.q);
  j["qdot"] = vec_json(r.qdot);
  j["scale"] = r.scale;
  j["status"] = to_string(r.status);
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg(
    "step",
    "One UR5e stepper step: q_dot = J^+(q) u_c for the camera body twist u_c, damped near singularities, "
    "scaled to the joint speed limit, stopped at position limits; JSON {q, qdot, scale, status} on stdout",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("--q", o->q, "joint angles Q1,...,Q6 [rad], base to wrist 3")->required();
      sub.add_option("--twist", o->twist,
                     "camera body twist VX,VY,VZ [m/s],WX,WY,WZ [rad/s] in the camera frame, or '-' for the u_c "
                     "field of the JSON object on stdin (as printed by unveil velocity)")
          ->required();
      sub.add_option("--dt", o->dt, "time step [s], e.g. 0.002 (the robot cycle)")->required();
      sub.add_option("--mount", o->mount,
                     "flange-to-camera transform X,Y,Z [m],RX,RY,RZ [rotation vector, rad]; the default is a "
                     "RealSense D435 bracket, 0,0,0,0,0,0 makes the camera the flange");
      const StepperParams d;
      std::ostringstream speed;
      speed << d.max_joint_speed(0) * 180.0 / kPi;
      sub.add_option("--max-joint-speed", o->max_speed_deg,
                     "speed limit of every joint [deg/s] (default " + speed.str() + ")");
      sub.add_option("--q-min", o->q_min,
                     "lower position limits Q1,...,Q6 [rad] (default " + list_text(d.q_min.data(), 6) + ")");
      sub.add_option("--q-max", o->q_max,
                     "upper position limits Q1,...,Q6 [rad] (default " + list_text(d.q_max.data(), 6) + ")");
      sub.add_option("--limit-margin", o->margin, "motion stops this far inside each position limit [rad] (default " +
                                                      list_text(&d.limit_margin, 1) + ")");
      sub.add_option("--singular-threshold", o->threshold,
                     "smallest singular value of J_cam below which the damping grows (default " +
                         list_text(&d.singular_threshold, 1) + ")");
      sub.add_option("--damping-max", o->damping,
                     "damping lambda at an exact singularity (default " + list_text(&d.damping_max, 1) + ")");
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
