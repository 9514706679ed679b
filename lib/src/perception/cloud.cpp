#include "unveil/perception/cloud.hpp"

#include <cmath>

namespace unveil {

LabeledPoints split_by_label(const Cloud& cloud) {
  LabeledPoints out;
  std::size_t ooi = 0;
  for (const Point& p : cloud.points) ooi += p.label == kOoiLabel ? 1 : 0;
  out.ooi.reserve(ooi);
  out.obstacles.reserve(cloud.points.size() - ooi);
  for (const Point& p : cloud.points) {
    if (!is_valid(p)) continue;
    (p.label == kOoiLabel ? out.ooi : out.obstacles).emplace_back(p.x, p.y, p.z);
  }
  return out;
}

}  // namespace unveil
