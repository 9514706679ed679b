// The pruning methods' names, the choice of the frustum kernel's instruction set and the entry
// points (prune.hpp). Each method has its file: prune_brute.cpp, prune_kdtree.cpp and
// prune_frustum.cpp (its vector kernels in prune_frustum*.cpp), sharing prune_internal.hpp.
#include "unveil/control/prune.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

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
    add_pair_terms(r, p_o, params, acc.w_exact, acc);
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

int resolve_threads(int threads) { return threads > 0 ? threads : std::max(1, omp_get_max_threads()); }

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
