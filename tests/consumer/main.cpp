// Uses the installed library: v_c1 for a ROI centre straight ahead and outside the ROI must be a
// pure forward translation (eq. 3), which this program checks and prints.
#include <cstdio>

#include "unveil/control/roi.hpp"

int main() {
  unveil::ControlParams params;
  const unveil::Twist v = unveil::roi_velocity(Eigen::Vector3d(0.0, 0.0, 1.0), params);
  const double expected = params.k_p * (1.0 - params.roi_radius * params.roi_radius);
  std::printf("v_z = %.6f, expected %.6f\n", v(2), expected);
  return (v(2) - expected) * (v(2) - expected) < 1e-20 && v.tail<3>().isZero() ? 0 : 1;
}
