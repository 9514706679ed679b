#include "unveil/control/unveil.hpp"

#include "unveil/control/barrier.hpp"
#include "unveil/control/roi.hpp"

namespace unveil {

void accumulate_point_term(const Eigen::Vector3d& p_i, const Eigen::Vector3d& w_i, double k, Twist& v_c2) {
  v_c2.head<3>() += k * p_i.cross(w_i);  // S(p_i) w_i, eq. (11)
  v_c2.tail<3>() += k * w_i;             // I w_i, eq. (11)
}

UnveilResult unveil_velocity_brute(const Points& ooi, const Points& obstacles, const ControlParams& params) {
  UnveilResult res;
  for (const auto& p_o : obstacles) res.m += is_valid_point(p_o) ? 1 : 0;
  for (const auto& p_i : ooi) {
    if (!is_valid_point(p_i)) continue;
    ++res.n;
    Eigen::Vector3d w_i = Eigen::Vector3d::Zero();  // eq. (10)
    for (const auto& p_o : obstacles) {
      const PairTerms t = pair_terms(p_i, p_o, params);
      if (!t.contributes) continue;
      w_i += t.w;
      ++res.pairs;
      res.r_hat_clamped += t.r_hat_clamped ? 1 : 0;
      res.lever_clamped += t.lever_clamped ? 1 : 0;
    }
    accumulate_point_term(p_i, w_i, params.k, res.v_c2);
  }
  return res;
}

ControlOutput combine_control(const Eigen::Vector3d& p_r, const UnveilResult& v2, const ControlParams& params) {
  ControlOutput out;
  out.v_c1 = roi_velocity(p_r, params);
  out.v_c2 = v2.v_c2;
  out.u_c = out.v_c1 + out.v_c2;  // eq. (1)
  out.n = v2.n;
  out.m = v2.m;
  out.pairs = v2.pairs;
  return out;
}

ControlOutput control_law(const Eigen::Vector3d& p_r, const Points& ooi, const Points& obstacles,
                          const ControlParams& params) {
  return combine_control(p_r, unveil_velocity_brute(ooi, obstacles, params), params);
}

}  // namespace unveil
