#include "unveil/control/types.hpp"

#include <limits>

namespace unveil {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d s;
  s << 0.0, -a.z(), a.y(),
       a.z(), 0.0, -a.x(),
       -a.y(), a.x(), 0.0;
  return s;
}

double safe_norm3(const Eigen::Vector3d& x) {
  if (!x.allFinite()) return std::numeric_limits<double>::infinity();
  const double n = x.norm();
  return (n > 0.0 && std::isfinite(n)) ? n : x.stableNorm();
}

}  // namespace unveil
