// Internals of the ray-pruning methods (prune.hpp), shared by their source files:
//   prune.cpp                 names, the instruction-set selection, brute, kdtree, the entry points
//   prune_frustum.cpp         the frustum method (bins, queries) and its portable vector kernels
//   prune_frustum_avx2.cpp    the frustum kernels for AVX2 + FMA (x86-64-v3)
//   prune_frustum_avx512.cpp  the frustum kernels for AVX-512 (x86-64-v4)
// The x86 kernels are compiled with GCC target attributes, function by function (not with per-file
// -m flags, which would also compile the inline library code those files instantiate, e.g.
// std::vector, for that CPU, and the linker may keep that copy for the whole library), and picked at
// run time by simd_path().
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "unveil/control/barrier.hpp"
#include "unveil/control/types.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/control/prune.hpp"

// The frustum kernel's vector loops call log() through glibc's vector math library libmvec
// (declared SIMD here, as glibc's own headers do under -ffast-math; accurate to a few ulp): GCC
// then calls the variant of the instruction set the loop is compiled for (SSE2, AVX2, AVX-512).
#if defined(UNVEIL_HAVE_LIBMVEC) && defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
extern "C" double log(double) noexcept __attribute__((simd("notinbranch")));
#endif

// The AVX2 and AVX-512 kernels: x86-64 with GCC (target attributes, __builtin_cpu_supports).
// Elsewhere (aarch64, other compilers) only the portable kernels are built.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define UNVEIL_X86_KERNELS 1
#define UNVEIL_TARGET_AVX2 __attribute__((target("arch=x86-64-v3")))
#define UNVEIL_TARGET_AVX512 __attribute__((target("arch=x86-64-v4")))
#endif

