// The pruning methods' names, the choice of the frustum kernel's instruction set, the brute-force
// and KD-tree methods and the entry points (prune.hpp). The frustum method is in prune_frustum.cpp,
// its vector kernels in prune_frustum*.cpp (see prune_internal.hpp).
#include "unveil/control/prune.hpp"

#include <omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "../core/parallel_internal.hpp"
#include "prune_internal.hpp"
#include "unveil/control/barrier.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/core/error.hpp"

namespace unveil {

std::string to_string(PruneMethod m) {
  switch (m) {
    case PruneMethod::brute: return "brute";
    case PruneMethod::kdtree: return "kdtree";
    case PruneMethod::frustum: return "frustum";
  }
  return "?";
}

std::vector<PruneMethod> all_prune_methods() { return {PruneMethod::brute, PruneMethod::kdtree, PruneMethod::frustum}; }

PruneMethod parse_prune_method(const std::string& text, const std::string& what) {
  for (PruneMethod m : all_prune_methods())
    if (text == to_string(m)) return m;
  throw Error(what + ": '" + text + "' is not one of brute, kdtree, frustum");
}

std::string to_string(SimdPath p) {
  switch (p) {
    case SimdPath::baseline: return "baseline";
    case SimdPath::avx2: return "avx2";
    case SimdPath::avx512: return "avx512";
  }
  return "?";
}

std::vector<SimdPath> all_simd_paths() { return {SimdPath::baseline, SimdPath::avx2, SimdPath::avx512}; }

bool simd_supported(SimdPath p) {
#ifdef UNVEIL_X86_KERNELS
  static const bool v3 = __builtin_cpu_supports("x86-64-v3") > 0, v4 = __builtin_cpu_supports("x86-64-v4") > 0;
  switch (p) {
    case SimdPath::baseline: return true;
    case SimdPath::avx2: return v3;
    case SimdPath::avx512: return v4;
  }
  return false;
#else
  return p == SimdPath::baseline;
#endif
}

SimdPath simd_path() {
  const char* env = std::getenv("UNVEIL_SIMD");
  const std::string want = env ? env : "";
  if (want.empty() || want == "auto") {
    for (SimdPath p : {SimdPath::avx512, SimdPath::avx2})
      if (simd_supported(p)) return p;
    return SimdPath::baseline;
  }
  for (SimdPath p : all_simd_paths())
    if (want == to_string(p)) {
      if (!simd_supported(p))
        throw Error("UNVEIL_SIMD=" + want + ": this CPU (or build) lacks " +
                    (p == SimdPath::avx512 ? "AVX-512 (x86-64-v4)" : "AVX2 + FMA (x86-64-v3)"));
      return p;
    }
  throw Error("UNVEIL_SIMD='" + want + "' is not one of auto, avx512, avx2, baseline");
}

namespace prune_detail {

const Kernels& active_kernels() {
  switch (simd_path()) {
#ifdef UNVEIL_X86_KERNELS
    case SimdPath::avx512: return kAvx512Kernels;
    case SimdPath::avx2: return kAvx2Kernels;
#endif
    default: return kBaselineKernels;
  }
}

std::size_t count_valid(const Points& pts, const Kernels& k) {
  static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Vector3d is three packed doubles");
  return pts.empty() ? 0 : static_cast<std::size_t>(k.count_valid(pts.front().data(), static_cast<long>(pts.size())));
}

/// pair_terms()' arithmetic step by step (s given, already inside (0, |p_i|)).
void add_pair_exact(const Ray& r, const Eigen::Vector3d& p_o, double s, const ControlParams& params, FactoredAcc& acc) {
  const double len = r.len;
  const double s1 = r.p.dot(p_o) / len;          // nearest_ray_point: p_i' p_o / |p_i|, eq. (5)
  Eigen::Vector3d p_hat;
  if (s1 <= 0.0) p_hat.setZero();
  else if (s1 >= len) p_hat = r.p;
  else p_hat = (s1 / len) * r.p;
  const Eigen::Vector3d diff = p_hat - p_o;
  const double dist = diff.norm();               // distance |p_hat - p_o|
  const double r_hat = dist - params.d_c;        // eq. (6)
  if (r_hat >= params.d_0) return;               // outside the influence, eq. (7)
  if (!(dist > 0.0)) {                           // on the ray: pair_terms' fallback direction
    const PairTerms t = pair_terms(r.p, p_o, params);
    if (!t.contributes) return;
    acc.w_exact += t.w;
    ++acc.pairs;
    acc.r_hat_clamped += t.r_hat_clamped ? 1 : 0;
    acc.lever_clamped += t.lever_clamped ? 1 : 0;
    return;
  }
  const double rc = std::max(r_hat, params.r_hat_min);  // clamp, see ControlParams::r_hat_min
  const double lever = len - s;                          // lever arm |p_hat - p_i|, eq. (9)
  ++acc.pairs;
  acc.r_hat_clamped += r_hat < params.r_hat_min ? 1 : 0;
  acc.lever_clamped += lever < params.lever_min ? 1 : 0;
  // eq. (7)-(8): |u| = 2 (d_0 - r) / den ln(d_0^2 / den), den = d_0^2 - (d_0 - r)^2
  const double d0 = params.d_0, a = d0 - rc;
  const double den = rc * (d0 + a);              // d_0^2 - (d_0 - r)^2 = r (2 d_0 - r), no cancellation
  const double c = 2.0 * a * std::log(d0 * d0 / den) / (den * dist * std::max(lever, params.lever_min));
  acc.sum += c * diff;
}

/// Eq. (11) over the rays in input order, and the totals.
UnveilResult finish(const std::vector<Ray>& rays, const std::vector<RayAcc>& acc, std::size_t m,
                    const ControlParams& params) {
  UnveilResult res;
  res.n = rays.size();
  res.m = m;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    accumulate_point_term(rays[i].p, acc[i].w, params.k, res.v_c2);
    res.pairs += acc[i].pairs;
    res.r_hat_clamped += acc[i].r_hat_clamped;
    res.lever_clamped += acc[i].lever_clamped;
  }
  return res;
}

}  // namespace prune_detail

