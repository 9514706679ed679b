#include "unveil/control/params.hpp"

#include <cmath>
#include <sstream>

namespace unveil {

std::string field_message(const std::string& field, const std::string& value, const std::string& requirement) {
  return field + " = " + value + ": " + requirement;
}

std::string invalid_field(const std::string& field, double value, const std::string& must) {
  std::ostringstream os;
  os.precision(17);
  os << value;
  return field_message(field, os.str(), "must be " + must);
}

std::string ControlParams::validate() const {
  struct Field { const char* name; double value; };
  const Field positive[] = {{"d_c", d_c},     {"d_0", d_0},           {"k", k},
                            {"k_p", k_p},     {"k_o", k_o},           {"roi_radius", roi_radius},
                            {"r_hat_min", r_hat_min}, {"lever_min", lever_min}};
  for (const Field& f : positive) {
    if (!std::isfinite(f.value)) return invalid_field(f.name, f.value, "finite");
    if (f.value <= 0.0) return invalid_field(f.name, f.value, "positive");
  }
  if (r_hat_min >= d_0) return invalid_field("r_hat_min", r_hat_min, "smaller than d_0");
  return {};
}

ControlParams vine_control_params() {
  ControlParams c;  // the paper's gains: d_c = 1e-3 m, d_0 = 0.01 m, k = 0.05, k_p = k_o = 5, r = 0.4 m
  // Lever arm clamp of eq. (9) for the closed loop: 5 cm instead of the library's 1 mm numerical
  // guard. w_ij grows like 1/|p_hat - p_i|, so on the vine the obstacles touching the stalk (the
  // cane it hangs from, the wire across it, the berries at its foot: lever arms of 0-5 cm, about a
  // quarter of the pairs) carry ~80 % of sum |w_ij| and steer the camera whatever the leaves do;
  // no camera motion inside the ROI separates them from the stalk. Above 5 cm, eq. (9) is exact.
  c.lever_min = 0.05;
  return c;
}

}  // namespace unveil
