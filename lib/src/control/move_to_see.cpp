#include "unveil/control/move_to_see.hpp"

#include <Eigen/Geometry>

namespace unveil {

Eigen::Vector3d move_to_see_direction(const std::array<std::size_t, 9>& counts, const Eigen::Vector3d& ex,
                                      const Eigen::Vector3d& ey, double spacing) {
  const std::size_t j0 = counts[mts_index(0, 0)];
  double gx = 0.0, gy = 0.0;
  std::size_t best = j0;
  Eigen::Vector3d best_dir = Eigen::Vector3d::Zero();
  for (int a = -1; a <= 1; ++a) {
    for (int b = -1; b <= 1; ++b) {
      if (a == 0 && b == 0) continue;
      const std::size_t jk = counts[mts_index(a, b)];
      const double dj = static_cast<double>(jk) - static_cast<double>(j0);
      gx += dj * a;  // least-squares gradient on the 3x3 grid: sum dJ a / (6 spacing)
      gy += dj * b;
      if (jk > best) {
        best = jk;
        best_dir = (spacing * (a * ex + b * ey)).normalized();
      }
    }
  }
  if (best == j0) return Eigen::Vector3d::Zero();  // local maximum of the visible count
  Eigen::Vector3d g = gx * ex + gy * ey;
  if (g.norm() < 1e-12) g = best_dir;  // symmetric differences cancel: step towards the best view
  return g.normalized();
}

}  // namespace unveil