namespace {

using namespace prune_detail;

/// Cheap pre-test, exact superset of pair_terms()'s `contributes`: projection s = d'p_o within
/// (-eps, |p_i| + eps) and squared distance to the line below reach^2.
inline bool near_segment(const Ray& r, double ox, double oy, double oz, double reach_sq) {
  const double s = r.d.x() * ox + r.d.y() * oy + r.d.z() * oz;
  const double eps = 1e-9 * (1.0 + r.len);
  if (s <= -eps || s >= r.len + eps) return false;
  const double ex = ox - s * r.d.x(), ey = oy - s * r.d.y(), ez = oz - s * r.d.z();
  return ex * ex + ey * ey + ez * ez < reach_sq;  // squared distance
}

/// Eq. (5)-(9) for one candidate, added to w_i of eq. (10) when it contributes: pair_terms()
/// itself. Used by brute and kdtree, which are bit-identical to unveil_velocity_brute().
inline void add_pair(const Ray& r, const Eigen::Vector3d& p_o, const ControlParams& params, RayAcc& acc) {
  const PairTerms t = pair_terms(r.p, p_o, params);
  if (!t.contributes) return;
  acc.w += t.w;
  ++acc.pairs;
  acc.r_hat_clamped += t.r_hat_clamped ? 1 : 0;
  acc.lever_clamped += t.lever_clamped ? 1 : 0;
}

int resolve_threads(int threads) { return threads > 0 ? threads : std::max(1, omp_get_max_threads()); }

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
}  // namespace

UnveilResult unveil_velocity_pruned(const Points& ooi, const Points& obstacles, const ControlParams& params,
                                    PruneMethod method, int threads) {
  threads = resolve_threads(threads);
  std::vector<Ray> rays;
  rays.reserve(ooi.size());
  for (const Eigen::Vector3d& p : ooi) {
    if (!is_valid_point(p)) continue;
    Ray r;
    r.p = p;
    r.len = p.norm();
    r.d = p / r.len;
    rays.push_back(r);
  }
  switch (method) {
    case PruneMethod::brute: return run_brute(rays, obstacles, count_valid(obstacles, kBaselineKernels), params, threads);
    case PruneMethod::kdtree: return run_kdtree(rays, obstacles, count_valid(obstacles, kBaselineKernels), params, threads);
    case PruneMethod::frustum: return run_frustum(rays, obstacles, params, threads);  // counts in its cull
  }
  return {};
}

ControlOutput control_law_pruned(const Eigen::Vector3d& p_r, const Points& ooi, const Points& obstacles,
                                 const ControlParams& params, PruneMethod method, int threads) {
  return combine_control(p_r, unveil_velocity_pruned(ooi, obstacles, params, method, threads), params);
}

}  // namespace unveil
