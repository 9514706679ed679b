#include "unveil/control/roi.hpp"

#include <cmath>

namespace unveil {

RoiTerms roi_terms(const Eigen::Vector3d& p_r, double roi_radius) {
  RoiTerms t;
  if (!p_r.allFinite()) return t;
  t.f = p_r.squaredNorm() - roi_radius * roi_radius;  // eq. (2), in the camera frame
  // eq. (4): k = S(z) p_r / |S(z) p_r|, with S(z) p_r = z x p_r = [-p_y, p_x, 0].
  const Eigen::Vector3d zxp(-p_r.y(), p_r.x(), 0.0);
  const double sin_part = std::hypot(p_r.x(), p_r.y());  // |p_r| sin(theta), no underflow
  const double cos_part = p_r.z();     // |p_r| cos(theta)
  if (sin_part == 0.0 && cos_part == 0.0) return t;  // p_r = 0: nothing to centre on
  t.theta = std::atan2(sin_part, cos_part);            // = acos(z'p_r / |p_r|), eq. (4)
  if (sin_part > 0.0) {
    t.k_axis = zxp / sin_part;
  } else if (cos_part < 0.0) {
    t.k_axis = Eigen::Vector3d::UnitX();  // theta = pi: any axis orthogonal to z; x by convention
  }  // else theta = 0 and k = 0
  return t;
}

Twist roi_velocity(const Eigen::Vector3d& p_r, const ControlParams& params) {
  Twist v = Twist::Zero();
  if (!p_r.allFinite()) return v;
  const RoiTerms t = roi_terms(p_r, params.roi_radius);
  v.head<3>() = params.k_p * std::max(0.0, t.f) * p_r;  // eq. (3), translation
  v.tail<3>() = params.k_o * t.theta * t.k_axis;        // eq. (3), rotation
  return v;
}

}  // namespace unveil