namespace unveil::prune_detail {

/// One OOI point p_i and its ray camera -> p_i.
struct Ray {
  Eigen::Vector3d p;
  Eigen::Vector3d d;  ///< p / |p|
  double len = 0.0;   ///< |p_i|
};

/// The sum w_i of eq. (10) for one ray, and its pair counts.
struct RayAcc {
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  std::size_t pairs = 0, r_hat_clamped = 0, lever_clamped = 0;
};

/// Conservative reach of an obstacle: a pair can contribute only when the obstacle's distance to
/// the ray is below d_c + d_0 (r_hat < d_0). Padded by 1e-9 relative so that no rounding in the
/// pre-tests can drop a pair that pair_terms() would accept.
inline double reach_distance(const ControlParams& params) { return (params.d_c + params.d_0) * (1.0 + 1e-9) + 1e-12; }

/// The frustum method's pair kernel. Which pairs contribute is decided with exactly pair_terms()'s
/// arithmetic (the same Eigen expressions on the same values: s = d'p_o, the projection
/// s1 = p_i'p_o / |p_i| and p_hat = (s1 / |p_i|) p_i of eq. (5), r_hat = |p_hat - p_o| - d_c),
/// so the pair count is the brute-force one exactly. The contribution is then summed factored:
/// w_ij = S(-d) u_ij / L_ij with u_ij = speed(r_hat) (p_hat - p_o) / |p_hat - p_o|, eq. (7)-(9),
/// so w_i = S(-d) sum_j c_ij (p_hat - p_o), c_ij = speed / (|p_hat - p_o| L_ij), and the cross
/// product is taken once per ray. Equal to the oracle up to rounding (~1e-16 relative per term).
/// The rare obstacle exactly on the ray goes through pair_terms() itself.
struct FactoredAcc {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();      ///< sum_j c_ij (p_hat - p_o)
  Eigen::Vector3d w_exact = Eigen::Vector3d::Zero();  ///< pairs evaluated by pair_terms()
  std::size_t pairs = 0, r_hat_clamped = 0, lever_clamped = 0;
};

/// Constants of the fast path of the kernel.
struct KernelConsts {
  double reach, reach_sq;  ///< d_c + d_0 and its square, padded: the distance pre-test
  double band;             ///< |approximate - exact| distance bound; decisions this close are redone exactly
  double d_c, d_0, r_hat_min, lever_min, two_log_d0;
  /// The same redo bands on the squared distance, twice as wide (the pre-tests have no sqrt):
  /// squared distances in [lo, hi] of d_c + d_0 or d_c + r_hat_min, or below on_ray_sq.
  double lo_d0, hi_d0, lo_min, hi_min, on_ray_sq;
  explicit KernelConsts(const ControlParams& p) {
    reach = reach_distance(p);
    reach_sq = reach * reach;
    band = 1e-9 * (p.d_c + p.d_0) + 1e-12;
    d_c = p.d_c; d_0 = p.d_0; r_hat_min = p.r_hat_min; lever_min = p.lever_min;
    two_log_d0 = 2.0 * std::log(p.d_0);
    auto sq_lo = [&](double t) { return t > 2.0 * band ? (t - 2.0 * band) * (t - 2.0 * band) : 0.0; };
    auto sq_hi = [&](double t) { return (t + 2.0 * band) * (t + 2.0 * band); };
    lo_d0 = sq_lo(p.d_c + p.d_0); hi_d0 = sq_hi(p.d_c + p.d_0);
    lo_min = sq_lo(p.d_c + p.r_hat_min); hi_min = sq_hi(p.d_c + p.r_hat_min);
    on_ray_sq = 4.0 * band * band;
  }
};

/// pair_terms()' arithmetic step by step for p_o, s = d'p_o already inside (0, |p_i|).
void add_pair_exact(const Ray& r, const Eigen::Vector3d& p_o, double s, const ControlParams& params, FactoredAcc& acc);

/// The fast path: s decides eq. (9)'s condition exactly (pair_terms' own expression d.dot(p_o));
/// the distance to the ray comes from the perpendicular p_o - s d, which differs from
/// pair_terms' |p_hat - p_o| by rounding only (~1e-16 relative). Whenever that distance is within
/// `band` of a threshold (d_c + d_0, or d_c + r_hat_min for the clamp count) the pair is redone
/// with pair_terms' exact arithmetic (add_pair_exact), so the decisions equal the oracle's.
inline void add_pair_fast(const Ray& r, double ox, double oy, double oz, const ControlParams& params,
                          const KernelConsts& kc, FactoredAcc& acc) {
  const Eigen::Vector3d p_o(ox, oy, oz);
  const double s = r.d.dot(p_o);                 // pair_terms: s = d.dot(p_o), eq. (9) condition
  if (!(s > 0.0 && s < r.len)) return;           // w_ij = 0 outside (0, |p_i|), eq. (9)
  const Eigen::Vector3d perp = s * r.d - p_o;    // p_hat - p_o, eq. (5) (s in (0, |p_i|))
  const double dist_sq = perp.squaredNorm();     // squared distance to the ray
  if (dist_sq >= kc.reach_sq) return;
  const double dist = std::sqrt(dist_sq);        // distance to the ray
  const double r_hat = dist - kc.d_c;            // eq. (6)
  if (std::abs(r_hat - kc.d_0) <= kc.band || std::abs(r_hat - kc.r_hat_min) <= kc.band || !(dist > kc.band)) {
    add_pair_exact(r, p_o, s, params, acc);
    return;
  }
  if (r_hat >= kc.d_0) return;                   // outside the influence, eq. (7)
  const double rc = std::max(r_hat, kc.r_hat_min);
  const double lever = r.len - s;                // lever arm |p_hat - p_i|, eq. (9)
  ++acc.pairs;
  acc.r_hat_clamped += r_hat < kc.r_hat_min ? 1 : 0;
  acc.lever_clamped += lever < kc.lever_min ? 1 : 0;
  // eq. (7)-(8): |u| = 2 (d_0 - r) / den ln(d_0^2 / den), den = d_0^2 - (d_0 - r)^2
  const double a = kc.d_0 - rc;
  const double den = rc * (kc.d_0 + a);          // d_0^2 - (d_0 - r)^2 = r (2 d_0 - r), no cancellation
  const double c = 2.0 * a * (kc.two_log_d0 - std::log(den)) / (den * dist * std::max(lever, kc.lever_min));
  acc.sum += c * perp;
}

/// Lanes of a chunk: the widest vector (AVX-512 doubles). Runs are padded to whole chunks.
constexpr long kChunk = 8;

/// A run [b, e) of binned obstacles (one grid row of a ray's window).
using Run = std::pair<std::uint32_t, std::uint32_t>;

/// Per-thread scratch of the frustum kernel: the candidates of one ray (the obstacles of the grid
/// rows its window meets), structure of arrays, evaluated together (vectorised sqrt, log and
/// division).
struct Batch {
  std::vector<double> s, px, py, pz, dsq;
  std::vector<double> kp;           ///< 1: a decision to redo with pair_terms' arithmetic (portable)
  std::vector<std::uint32_t> src;   ///< per stored chunk: the binned obstacle of its first lane (portable)
  std::vector<std::uint32_t> redo;  ///< the binned obstacles whose decision is redone exactly
  std::vector<Run> runs;            ///< the ray's runs, one per grid row its window meets
  std::size_t cap = 0;
  void ensure(std::size_t n) {
    if (n <= cap) return;
    cap = std::max<std::size_t>(n, 2 * cap + 256);
    for (auto* v : {&s, &px, &py, &pz, &dsq, &kp}) v->resize(cap + kChunk);  // + a compressed store's spill
    src.resize(cap / kChunk + 1);
  }
};

/// The compacting pre-test of the x86 kernels (eq. (9)'s candidates, prune_frustum.cpp's
/// pretest() decisions lane by lane) over all the ray's runs of binned obstacles sx, sy, sz: the
/// lanes weights() evaluates (candidates not flagged) are stored in consecutive lanes of S, PX,
/// PY, PZ, DQ, the flagged obstacles appended to `redo` (binned index). Returns the number of lanes
/// written. Every store writes a whole vector: the outputs need kChunk lanes of room past the last.
using PretestCompact = long (*)(const double* sx, const double* sy, const double* sz, const Run* runs,
                                std::size_t n_runs, double dx, double dy, double dz, double len,
                                const KernelConsts& kc, double* S, double* PX, double* PY, double* PZ, double* DQ,
                                std::vector<std::uint32_t>& redo);

/// Eq. (6)-(9) over n compacted lanes, summed factored: out_sum = sum c_ij (p_hat - p_o), out_counts
/// = pairs, r_hat clamps, lever clamps. DQ = +inf lanes contribute exactly 0.
using WeightsFn = void (*)(const double* S, const double* PX, const double* PY, const double* PZ, const double* DQ,
                           long n, double len, const KernelConsts& kc, double* out_sum, long* out_counts);

/// The frustum cull: flag[j] = 1 for the valid obstacles (xyz, n points) within the rays' depth
/// range (z_lo, z_hi) whose same-depth lateral offset from some line of the rays' image bounding box
/// [amin, amax] x [bmin, bmax] is within `lateral`; returns the number of valid points.
using CullFn = long (*)(const double* xyz, long n, double amin, double amax, double bmin, double bmax,
                        double lateral, double z_lo, double z_hi, std::int64_t* flag);

/// The number of points is_valid_point() accepts among n packed xyz triples.
using CountValidFn = long (*)(const double* xyz, long n);

/// The kernels of one instruction set.
struct Kernels {
  SimdPath path;
  PretestCompact pretest;  ///< nullptr: the portable, chunk-granular pretest() of prune_frustum.cpp
  WeightsFn weights;
  CullFn cull;
  CountValidFn count_valid;
};
/// The kernels of simd_path() (throws Error as it does).
const Kernels& active_kernels();

extern const Kernels kBaselineKernels;  // prune_frustum.cpp
#ifdef UNVEIL_X86_KERNELS
extern const Kernels kAvx2Kernels;      // prune_frustum_avx2.cpp
extern const Kernels kAvx512Kernels;    // prune_frustum_avx512.cpp
#endif

// The vector loops shared by every instruction set, inlined into each backend's target-attributed
// function, where GCC vectorises them for that instruction set (and calls that libmvec log).

/// Phase B of the kernel: eq. (6)-(9), summed factored. The distance is sqrt(DQ) and r_hat of
/// eq. (6) is clamped to [r_hat_min, d_0]: at DQ = +inf (not a candidate, or redone exactly)
/// r = d_0, a = 0 and c = 0 / inf = 0 exactly.
__attribute__((always_inline)) inline void weights_loop(const double* __restrict S, const double* __restrict PX,
                                                        const double* __restrict PY, const double* __restrict PZ,
                                                        const double* __restrict DQ, long n, double len,
                                                        const KernelConsts& kc, double* out_sum, long* out_counts) {
  const double d_c = kc.d_c, d_0 = kc.d_0, r_hat_min = kc.r_hat_min, lever_min = kc.lever_min,
               two_log_d0 = kc.two_log_d0;
  double sx = 0.0, sy = 0.0, sz = 0.0;
  long pairs = 0, r_cl = 0, l_cl = 0;
#pragma omp simd reduction(+ : sx, sy, sz, pairs, r_cl, l_cl)
  for (long j = 0; j < n; ++j) {
    const double dist = std::sqrt(DQ[j]);                     // distance to the ray
    const double rh = dist - d_c;                             // eq. (6)
    const double r = std::min(std::max(rh, r_hat_min), d_0);
    const double a = d_0 - r;
    const double den = r * (d_0 + a);                         // d_0^2 - (d_0 - r)^2 = r (2 d_0 - r), eq. (7)
    const double lever = len - S[j];                          // |p_hat - p_i|, eq. (9)
    // |u| / (|p_hat - p_o| max(lever, lever_min)), |u| = 2 (d_0 - r) / den ln(d_0^2 / den), eq. (7)-(8)
    const double c = 2.0 * a * (two_log_d0 - std::log(den)) / (den * dist * std::max(lever, lever_min));
    sx += c * PX[j];
    sy += c * PY[j];
    sz += c * PZ[j];
    const long inside = rh < d_0;
    pairs += inside;
    r_cl += inside & static_cast<long>(rh < r_hat_min);
    l_cl += inside & static_cast<long>(lever < lever_min);
  }
  out_sum[0] = sx; out_sum[1] = sy; out_sum[2] = sz;
  out_counts[0] = pairs; out_counts[1] = r_cl; out_counts[2] = l_cl;
}

/// The frustum cull (see CullFn). x - a z is linear in a, so its range over [amin, amax] is
/// spanned by the two ends (valid for any sign of z). 64-bit flags: with bytes the loop would run
/// 64 points per iteration and spill registers.
__attribute__((always_inline)) inline long cull_loop(const double* __restrict xyz, long n, double amin, double amax,
                                                     double bmin, double bmax, double lateral, double z_lo,
                                                     double z_hi, std::int64_t* __restrict flag) {
  long valid = 0;
#pragma omp simd reduction(+ : valid)
  for (long j = 0; j < n; ++j) {
    const double x = xyz[3 * j], y = xyz[3 * j + 1], z = xyz[3 * j + 2];
    const double x1 = x - amin * z, x2 = x - amax * z, y1 = y - bmin * z, y2 = y - bmax * z;
    const bool depth = (z > z_lo) & (z < z_hi);  // also false for NaN
    const bool lat = (std::min(x1, x2) <= lateral) & (std::max(x1, x2) >= -lateral) & (std::min(y1, y2) <= lateral) &
                     (std::max(y1, y2) >= -lateral);
    const bool ok = is_valid_xyz(x, y, z);
    flag[j] = depth & lat & ok;
    valid += ok;
  }
  return valid;
}

/// See CountValidFn.
__attribute__((always_inline)) inline long count_valid_loop(const double* __restrict xyz, long n) {
  long valid = 0;
#pragma omp simd reduction(+ : valid)
  for (long j = 0; j < n; ++j) valid += is_valid_xyz(xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]);
  return valid;
}

