// The KD-tree pruning method (prune.hpp): a FLANN KD-tree (pcl::KdTreeFLANN) over the obstacles,
// each ray's segment covered by balls; the candidates in ascending obstacle order, as the oracle.
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <vector>

#include "../core/parallel_internal.hpp"
#include "prune_internal.hpp"

namespace unveil::prune_detail {

// ---------------------------------------------------------------------------------------------
// kdtree: FLANN KD-tree over the obstacles, the segment covered by balls.
UnveilResult run_kdtree(const std::vector<Ray>& rays, const Points& obs, std::size_t m, const ControlParams& params,
                        int threads) {
  std::vector<RayAcc> acc(rays.size());
  if (rays.empty() || m == 0) return finish(rays, acc, m, params);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<std::uint32_t> source;  // tree index -> obstacle index
  cloud->points.reserve(m);
  source.reserve(m);
  for (std::size_t j = 0; j < obs.size(); ++j) {
    if (!is_valid_point(obs[j])) continue;
    cloud->points.emplace_back(static_cast<float>(obs[j].x()), static_cast<float>(obs[j].y()),
                               static_cast<float>(obs[j].z()));
    source.push_back(static_cast<std::uint32_t>(j));
  }
  cloud->width = static_cast<std::uint32_t>(cloud->points.size());
  cloud->height = 1;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);  // unsorted results: faster
  tree.setInputCloud(cloud);
  const double reach = reach_distance(params), reach_sq = reach * reach;
  const long n = static_cast<long>(rays.size());
  // Per thread: the last (call, ray) that saw each tree point, so a call never mistakes another
  // call's marks for its own (the scratch is kept from call to call).
  static std::atomic<std::uint64_t> calls{0};
  const std::uint64_t call = ++calls;
  parallel_detail::parallel_chunks(n, 4, threads, [&](long i0, long i1) {
    static thread_local std::vector<std::uint64_t> stamp;
    if (stamp.size() < cloud->points.size()) stamp.resize(cloud->points.size(), 0);
    std::vector<int> idx;
    std::vector<float> dist_sq;
    std::vector<std::uint32_t> cand;
    for (long i = i0; i < i1; ++i) {
      const Ray& r = rays[static_cast<std::size_t>(i)];
      // Balls centred at (k + 1/2) h, k = 0..K-1, h = |p_i| / K <= reach, of radius
      // sqrt(reach^2 + (h/2)^2), cover every point within reach of the segment. Padded for floats.
      const std::size_t K = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(r.len / reach)));
      const double h = r.len / static_cast<double>(K);
      const double radius = std::sqrt(reach_sq + 0.25 * h * h) * (1.0 + 1e-5) + 1e-5 * (1.0 + r.len);
      cand.clear();
      const std::uint64_t tag = (call << 32) | (static_cast<std::uint64_t>(i) + 1);
      // A ray so long that its balls outnumber the obstacles (huge coordinates): test them all.
      const bool all = K > cloud->points.size();
      if (all)
        for (std::size_t t = 0; t < cloud->points.size(); ++t) cand.push_back(static_cast<std::uint32_t>(t));
      for (std::size_t k = 0; !all && k < K; ++k) {
        const Eigen::Vector3d c = ((static_cast<double>(k) + 0.5) * h) * r.d;
        const pcl::PointXYZ q(static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()));
        tree.radiusSearch(q, radius, idx, dist_sq);
        for (int t : idx) {
          if (stamp[static_cast<std::size_t>(t)] == tag) continue;
          stamp[static_cast<std::size_t>(t)] = tag;
          cand.push_back(static_cast<std::uint32_t>(t));
        }
      }
      std::sort(cand.begin(), cand.end());  // ascending obstacle index: the oracle's order
      for (std::uint32_t t : cand) {
        const Eigen::Vector3d& p_o = obs[source[t]];
        if (!near_segment(r, p_o.x(), p_o.y(), p_o.z(), reach_sq)) continue;
        add_pair(r, p_o, params, acc[static_cast<std::size_t>(i)]);
      }
    }
  });
  return finish(rays, acc, m, params);
}

}  // namespace unveil::prune_detail
