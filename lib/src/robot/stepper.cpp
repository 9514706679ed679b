#include "unveil/control/params.hpp"
#include "unveil/robot/stepper.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "unveil/core/error.hpp"

namespace unveil {

namespace {

StepResult held(const JointVector& q, const char* reason) {
  StepResult r;
  r.status = StepStatus::invalid;
  r.invalid = true;
  r.q = q;
  r.qdot.setZero();
  r.reason = reason;
  return r;
}

void settle_status(StepResult& r) {
  if (r.invalid) r.status = StepStatus::invalid;
  else if (r.at_limit) r.status = StepStatus::at_limit;
  else if (r.near_singularity) r.status = StepStatus::near_singularity;
  else if (r.scaled) r.status = StepStatus::scaled;
  else r.status = StepStatus::ok;
}

/// Position limits with a margin: a joint not in `skip` whose motion would cross lo/hi stops at
/// the bound (or stays put when it is already beyond it); motion back inside is free. Never
/// integrated past. Returns the joints stopped.
std::uint8_t stop_at_limits(const StepperParams& p, const JointVector& q, double dt, std::uint8_t skip, JointVector& qdot) {
  std::uint8_t stopped = 0;
  for (int i = 0; i < 6; ++i) {
    if (skip & (1u << i)) continue;
    const double lo = p.q_min(i) + p.limit_margin;
    const double hi = p.q_max(i) - p.limit_margin;
    const double next = q(i) + qdot(i) * dt;
    if (qdot(i) > 0.0 && next > hi) {
      qdot(i) = q(i) < hi ? (hi - q(i)) / dt : 0.0;
      stopped |= static_cast<std::uint8_t>(1u << i);
    } else if (qdot(i) < 0.0 && next < lo) {
      qdot(i) = q(i) > lo ? (lo - q(i)) / dt : 0.0;
      stopped |= static_cast<std::uint8_t>(1u << i);
    }
  }
  return stopped;
}
}  // namespace

std::string StepperParams::validate() const {
  for (int i = 0; i < 6; ++i) {
    const std::string j = "[" + std::to_string(i) + "]";
    if (!std::isfinite(max_joint_speed(i)) || max_joint_speed(i) <= 0.0)
      return invalid_field("max_joint_speed" + j, max_joint_speed(i), "finite and positive");
    if (!std::isfinite(q_min(i))) return invalid_field("q_min" + j, q_min(i), "finite");
    if (!std::isfinite(q_max(i))) return invalid_field("q_max" + j, q_max(i), "finite");
    if (q_max(i) - q_min(i) <= 2.0 * limit_margin)
      return invalid_field("q_max" + j, q_max(i), "larger than q_min + 2 limit_margin");
  }
  if (!std::isfinite(limit_margin) || limit_margin < 0.0) return invalid_field("limit_margin", limit_margin, "finite and >= 0");
  if (!std::isfinite(singular_threshold) || singular_threshold <= 0.0)
    return invalid_field("singular_threshold", singular_threshold, "finite and positive");
  if (!std::isfinite(damping_max) || damping_max <= 0.0) return invalid_field("damping_max", damping_max, "finite and positive");
  if (std::isnan(v_c2_timeout) || v_c2_timeout <= 0.0) return invalid_field("v_c2_timeout", v_c2_timeout, "positive");
  if (!(limit_resolve_roll_weight >= 0.0 && limit_resolve_roll_weight <= 1.0))
    return invalid_field("limit_resolve_roll_weight", limit_resolve_roll_weight, "in [0, 1]");
  if (!(limit_resolve_length > 0.0 && std::isfinite(limit_resolve_length)))
    return invalid_field("limit_resolve_length", limit_resolve_length, "finite and positive");
  return {};
}

const char* to_string(StepStatus s) {
  switch (s) {
    case StepStatus::ok: return "ok";
    case StepStatus::scaled: return "scaled";
    case StepStatus::near_singularity: return "near_singularity";
    case StepStatus::at_limit: return "at_limit";
    case StepStatus::invalid: return "invalid";
  }
  return "invalid";
}

Stepper::Stepper(Ur5e model, StepperParams params)
    : model_(std::move(model)), params_(std::move(params)), params_error_(params_.validate()) {}

bool Stepper::v_c2_is_stale(double v_c2_age) const {
  return !(v_c2_age <= params_.v_c2_timeout);  // NaN counts as stale
}

JointVector Stepper::dls_qdot(const JointVector& q, const Twist& u_c, StepResult* diag) const {
  // q_dot = J^+(q) u_c (Section III) with J = J_cam, the body Jacobian of the camera, since u_c is
  // the camera body twist. J^+ is the damped least-squares inverse
  //   J^+ = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i'
  // with the damping growing as the smallest singular value drops below the threshold eps:
  //   lambda^2 = 0 for sigma_min >= eps,  lambda_max^2 (1 - (sigma_min / eps)^2) below
  // (Nakamura-Hanafusa / Chiaverini). With lambda_max = eps, every gain is <= 1 / eps.
  const Jacobian6 J_cam = model_.jacobian_cam(q);
  const Eigen::JacobiSVD<Jacobian6> svd(J_cam, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix<double, 6, 1> sigma = svd.singularValues();
  const double sigma_min = sigma(5);
  const double eps = params_.singular_threshold;
  double lambda2 = 0.0;
  if (sigma_min < eps) {
    const double ratio = sigma_min / eps;
    lambda2 = params_.damping_max * params_.damping_max * (1.0 - ratio * ratio);
  }
  const Eigen::Matrix<double, 6, 1> ut_u = svd.matrixU().transpose() * u_c;
  Eigen::Matrix<double, 6, 1> coeff;
  for (int i = 0; i < 6; ++i) {
    const double denom = sigma(i) * sigma(i) + lambda2;
    coeff(i) = denom > 0.0 ? sigma(i) / denom * ut_u(i) : 0.0;
  }
  if (diag) {
    diag->sigma_min = sigma_min;
    diag->damping = std::sqrt(lambda2);
    diag->near_singularity = sigma_min < eps;
  }
  return svd.matrixV() * coeff;
}

StepResult Stepper::step(const JointVector& q, const Twist& u_c, double dt) const {
  if (!params_error_.empty()) return held(q, "stepper parameters are invalid");
  if (!q.allFinite()) return held(q, "joint state is not finite");
  if (!u_c.allFinite()) return held(q, "twist is not finite");
  if (!std::isfinite(dt) || dt <= 0.0) return held(q, "dt is not finite and positive");
  for (int i = 0; i < 6; ++i)
    if (q(i) < params_.q_min(i) || q(i) > params_.q_max(i)) return held(q, "joint state is outside the position limits");

  StepResult r;
  JointVector qdot = dls_qdot(q, u_c, &r);
  if (!qdot.allFinite()) return held(q, "joint velocity is not finite");

  // Uniform speed scaling: one factor for all joints keeps the direction of the camera motion.
  double scale = 1.0;
  for (int i = 0; i < 6; ++i) {
    const double speed = std::abs(qdot(i));
    if (speed > params_.max_joint_speed(i)) scale = std::min(scale, params_.max_joint_speed(i) / speed);
  }
  qdot *= scale;
  r.scale = scale;
  r.scaled = scale < 1.0;

  r.limited_joints = stop_at_limits(params_, q, dt, 0, qdot);
  if (params_.limit_resolve && r.limited_joints != 0)
    resolve_at_limits(q, scale * u_c, r.damping * r.damping, dt, qdot, r.limited_joints);
  r.at_limit = r.limited_joints != 0;
  r.qdot = qdot;
  r.q = q + qdot * dt;
  for (int i = 0; i < 6; ++i) {  // exact landing on a bound, whatever the rounding of (hi - q) / dt * dt
    if (r.limited_joints & (1u << i)) {
      const double lo = params_.q_min(i) + params_.limit_margin;
      const double hi = params_.q_max(i) - params_.limit_margin;
      if (qdot(i) > 0.0) r.q(i) = std::min(r.q(i), hi);
      if (qdot(i) < 0.0) r.q(i) = std::max(r.q(i), lo);
    }
  }
  settle_status(r);
  return r;
}

void Stepper::resolve_at_limits(const JointVector& q, const Twist& u, double lambda2, double dt, JointVector& qdot,
                                std::uint8_t& limited) const {
  // min |W (J_F qdot_F - (u - J_L qdot_L))|^2 + (lambda^2 + 1e-9) |qdot_F|^2 over the free joints F,
  // L the stopped ones, W = diag(1/l, 1/l, 1/l, 1, 1, roll weight), l = limit_resolve_length:
  // damped like the full solve.
  const Jacobian6 J = model_.jacobian_cam(q);
  Twist w = Twist::Ones();
  w(5) = params_.limit_resolve_roll_weight;
  w.head<3>().setConstant(1.0 / params_.limit_resolve_length);
  for (int pass = 0; pass < 6; ++pass) {
    int free[6], nf = 0;
    Twist rest = u;
    for (int i = 0; i < 6; ++i) {
      if (limited & (1u << i)) rest -= J.col(i) * qdot(i);
      else free[nf++] = i;
    }
    if (nf == 0) return;
    Eigen::MatrixXd JF(6, nf);
    for (int k = 0; k < nf; ++k) JF.col(k) = w.asDiagonal() * J.col(free[k]);
    const Eigen::MatrixXd A = JF.transpose() * JF + (lambda2 + 1e-9) * Eigen::MatrixXd::Identity(nf, nf);
    Eigen::VectorXd x = A.ldlt().solve(JF.transpose() * (w.asDiagonal() * rest));
    double s = 1.0;  // the free joints' speed limits, one factor for all of them
    for (int k = 0; k < nf; ++k)
      if (std::abs(x(k)) > params_.max_joint_speed(free[k])) s = std::min(s, params_.max_joint_speed(free[k]) / std::abs(x(k)));
    for (int k = 0; k < nf; ++k) qdot(free[k]) = s * x(k);
    const std::uint8_t newly = stop_at_limits(params_, q, dt, limited, qdot);
    if (newly == 0) return;
    limited |= newly;
  }
}

StepResult Stepper::step(const JointVector& q, const Twist& v_c1, const Twist& v_c2, double v_c2_age,
                         double dt) const {
  const bool stale = v_c2_is_stale(v_c2_age);
  if (stale && params_.stale_policy == StalePolicy::stop) {
    StepResult r = step(q, Twist::Zero(), dt);  // validates q and dt; zero motion
    r.v_c2_stale = true;
    if (!r.invalid) {
      if (!v_c1.allFinite()) {  // still report a non-finite v_c1
        r = held(q, "twist is not finite");
        r.v_c2_stale = true;
        return r;
      }
      r.stopped = true;
    }
    return r;
  }
  // eq. (1): u_c = v_c1 + v_c2, with a stale v_c2 replaced by 0.
  const Twist u_c = stale ? v_c1 : Twist(v_c1 + v_c2);
  StepResult r = step(q, u_c, dt);
  r.v_c2_stale = stale;
  return r;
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

}  // namespace unveil