/// Defines weights_<sfx>, cull_<sfx> and count_valid_<sfx>, the shared loops above compiled with
/// the function attributes `attr` (a target, or nothing for the baseline), for a Kernels table.
#define UNVEIL_SHARED_KERNELS(sfx, attr)                                                                            \
  attr void weights_##sfx(const double* S, const double* PX, const double* PY, const double* PZ, const double* DQ, \
                          long n, double len, const KernelConsts& kc, double* out_sum, long* out_counts) {        \
    weights_loop(S, PX, PY, PZ, DQ, n, len, kc, out_sum, out_counts);                                              \
  }                                                                                                                \
  attr long cull_##sfx(const double* xyz, long n, double amin, double amax, double bmin, double bmax,              \
                       double lateral, double z_lo, double z_hi, std::int64_t* flag) {                             \
    return cull_loop(xyz, n, amin, amax, bmin, bmax, lateral, z_lo, z_hi, flag);                                   \
  }                                                                                                                \
  attr long count_valid_##sfx(const double* xyz, long n) { return count_valid_loop(xyz, n); }

/// The number of valid points of pts (the active kernels' count).
std::size_t count_valid(const Points& pts, const Kernels& k);

/// The frustum method (prune_frustum.cpp) on the valid rays.
UnveilResult run_frustum(const std::vector<Ray>& rays, const Points& obs, const ControlParams& params, int threads);

