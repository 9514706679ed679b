#include <catch2/catch.hpp>
#include <cmath>

#include "unveil/control/roi.hpp"

TEST_CASE("v_c1 placeholder") {
  unveil::ControlParams p;
  CHECK(unveil::roi_velocity(Eigen::Vector3d(0, 0, 1), p)(2) == Approx(5 * (1 - 0.16)));
}
