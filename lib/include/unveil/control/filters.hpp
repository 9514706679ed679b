/// @file
/// The two signal conditioners of the paper: a first-order low-pass filter on u_c (pole -10 in
/// the simulations of Section V, -2.5 on the robot of Section VI) and a sample-and-hold for v_c2,
/// which arrives at the camera rate while the robot runs at 2 ms.
#pragma once
#include "unveil/control/types.hpp"

namespace unveil {

/// y' = a (y - x) with the pole a < 0, i.e. the transfer function -a / (s - a) with unit DC gain.
/// Discretized exactly for an input held over each step: y <- x + (y - x) exp(a dt).
class LowPassFilter {
 public:
  /// Throws std::invalid_argument unless pole is finite and negative.
  explicit LowPassFilter(double pole);
  /// Advances by dt >= 0 with the input x held over the step; returns the new output.
  const Twist& step(const Twist& x, double dt);
  /// Sets the output (the filter's state) to y.
  void reset(const Twist& y = Twist::Zero()) { y_ = y; }
  /// The current output y.
  const Twist& output() const { return y_; }
  /// The pole a [1/s].
  double pole() const { return pole_; }

 private:
  double pole_;
  Twist y_ = Twist::Zero();
};

/// Holds the last sample of a signal and the time it was taken.
class SampleHold {
 public:
  /// Holds `value`, sampled at time t.
  void set(const Twist& value, double t) { value_ = value; t_ = t; has_ = true; }
  /// The held value (zero before the first sample).
  const Twist& value() const { return value_; }
  /// Whether a sample has been set since construction or clear().
  bool has_sample() const { return has_; }
  /// Age of the held sample at time t (+inf before the first sample).
  double age(double t) const;
  /// Drops the held sample (value() is zero again).
  void clear() { value_.setZero(); has_ = false; }

 private:
  Twist value_ = Twist::Zero();
  double t_ = 0.0;
  bool has_ = false;
};

}  // namespace unveil