/// Eq. (11) over the rays in input order, and the totals.
UnveilResult finish(const std::vector<Ray>& rays, const std::vector<RayAcc>& acc, std::size_t m,
                    const ControlParams& params);

/// Cheap pre-test, exact superset of pair_terms()'s `contributes`: projection s = d'p_o within
/// (-eps, |p_i| + eps) and squared distance to the line below reach^2.
inline bool near_segment(const Ray& r, double ox, double oy, double oz, double reach_sq) {
  const double s = r.d.x() * ox + r.d.y() * oy + r.d.z() * oz;
  const double eps = 1e-9 * (1.0 + r.len);
  if (s <= -eps || s >= r.len + eps) return false;
  const double ex = ox - s * r.d.x(), ey = oy - s * r.d.y(), ez = oz - s * r.d.z();
  return ex * ex + ey * ey + ez * ez < reach_sq;  // squared distance
}

/// Eq. (5)-(9) for one candidate by pair_terms() itself: when the pair contributes, its w_ij is
/// added to `w` and the pair to the counts of `acc` (a RayAcc or a FactoredAcc).
template <typename Acc>
inline void add_pair_terms(const Ray& r, const Eigen::Vector3d& p_o, const ControlParams& params, Eigen::Vector3d& w,
                           Acc& acc) {
  const PairTerms t = pair_terms(r.p, p_o, params);
  if (!t.contributes) return;
  w += t.w;
  ++acc.pairs;
  acc.r_hat_clamped += t.r_hat_clamped ? 1 : 0;
  acc.lever_clamped += t.lever_clamped ? 1 : 0;
}

/// One candidate added to w_i of eq. (10) when it contributes. Used by brute and kdtree, which are
/// bit-identical to unveil_velocity_brute().
inline void add_pair(const Ray& r, const Eigen::Vector3d& p_o, const ControlParams& params, RayAcc& acc) {
  add_pair_terms(r, p_o, params, acc.w, acc);
}

/// The brute-force method (prune_brute.cpp) on the valid rays: every pair, the rays shared by the
/// work pool; m is the number of valid obstacles.
UnveilResult run_brute(const std::vector<Ray>& rays, const Points& obs, std::size_t m, const ControlParams& params,
                       int threads);

/// The KD-tree method (prune_kdtree.cpp) on the valid rays.
UnveilResult run_kdtree(const std::vector<Ray>& rays, const Points& obs, std::size_t m, const ControlParams& params,
                        int threads);

}  // namespace unveil::prune_detail
