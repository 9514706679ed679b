/// @file
/// A priori bounds on the twist of the control law, eq. (1)-(11), as implemented (with the clamps
/// r_hat_min and lever_min of ControlParams). `unveil stress` checks them on millions of random
/// and degenerate clouds; tests/test_stress.cpp shows they are attained.
///
/// Derivation (camera frame; n valid OOI points p_i, m valid obstacle points p_o,j; |.| is the
/// Euclidean norm):
///
/// 1. The barrier speed, eq. (7)-(8). A pair contributes only when r_hat < d_0, and the barrier is
///    evaluated at r = max(r_hat, r_hat_min), so r is in [r_hat_min, d_0). There, with
///    D(r) = d_0^2 - (d_0 - r)^2 = r (2 d_0 - r) (in (0, d_0^2], increasing in r),
///        |u|(r) = 2 (d_0 - r) / D(r) * ln(d_0^2 / D(r))       (|e| = d_0 - r, e / |e| a unit vector)
///    is a product of three positive factors that all decrease as r grows: (d_0 - r), 1 / D(r) and
///    ln(d_0^2 / D(r)) >= 0. So |u_ij| <= U := |u|(r_hat_min), attained at every clamped pair:
///        U = 2 (d_0 - r_hat_min) / (r_hat_min (2 d_0 - r_hat_min)) ln(d_0^2 / (r_hat_min (2 d_0 - r_hat_min))).
///    (For r_hat_min << d_0, U ~ ln(d_0 / (2 r_hat_min)) / r_hat_min.)
/// 2. The pair rotation, eq. (9) with the lever clamp: w_ij = S(-d) u_ij / max(L, lever_min), d a
///    unit vector, so |w_ij| <= |u_ij| / lever_min <= U / lever_min =: W. Attained when the pair is
///    clamped in both r_hat and L (an obstacle within d_c of the ray just in front of p_i).
/// 3. Eq. (10)-(11): v_c2 = k sum_i [S(p_i); I] w_i with w_i = sum_j w_ij. The angular part is
///        |w_c2| <= k sum_i sum_j |w_ij| <= k P W <= k n m W,
///    P the number of contributing pairs (P <= n m). It depends on the parameters and the counts only.
/// 4. The linear part is k sum_i p_i x w_i, |p_i x w_i| <= |p_i| |w_i|, so
///        |v_c2| <= k P R W <= k n m R W,      R = max_i |p_i| over the valid OOI points.
///    R is bounded a priori: is_valid_point() accepts only coordinates within +-kMaxPointCoordinate
///    (1 km, types.hpp), so R <= kMaxPointRange = sqrt(3) km and
///        |v_c2 linear| <= k n m kMaxPointRange W,
///    a bound by the parameters and counts alone. (Without the range limit there is none: for an
///    obstacle at the clamps in front of p_i, |p_i x w_ij| = |p_i| U / lever_min exactly, as u_ij is
///    orthogonal to the ray, which grows with |p_i|.) twist_bound() takes R as an argument: pass
///    kMaxPointRange for the a priori bound, or cloud_extent()'s R for the tighter one.
/// 5. v_c1, eq. (3): |v_c1 linear| = k_p max(0, |p_r|^2 - r^2) |p_r| and |v_c1 angular| = k_o theta
///    <= k_o pi (theta in [0, pi], |k| = 1). Only the linear part depends on the ROI distance |p_r|.
/// 6. u_c = v_c1 + v_c2, eq. (1): the triangle inequality on each part.
///
/// Rounding. The bounds are of the exact arithmetic; the computed twist may exceed them by rounding
/// only. `slack` is the relative allowance the checks use: the evaluation of |u| at r near r_hat_min
/// loses up to ~ eps d_0 / r_hat_min to the cancellation in d_0^2 - (d_0 - r)^2 (as the code computes
/// D), and the sums of (10)-(11) add ~ eps per term. A bound of +inf (U overflows, e.g. for a
/// denormal r_hat_min) guarantees nothing.
#pragma once
#include <cstddef>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil {

/// The largest |p| of a point is_valid_point() accepts [m]: sqrt(3) kMaxPointCoordinate.
constexpr double kMaxPointRange = 1.7320508075688775 * kMaxPointCoordinate;  // rounded up

/// U of step 1: the largest |u_ij| of eq. (7)-(8) under the r_hat_min clamp, computed with the
/// cancellation-free D = r (2 d_0 - r). +inf if it overflows; NaN for invalid params.
double pair_speed_bound(const ControlParams& params);

/// W = U / lever_min of step 2: the largest |w_ij| of eq. (9) under both clamps.
double pair_rotation_bound(const ControlParams& params);

/// Bounds on the norms of the linear and angular parts of v_c1, v_c2 and u_c.
struct TwistBound {
  double u_pair = 0.0;       ///< U, step 1
  double w_pair = 0.0;       ///< W, step 2
  double v_c2_angular = 0.0; ///< k P W (P = pairs, or n m), step 3: parameters and counts only
  double v_c2_linear = 0.0;  ///< k P R W, step 4: R = max |p_i| <= kMaxPointRange
  double v_c1_angular = 0.0; ///< k_o pi, step 5
  double v_c1_linear = 0.0;  ///< k_p max(0, |p_r|^2 - r^2 + 8 eps (|p_r|^2 + r^2)) |p_r|, step 5 (f's rounding)
  double u_c_angular = 0.0;  ///< v_c1_angular + v_c2_angular, step 6
  double u_c_linear = 0.0;   ///< v_c1_linear + v_c2_linear, step 6
  double slack = 1.0;        ///< relative rounding allowance (>= 1): check |x| <= slack * bound
};

/// The bounds for n valid OOI points, m valid obstacle points, R = max |p_i| over the valid OOI
/// points [m] (kMaxPointRange for the bound by parameters and counts alone) and the ROI distance
/// |p_r| [m]. With pairs >= 0 (the counted contributing pairs of
/// eq. (9)) the v_c2 bounds use P = pairs instead of n m (tighter; still a priori in the sense that
/// it needs no twist). n = 0 or m = 0 gives v_c2 bounds 0.
TwistBound twist_bound(const ControlParams& params, std::size_t n, std::size_t m, double max_ooi_range_m,
                       double roi_distance_m, long pairs = -1);

/// R of step 4 and the counts n, m of valid points (is_valid_point()).
struct CloudExtent {
  ///@{
  /// Valid OOI points n and valid obstacle points m.
  std::size_t n = 0, m = 0;
  ///@}
  /// R = max |p_i| over the valid OOI points [m] (0 when n = 0).
  double max_ooi_range_m = 0.0;
};
/// The CloudExtent of the two point sets.
CloudExtent cloud_extent(const Points& ooi, const Points& obstacles);

}  // namespace unveil
