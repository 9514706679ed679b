/// @file
/// Parameters of the control law, eq. (2)-(11). Defaults are the paper's experimental values
/// (Section VI): d_c = 1e-3 m, d_0 = 0.01 m, k = 0.05, k_p = k_o = 5, ROI radius 0.4 m.
#pragma once
#include <string>

namespace unveil {

/// One way to write validate(), for every parameter struct of the project:
///
///     std::string validate() const;
///
/// returns "" when the values are usable, otherwise one line naming the first bad field, built by
/// invalid_field() ("<field> = <value>: must be <must>", the value to full precision) or, for a
/// value the module prints its own way (a count, a vector, a rounded number) or a requirement not
/// phrased "must be ...", by field_message() ("<field> = <value>: <requirement>"). A struct that
/// holds another returns the inner message unchanged, or prefixed with the member's name and a dot
/// ("control.", "stepper.") where the inner field names alone would be ambiguous; an element of a
/// list takes its name as an argument instead (`validate(const std::string& name)`, giving e.g.
/// "canes[2].radius = ..."). Callers turn a non-empty message into an Error.
std::string invalid_field(const std::string& field, double value, const std::string& must);

/// "<field> = <value>: <requirement>", with `value` already formatted (see invalid_field()).
std::string field_message(const std::string& field, const std::string& value, const std::string& requirement);

/// The parameters of eq. (2)-(11) and the two clamps that keep the twist finite.
struct ControlParams {
  double d_c = 1e-3;        ///< obstacle point radius d_c [m], eq. (6): r_hat = |p_hat - p_o| - d_c
  double d_0 = 0.01;        ///< influence distance d_0 [m] of the barrier, eq. (6)-(8)
  double k = 0.05;          ///< gain k of v_c2, eq. (11)
  double k_p = 5.0;         ///< translational gain k_p of v_c1, eq. (3)
  double k_o = 5.0;         ///< orientation gain k_o of v_c1, eq. (3)
  double roi_radius = 0.4;  ///< ROI radius r [m], eq. (2): f(x) = x'x - r^2
  /// Smallest r_hat at which the barrier (6)-(8) is evaluated [m]. The paper rules out
  /// r_hat <= 0; real frames do not (an occlusion edge passes a ray closer than d_c), and there
  /// the raw formula is NaN. r_hat is clamped up to this value, so the push is large but finite.
  /// Default 1e-4 m = 1 % of the default d_0. Must satisfy 0 < r_hat_min < d_0.
  double r_hat_min = 1e-4;
  /// Smallest lever arm |p_hat - p_i| used in eq. (9) [m]. As an obstacle's projection on the ray
  /// nears p_i, (9) grows like 1/|p_hat - p_i|; below this length the lever arm is taken as
  /// lever_min (same direction), so w_ij = S(-d) u / max(|p_hat - p_i|, lever_min) with d = p_i/|p_i|.
  /// Pairs with |p_hat - p_i| >= lever_min get the paper's formula exactly. Default 1 mm.
  double lever_min = 1e-3;

  /// Empty when the parameters are usable; otherwise one line naming the field and the bad value.
  std::string validate() const;
};

/// The vine loop's control parameters: the paper's gains (ControlParams' defaults) with the clamps
/// chosen for the loop (see VineLoopConfig::loop and docs/results.md).
ControlParams vine_control_params();

}  // namespace unveil
