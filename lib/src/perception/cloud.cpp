#include "unveil/perception/cloud.hpp"

#include <cmath>

namespace unveil {

bool is_valid(const Point& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) &&
         !(p.x == 0.0f && p.y == 0.0f && p.z == 0.0f);
}

LabeledPoints split_by_label(const Cloud& cloud) {
  LabeledPoints out;
  for (const Point& p : cloud.points) {
    if (!is_valid(p)) continue;
    (p.label == kOoiLabel ? out.ooi : out.obstacles).emplace_back(p.x, p.y, p.z);
  }
  return out;
}

}  // namespace unveil
