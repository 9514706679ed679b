// The gradient rule of the 3D Move To See baseline (Lehnert et al., IROS 2019), shared by the
// Section V benchmark (sim/paper_sim.cpp) and the vine loop (sim/vine_loop.cpp): a 3x3 array of
// virtual cameras in the camera's image plane around the current one, the visible OOI count of
// each, and the direction of its least-squares gradient. Eigen only, like the rest of control/.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstddef>

namespace unveil {

/// Index of the virtual camera at grid offset (a, b), a, b in {-1, 0, 1}, in the 9 counts.
constexpr std::size_t mts_index(int a, int b) { return static_cast<std::size_t>(3 * (a + 1) + (b + 1)); }

/// The unit direction to move the camera along, from the visible OOI counts of the virtual
/// cameras at c + spacing (a ex + b ey) (counts[mts_index(a, b)]; ex, ey: the camera's x and y
/// axes in the frame the result is wanted in). The gradient on the 3x3 grid by least squares,
/// g ~ sum_ab (J_ab - J_00) (a ex + b ey); zero at a local maximum (no neighbour sees more than
/// the centre); where the differences cancel (g = 0 with a better neighbour) the direction of the
/// best neighbour (the first in (a, b) order among equals).
Eigen::Vector3d move_to_see_direction(const std::array<std::size_t, 9>& counts, const Eigen::Vector3d& ex,
                                      const Eigen::Vector3d& ey, double spacing);

}  // namespace unveil
