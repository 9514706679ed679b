/// @file
/// Active perception v_c2, eq. (10)-(11), and the total control law u_c = v_c1 + v_c2, eq. (1).
#pragma once
#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil {

/// v_c2 and what went into it.
struct UnveilResult {
  /// v_c2 of eq. (11), camera body twist [v; w].
  Twist v_c2 = Twist::Zero();
  std::size_t n = 0;        ///< valid OOI points used
  std::size_t m = 0;        ///< valid obstacle points used
  std::size_t pairs = 0;    ///< (i, j) pairs with a non-zero w_ij of eq. (9)
  std::size_t r_hat_clamped = 0;  ///< contributing pairs evaluated at r_hat_min
  std::size_t lever_clamped = 0;  ///< contributing pairs evaluated at lever_min
};

/// v_c2 = k sum_i [S(p_i); I] w_i, with w_i = sum_j w_ij, eq. (10)-(11), over every (i, j) pair:
/// the brute-force O(n m) evaluation, kept as the oracle for the pruned paths. Invalid points
/// (NaN, infinite, exactly 0) are skipped. v_c2 = 0 when no OOI point is valid (n = 0).
UnveilResult unveil_velocity_brute(const Points& ooi, const Points& obstacles, const ControlParams& params);

/// Adds the term k [S(p_i); I] w_i of eq. (11) to v_c2.
void accumulate_point_term(const Eigen::Vector3d& p_i, const Eigen::Vector3d& w_i, double k, Twist& v_c2);

/// The whole twist of eq. (1).
struct ControlOutput {
  /// v_c1 of eq. (3).
  Twist v_c1 = Twist::Zero();
  /// v_c2 of eq. (11).
  Twist v_c2 = Twist::Zero();
  Twist u_c = Twist::Zero();  ///< v_c1 + v_c2, eq. (1)
  ///@{
  /// The counts of UnveilResult: valid OOI points, valid obstacle points, contributing pairs.
  std::size_t n = 0, m = 0, pairs = 0;
  ///@}
};

/// u_c = v_c1 + v_c2, eq. (1): v_c1 of eq. (3) for the ROI centre p_r (camera frame) plus an
/// already computed v_c2, whose counts are copied. Every path to u_c (brute, pruned) ends here.
ControlOutput combine_control(const Eigen::Vector3d& p_r, const UnveilResult& v2, const ControlParams& params);

/// u_c = v_c1 + v_c2, eq. (1), for the ROI centre p_r and the classified points, all in the
/// camera frame, with the brute-force v_c2.
ControlOutput control_law(const Eigen::Vector3d& p_r, const Points& ooi, const Points& obstacles,
                          const ControlParams& params);

}  // namespace unveil
