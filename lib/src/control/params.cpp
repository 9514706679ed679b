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

}  // namespace unveil
