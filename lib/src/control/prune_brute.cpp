// The brute-force pruning method (prune.hpp): every (ray, obstacle) pair, with a cheap exact
// pre-test before pair_terms(); bit-identical to unveil_velocity_brute().
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <vector>

#include "../core/parallel_internal.hpp"
#include "prune_internal.hpp"

namespace unveil::prune_detail {

// ---------------------------------------------------------------------------------------------
// brute: all n m pairs.
UnveilResult run_brute(const std::vector<Ray>& rays, const Points& obs, std::size_t m, const ControlParams& params,
                       int threads) {
  std::vector<RayAcc> acc(rays.size());
  const double reach = reach_distance(params), reach_sq = reach * reach;
  const long n = static_cast<long>(rays.size());
  // The work pool of the frustum method, not an OpenMP region: libgomp's threads spin for
  // milliseconds after a region and would take the core the next stage's helper needs.
  parallel_detail::parallel_chunks(n, 4, threads, [&](long i0, long i1) {
    for (long i = i0; i < i1; ++i) {
      const Ray& r = rays[static_cast<std::size_t>(i)];
      for (const Eigen::Vector3d& p_o : obs) {
        if (!near_segment(r, p_o.x(), p_o.y(), p_o.z(), reach_sq)) continue;
        add_pair(r, p_o, params, acc[static_cast<std::size_t>(i)]);  // pair_terms rejects invalid p_o itself
      }
    }
  });
  return finish(rays, acc, m, params);
}

}  // namespace unveil::prune_detail
