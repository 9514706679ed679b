// Numerical stress of the control law and of the UR5e stepper, on synthetic inputs.
//
// Control law: random labeled clouds with random parameter sets, degenerate on purpose
// (coincident points, obstacles exactly on a ray and within d_c of it, obstacles just in front of
// an OOI point (lever clamp), OOI points at the origin, coordinates scaled to 1e-9 m, to near the
// 1 km limit of is_valid_point() and beyond it (1e6 m, all rejected), denormal OOI points,
// single points, empty sets, ROI centre at the camera or on the optical axis, NaN / inf points
// mixed in). Each cloud goes through eq. (1)-(11) with the brute-force v_c2 and every pruning
// method; every twist must be finite and within the bounds of unveil/control/bounds.hpp (v_c2:
// parameters, counts and max |p_i|, itself within kMaxPointRange; v_c1: also |p_r|).
//
// Stepper: joint states at and around the UR5e's wrist (s5 = 0), elbow (s3 = 0) and shoulder
// (a2 c2 + a3 c23 + d5 s234 = 0) singularities, perturbed by 1e-12..1e-3 rad, with twists of
// 1e-9..1e12 in norm (half of them along the least-singular direction): q_dot must be finite,
// within the joint speed limits, q within the position limits, and the damped least-squares
// q_dot within |u_c| / singular_threshold (the gain bound of the damping law).
//
// `unveil stress` is the command-line front end of run_stress().
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil {

/// The random generator of the stress run: the same stream on every platform for a given seed.
using StressRng = std::mt19937_64;

/// One random control-law case: parameters, ROI centre and the two point sets.
struct StressCase {
  ControlParams params;                          ///< the paper's values, or random ones (half of the cases)
  Eigen::Vector3d p_r = Eigen::Vector3d::Zero(); ///< ROI centre in the camera frame
  /// The labeled cloud (OOI and obstacle points), invalid points mixed in.
  ///@{
  Points ooi, obstacles;
  ///@}
  /// 0: metres, 1: tiny (1e-9), 2: huge (x300: 15..900 m, up to the 1 km limit), 3: log-uniform
  /// 1e-9..1e3, 4: beyond the limit (x1e6: every such point is rejected as invalid)
  int scale_kind = 0;
};

/// One random, deliberately degenerate case drawn from g.
StressCase random_stress_case(StressRng& g);

/// Worst ratios |x| / bound and the counts of the control-law stress.
struct StressLawStats {
  long evaluations = 0;  ///< control-law evaluations (brute force and each pruning method run)
  long non_finite = 0;   ///< evaluations with a non-finite twist
  long violations = 0;   ///< evaluations beyond a bound (or with wrong counts n, m)
  /// Worst ratios vs the n m bound.
  ///@{
  double v_c2_angular = 0, v_c2_linear = 0, u_c_angular = 0, u_c_linear = 0;
  ///@}
  /// Worst ratios vs the P bound.
  ///@{
  double v_c2_angular_pairs = 0, v_c2_linear_pairs = 0;
  ///@}
  long pair_mismatches = 0;    ///< pruned pair count differs from brute force
  double max_rel_diff = 0;     ///< max |v_c2 pruned - v_c2 brute| / (v_c2 n m bound)
  std::string max_diff_where;  ///< the case of max_rel_diff
  std::string first_violation; ///< the first evaluation beyond a bound, empty if none
};

/// The counts and worst ratios of the stepper stress.
struct StressStepStats {
  long steps = 0;                ///< stepper steps taken
  long non_finite = 0;           ///< steps with a non-finite q_dot or q
  long speed_violations = 0;     ///< steps over a joint speed limit
  long position_violations = 0;  ///< steps that left the position limits
  long gain_violations = 0;      ///< damped q_dot beyond |u| / singular_threshold
  long invalid = 0;              ///< steps the stepper reported invalid
  long near_singular = 0;        ///< steps the stepper reported near a singularity
  long scaled = 0;               ///< steps scaled to the speed limit
  double max_speed_ratio = 0.0;  ///< max |qdot_i| / limit_i
  double max_gain_ratio = 0.0;   ///< max |dls qdot| / (|u| / singular_threshold)
  double max_sigma_exact = 0.0;  ///< largest sigma_min at the unperturbed singular configurations
  double min_sigma = std::numeric_limits<double>::infinity();  ///< smallest sigma_min seen
  std::string first_violation;   ///< the first step beyond a limit, empty if none
};

/// What run_stress() does.
struct StressConfig {
  long clouds = 1000000;    ///< random clouds through the control law
  long steps = 200000;      ///< stepper steps at and around singularities
  std::uint64_t seed = 1;   ///< seed of the one generator both parts draw from, in this order
  long pruned_every = 1;    ///< the pruned brute and frustum methods on every N-th cloud, 0: never
  long kdtree_every = 8;    ///< the kdtree method on every N-th cloud, 0: never
};

/// The result of run_stress().
struct StressReport {
  StressLawStats law;          ///< the control-law part
  StressStepStats stepper;     ///< the stepper part
  long kdtree_skipped = 0;     ///< clouds the kdtree method skipped (kdtree_every, or > 1000 searches a ray)
  long scale_kinds[5] = {0, 0, 0, 0, 0};  ///< clouds per StressCase::scale_kind
  long single_or_none = 0;     ///< clouds with a point set of one point or none
  long empty = 0;              ///< clouds with an empty point set
  long invalid_points = 0;     ///< points that is_valid_point() rejects, over all clouds
  double law_wall_s = 0.0;     ///< wall time of the control-law part [s]
  double wall_s = 0.0;         ///< wall time of the whole run [s]
  /// No violation of any bound or limit and every twist finite.
  bool ok() const {
    return law.violations == 0 && stepper.non_finite == 0 && stepper.speed_violations == 0 &&
           stepper.position_violations == 0 && stepper.gain_violations == 0;
  }
};

/// Called with each cloud's index and case before it is evaluated.
using StressCaseHook = std::function<void(long index, const StressCase& c)>;
/// Called after each cloud with the number of clouds done and the wall time so far [s].
using StressProgress = std::function<void(long done, double elapsed_s)>;

/// The control-law stress on config.clouds random cases, then the stepper stress on config.steps
/// singular configurations, from one generator seeded with config.seed.
StressReport run_stress(const StressConfig& config, const StressCaseHook& on_case = nullptr,
                        const StressProgress& progress = nullptr);

}  // namespace unveil
