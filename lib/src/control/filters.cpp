#include "unveil/control/filters.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace unveil {

LowPassFilter::LowPassFilter(double pole) : pole_(pole) {
  if (!std::isfinite(pole) || pole >= 0.0)
    throw std::invalid_argument("low-pass pole = " + std::to_string(pole) + ": must be finite and negative");
}

const Twist& LowPassFilter::step(const Twist& x, double dt) {
  // Exact solution of y' = a (y - x) over dt with x constant.
  y_ = x + (y_ - x) * std::exp(pole_ * dt);
  return y_;
}

double SampleHold::age(double t) const {
  return has_ ? t - t_ : std::numeric_limits<double>::infinity();
}

}  // namespace unveil
