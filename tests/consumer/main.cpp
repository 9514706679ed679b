// Uses the installed library: v_c1 for a ROI centre straight ahead and outside the ROI must be a
// pure forward translation (eq. 3), which this program checks and prints; and the installed
// unveil/version.hpp must say the version that find_package() found.
#include <cstdio>
#include <cstring>

#include "unveil/control/roi.hpp"
#include "unveil/version.hpp"

int main() {
  unveil::ControlParams params;
  const unveil::Twist v = unveil::roi_velocity(Eigen::Vector3d(0.0, 0.0, 1.0), params);
  const double expected = params.k_p * (1.0 - params.roi_radius * params.roi_radius);
  std::printf("v_z = %.6f, expected %.6f\n", v(2), expected);
  std::printf("unveil/version.hpp %s, package %s\n", UNVEIL_VERSION_STRING, UNVEIL_PACKAGE_VERSION);
  const bool twist_ok = (v(2) - expected) * (v(2) - expected) < 1e-20 && v.tail<3>().isZero();
  const bool version_ok = std::strcmp(UNVEIL_VERSION_STRING, UNVEIL_PACKAGE_VERSION) == 0;
  return twist_ok && version_ok ? 0 : 1;
}
