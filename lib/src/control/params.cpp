#include "unveil/control/params.hpp"

#include <cmath>
#include <sstream>

namespace unveil {

std::string invalid_field(const std::string& field, double value, const char* must) {
  std::ostringstream os;
  os.precision(17);
  os << field << " = " << value << ": must be " << must;
  return os.str();
}

namespace {
std::string bad(const char* field, double value, const char* must) { return invalid_field(field, value, must); }
}  // namespace

std::string ControlParams::validate() const {
  struct Field { const char* name; double value; };
  const Field positive[] = {{"d_c", d_c},     {"d_0", d_0},           {"k", k},
                            {"k_p", k_p},     {"k_o", k_o},           {"roi_radius", roi_radius},
                            {"r_hat_min", r_hat_min}, {"lever_min", lever_min}};
  for (const Field& f : positive) {
    if (!std::isfinite(f.value)) return bad(f.name, f.value, "finite");
    if (f.value <= 0.0) return bad(f.name, f.value, "positive");
  }
  if (r_hat_min >= d_0) return bad("r_hat_min", r_hat_min, "smaller than d_0");
  return {};
}

}  // namespace unveil
