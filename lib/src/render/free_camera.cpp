#include "unveil/render/free_camera.hpp"

#include <cmath>

namespace unveil {

namespace {
// Coefficients A = sin t / t, B = (1 - cos t) / t^2, C = (t - sin t) / t^3 of Rodrigues' formula
// and of V, by Taylor series below t = 1e-4 (where the closed forms lose precision).
void rodrigues_coefficients(double t, double& A, double& B, double& C) {
  if (t < 1e-4) {
    const double t2 = t * t;
    A = 1.0 - t2 / 6.0;
    B = 0.5 - t2 / 24.0;
    C = 1.0 / 6.0 - t2 / 120.0;
  } else {
    const double s = std::sin(t), c = std::cos(t);
    A = s / t;
    B = (1.0 - c) / (t * t);
    C = (t - s) / (t * t * t);
  }
}
}  // namespace

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
  double A, B, C;
  rodrigues_coefficients(w.norm(), A, B, C);
  const Eigen::Matrix3d W = skew(w);
  return Eigen::Matrix3d::Identity() + A * W + B * W * W;
}

Pose se3_exp(const Twist& xi) {
  const Eigen::Vector3d v = xi.head<3>(), w = xi.tail<3>();
  double A, B, C;
  rodrigues_coefficients(w.norm(), A, B, C);
  const Eigen::Matrix3d W = skew(w);
  const Eigen::Matrix3d W2 = W * W;
  Pose T;
  T.R = Eigen::Matrix3d::Identity() + A * W + B * W2;
  T.p = (Eigen::Matrix3d::Identity() + B * W + C * W2) * v;  // V(w) v
  return T;
}

void FreeCamera::step(const Twist& v_c, double dt) {
  if (dt <= 0.0) return;
  const Pose d = se3_exp(v_c * dt);  // T_cam_cam' for the held body twist
  T_world_cam_.p += T_world_cam_.R * d.p;
  T_world_cam_.R = T_world_cam_.R * d.R;
  // Rounding drifts R off SO(3) over thousands of steps; Gram-Schmidt of the columns after
  // every step keeps it a rotation (the correction is at the level of machine precision).
  Eigen::Vector3d x = T_world_cam_.R.col(0).normalized();
  Eigen::Vector3d y = T_world_cam_.R.col(1);
  y = (y - x.dot(y) * x).normalized();
  T_world_cam_.R.col(0) = x;
  T_world_cam_.R.col(1) = y;
  T_world_cam_.R.col(2) = x.cross(y);
}

}  // namespace unveil
