#include <catch2/catch.hpp>
#include <cmath>

#include "unveil/control/filters.hpp"

using unveil::Twist;

TEST_CASE("the low-pass filter follows the closed-form step response", "[control][filter]") {
  for (double pole : {-10.0, -2.5}) {
    unveil::LowPassFilter f(pole);
    Twist x;
    x << 1, -2, 3, 0.1, 0.2, -0.3;
    double t = 0;
    for (int i = 0; i < 500; ++i) {
      const double dt = (i % 3 + 1) * 1e-3;  // uneven steps: exact discretization does not care
      f.step(x, dt);
      t += dt;
    }
    const Twist expected = x * (1 - std::exp(pole * t));
    CHECK((f.output() - expected).norm() < 1e-12);
  }
}

TEST_CASE("the low-pass filter rejects a pole that is not negative", "[control][filter]") {
  CHECK_THROWS_AS(unveil::LowPassFilter(0.0), std::invalid_argument);
  CHECK_THROWS_AS(unveil::LowPassFilter(2.0), std::invalid_argument);
  CHECK_THROWS_AS(unveil::LowPassFilter(NAN), std::invalid_argument);
}

TEST_CASE("sample-and-hold keeps the last sample and its age", "[control][filter]") {
  unveil::SampleHold h;
  CHECK_FALSE(h.has_sample());
  CHECK(h.value().isZero(0));
  CHECK(std::isinf(h.age(1.0)));
  Twist a = Twist::Constant(2.0);
  h.set(a, 0.5);
  CHECK(h.value() == a);
  CHECK(h.age(0.567) == Approx(0.067));
  h.clear();
  CHECK(h.value().isZero(0));
}
