// An independent implementation of eq. (1)-(11), written straight from the paper in its matrix
// form (projection matrix p p'/(p'p), acos, S(.) matrices), with the clamps exactly as documented
// in ControlParams. The library computes the same quantities another way (unit ray direction,
// atan2, cross products); the tests compare the two.
#pragma once
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace oracle {

inline Eigen::Matrix3d S(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0, -a(2), a(1), a(2), 0, -a(0), -a(1), a(0), 0;
  return m;
}

inline unveil::Twist v_c1(const Eigen::Vector3d& p_r, const unveil::ControlParams& c) {
  const Eigen::Vector3d z(0, 0, 1);
  const double f = p_r.dot(p_r) - c.roi_radius * c.roi_radius;                 // eq. (2)
  const double theta = std::acos(std::clamp(z.dot(p_r) / p_r.norm(), -1.0, 1.0));  // eq. (4)
  const Eigen::Vector3d k = S(z) * p_r / (S(z) * p_r).norm();                  // eq. (4)
  unveil::Twist v;
  v << c.k_p * std::max(0.0, f) * p_r, c.k_o * theta * k;                      // eq. (3)
  return v;
}

inline bool valid(const Eigen::Vector3d& p) { return p.allFinite() && p.squaredNorm() > 0; }

struct Sum { unveil::Twist v = unveil::Twist::Zero(); std::size_t n = 0, m = 0, pairs = 0; };

inline Sum v_c2(const unveil::Points& ooi, const unveil::Points& obs, const unveil::ControlParams& c) {
  Sum out;
  const double d0 = c.d_0;
  for (const auto& po : obs) out.m += valid(po);
  for (const auto& pi : ooi) {
    if (!valid(pi)) continue;
    ++out.n;
    Eigen::Vector3d w_i = Eigen::Vector3d::Zero();
    for (const auto& po : obs) {
      if (!valid(po)) continue;
      const double s = pi.transpose() / pi.norm() * po;
      if (!(s > 0 && s < pi.norm())) continue;                                 // eq. (9) condition
      const Eigen::Vector3d p_hat = (pi * pi.transpose()) / pi.dot(pi) * po;  // eq. (5)
      double r = (p_hat - po).norm() - c.d_c;                                  // r_hat
      if (r >= d0) continue;                                                   // eq. (7): u = 0
      r = std::max(r, c.r_hat_min);
      Eigen::Vector3d dir = (p_hat - po).normalized();
      const double den = d0 * d0 - (d0 - r) * (d0 - r);
      const Eigen::Vector3d e = (d0 - r) * dir;                                // eq. (8)
      const Eigen::Vector3d u = 2.0 / den * std::log(d0 * d0 / den) * e;       // eq. (7)
      Eigen::Vector3d lever = p_hat - pi;
      if (lever.norm() < c.lever_min) lever *= c.lever_min / lever.norm();
      w_i += S(lever) * u / lever.squaredNorm();                               // eq. (9)
      ++out.pairs;
    }
    Eigen::Matrix<double, 6, 3> G;
    G << S(pi), Eigen::Matrix3d::Identity();
    out.v += c.k * G * w_i;                                                    // eq. (10)-(11)
  }
  return out;
}

}  // namespace oracle
