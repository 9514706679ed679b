#include "unveil/perception/prune.hpp"

#include <omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "unveil/control/barrier.hpp"
#include "unveil/control/roi.hpp"
#include "unveil/io/error.hpp"

// The frustum kernel's vector loops call log() through glibc's libmvec (declared SIMD here, as
// glibc's own headers do under -ffast-math; accurate to a few ulp) and are compiled for AVX-512,
// AVX2 and baseline x86-64, the best one chosen when the library loads (GCC target_clones).
#if defined(UNVEIL_HAVE_LIBMVEC) && defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
extern "C" double log(double) noexcept __attribute__((simd("notinbranch")));
#define UNVEIL_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define UNVEIL_SIMD_CLONES
#endif

// On x86-64 with GCC the pre-test also has an AVX-512 version written with intrinsics, which
// compacts the candidate pairs (GCC does not vectorise a compaction), chosen at run time when the
// CPU has AVX-512; the portable version above is used otherwise (and when UNVEIL_FRUSTUM_PORTABLE
// is set in the environment, which the tests use to check both against the oracle).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#define UNVEIL_AVX512_PRETEST 1
#endif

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

namespace {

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
double reach_distance(const ControlParams& params) { return (params.d_c + params.d_0) * (1.0 + 1e-9) + 1e-12; }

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

/// The frustum method's pair kernel. Which pairs contribute is decided with exactly pair_terms()'s
/// arithmetic (the same Eigen expressions on the same values: s = d'p_o, the projection
/// s1 = p_i'p_o / |p_i| and p_hat = (s1 / |p_i|) p_i of eq. (5), r_hat = |p_hat - p_o| - d_c),
/// so the pair count is the brute-force one exactly. The contribution is then summed factored:
/// w_ij = S(-d) u_ij / L_ij with u_ij = speed(r_hat) (p_hat - p_o) / |p_hat - p_o|, eq. (7)-(9),
/// so w_i = S(-d) sum_j c_ij (p_hat - p_o), c_ij = speed / (|p_hat - p_o| L_ij), and the cross
/// product is taken once per ray (finish_factored). Equal to the oracle up to rounding (~1e-16
/// relative per term). The rare obstacle exactly on the ray goes through pair_terms() itself.
struct FactoredAcc {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();  ///< sum_j c_ij (p_hat - p_o)
  Eigen::Vector3d w_exact = Eigen::Vector3d::Zero();  ///< pairs evaluated by pair_terms()
  std::size_t pairs = 0, r_hat_clamped = 0, lever_clamped = 0;
};

/// Constants of the fast path of the kernel.
struct KernelConsts {
  double reach, reach_sq;  ///< d_c + d_0 and its square, padded: the distance pre-test
  double band;           ///< |approximate - exact| distance bound; decisions this close are redone exactly
  double d_c, d_0, r_hat_min, lever_min, two_log_d0;
  /// The same redo bands on the squared distance, twice as wide (pretest() has no sqrt): squared
  /// distances in [lo, hi] of d_c + d_0 or d_c + r_hat_min, or below on_ray_sq.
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

void add_pair_exact(const Ray& r, const Eigen::Vector3d& p_o, double s, const ControlParams& params, FactoredAcc& acc);

/// The fast path: s decides eq. (9)'s condition exactly (pair_terms' own expression d.dot(p_o));
/// the distance to the ray comes from the pre-test's perpendicular p_o - s d, which differs from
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


/// Lanes of a chunk: the widest vector (AVX-512 doubles). Runs are padded to whole chunks.
constexpr long kChunk = 8;

/// Per-thread scratch of the frustum kernel: the candidates of one ray (the obstacles of the grid
/// rows its window meets), structure of arrays, in chunks of kChunk lanes, evaluated together
/// (vectorised sqrt, log and division).
struct Batch {
  std::vector<double> s, px, py, pz, dsq;
  std::vector<double> kp;  ///< 1: a decision to redo with pair_terms' arithmetic
  std::vector<std::uint32_t> src;  ///< per stored chunk: the binned obstacle of its first lane
  std::vector<std::uint32_t> redo;  ///< the binned obstacles whose decision is redone exactly
  /// The ray's runs of binned obstacles [b, e), one per grid row its window meets.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> runs;
  std::size_t cap = 0;
  void ensure(std::size_t n) {
    if (n <= cap) return;
    cap = std::max<std::size_t>(n, 2 * cap + 256);
    for (auto* v : {&s, &px, &py, &pz, &dsq, &kp}) v->resize(cap + kChunk);  // + a compressed store's spill
    src.resize(cap / kChunk + 1);
  }
};

/// Phase A (vectorised), for the obstacles [b, b + n) of one grid row: the pre-test of eq. (9)'s
/// pairs, kChunk lanes at a time. For every lane: s = d'p_o and p_hat - p_o of eq. (5), and DQ the
/// squared distance to the ray for the candidate pairs (the projection within (0, |p_i|), the
/// squared distance below reach^2: a superset of the pairs), +inf for the others (so c = 0 in
/// weights()). KP = 1 flags the decisions rounding could flip (the projection within e of an end
/// of the segment, the distance within the bands of KernelConsts, an obstacle on the ray): those
/// lanes get DQ = +inf too and are redone with pair_terms()' arithmetic.
/// A chunk with neither a candidate nor a flag is not kept (the next one overwrites it), so that
/// weights()' sqrt, log and division run on fewer lanes. Lanes n .. of the last chunk read the
/// obstacles after the run (the arrays are padded) and are marked out. Returns the number of
/// lanes kept; *redo is set when a lane is flagged. Every integer in the loop is 64-bit, so that
/// a chunk is one vector of 8 doubles.
UNVEIL_SIMD_CLONES
long pretest(const double* __restrict ox, const double* __restrict oy, const double* __restrict oz, long n,
             std::uint32_t b, double dx, double dy, double dz, double len, const KernelConsts& kc,
             double* __restrict S, double* __restrict PX, double* __restrict PY, double* __restrict PZ,
             double* __restrict DQ, double* __restrict KP, std::uint32_t* __restrict src, long* redo_any) {
  const double inf = std::numeric_limits<double>::infinity();
  const double reach = kc.reach, reach_sq = kc.reach_sq, lo_d0 = kc.lo_d0, hi_d0 = kc.hi_d0, lo_min = kc.lo_min,
               hi_min = kc.hi_min, on_ray_sq = kc.on_ray_sq;
  long at = 0, redo_or = 0;
  for (long c = 0; c < n; c += kChunk) {
    long any = 0;
#pragma omp simd reduction(| : any, redo_or)
    for (long t = 0; t < kChunk; ++t) {
      const long j = c + t;
      const double sp = dx * ox[j] + dy * oy[j] + dz * oz[j];  // d'p_o, as Eigen's dot
      const double qx = sp * dx - ox[j], qy = sp * dy - oy[j], qz = sp * dz - oz[j];  // p_hat - p_o, eq. (5)
      const double dq = qx * qx + qy * qy + qz * qz;           // squared distance to the ray
      // s decides eq. (9)'s (0, |p_i|) only where rounding cannot: this loop's dot product may
      // round differently from pair_terms' (vector code, contracted multiply-adds), so a
      // projection within e of 0 or |p_i| is redone with pair_terms' own arithmetic.
      // The dot product's rounding is below ~3 eps |p_o|, and |p_o| <= |s| + reach when dq < reach^2.
      const double e = 1e-12 * (len + std::abs(sp) + reach);
      const bool keep = (j < n) & (dq < reach_sq) & (sp > -e) & (sp < len + e);
      const bool at_end = (sp <= e) | (sp >= len - e);
      const bool redo = keep & (at_end | ((dq >= lo_d0) & (dq <= hi_d0)) | ((dq >= lo_min) & (dq <= hi_min)) |
                                (dq <= on_ray_sq));
      const long k = at + t;
      S[k] = sp; PX[k] = qx; PY[k] = qy; PZ[k] = qz;
      DQ[k] = keep & !redo ? dq : inf;
      KP[k] = redo ? 1.0 : 0.0;
      any |= keep;
      redo_or |= redo;
    }
    src[at / kChunk] = b + static_cast<std::uint32_t>(c);
    at += any ? kChunk : 0;
  }
  *redo_any |= redo_or;
  return at;
}

#ifdef UNVEIL_AVX512_PRETEST
/// pretest() for AVX-512 over all the ray's runs of binned obstacles, with the same decisions
/// lane by lane (the same expressions on the same values), but the lanes that weights() evaluates
/// (candidates not flagged) are compressed into consecutive lanes of the outputs, so that its
/// sqrt, log and division run on the candidates only, and the flagged obstacles are appended to
/// `redo` (binned index). Returns the number of lanes written. Each compressed store writes a
/// whole vector: the outputs need kChunk lanes of room past the last one written.
__attribute__((target("arch=x86-64-v4")))
long pretest_avx512(const double* __restrict sx, const double* __restrict sy, const double* __restrict sz,
                    const std::pair<std::uint32_t, std::uint32_t>* runs, std::size_t n_runs, double dx_, double dy_,
                    double dz_, double len_, const KernelConsts& kc, double* __restrict S, double* __restrict PX,
                    double* __restrict PY, double* __restrict PZ, double* __restrict DQ,
                    std::vector<std::uint32_t>& redo) {
  const __m512d dx = _mm512_set1_pd(dx_), dy = _mm512_set1_pd(dy_), dz = _mm512_set1_pd(dz_);
  const __m512d len = _mm512_set1_pd(len_), reach = _mm512_set1_pd(kc.reach), reach_sq = _mm512_set1_pd(kc.reach_sq);
  const __m512d lo_d0 = _mm512_set1_pd(kc.lo_d0), lo_min = _mm512_set1_pd(kc.lo_min);
  const __m512d hi_min = _mm512_set1_pd(kc.hi_min), on_ray_sq = _mm512_set1_pd(kc.on_ray_sq);
  const __m512d tiny = _mm512_set1_pd(1e-12), zero = _mm512_setzero_pd();
  long at = 0;
  for (std::size_t q = 0; q < n_runs; ++q) {
    const std::uint32_t b = runs[q].first;
    const long n = static_cast<long>(runs[q].second - b);
    const double *ox = sx + b, *oy = sy + b, *oz = sz + b;
    for (long c = 0; c < n; c += kChunk) {
      const __mmask8 tail = n - c >= kChunk ? __mmask8(0xFF) : __mmask8((1u << (n - c)) - 1u);
      const __m512d x = _mm512_loadu_pd(ox + c), y = _mm512_loadu_pd(oy + c), z = _mm512_loadu_pd(oz + c);
      const __m512d sp = _mm512_fmadd_pd(dz, z, _mm512_fmadd_pd(dy, y, _mm512_mul_pd(dx, x)));  // d'p_o
      const __m512d qx = _mm512_fmsub_pd(sp, dx, x), qy = _mm512_fmsub_pd(sp, dy, y), qz = _mm512_fmsub_pd(sp, dz, z);
      const __m512d dq = _mm512_fmadd_pd(qz, qz, _mm512_fmadd_pd(qy, qy, _mm512_mul_pd(qx, qx)));
      const __m512d e = _mm512_mul_pd(tiny, _mm512_add_pd(_mm512_add_pd(len, _mm512_abs_pd(sp)), reach));
      const __mmask8 keep = tail & _mm512_cmp_pd_mask(dq, reach_sq, _CMP_LT_OQ) &
                            _mm512_cmp_pd_mask(sp, _mm512_sub_pd(zero, e), _CMP_GT_OQ) &
                            _mm512_cmp_pd_mask(sp, _mm512_add_pd(len, e), _CMP_LT_OQ);
      if (keep == 0) continue;
      const __mmask8 at_end =
          _mm512_cmp_pd_mask(sp, e, _CMP_LE_OQ) | _mm512_cmp_pd_mask(sp, _mm512_sub_pd(len, e), _CMP_GE_OQ);
      // (dq <= hi_d0 holds in every kept lane, as reach^2 < hi_d0: the portable test's d_0 band.)
      const __mmask8 band = _mm512_cmp_pd_mask(dq, lo_d0, _CMP_GE_OQ) | _mm512_cmp_pd_mask(dq, on_ray_sq, _CMP_LE_OQ) |
                            (_mm512_cmp_pd_mask(dq, lo_min, _CMP_GE_OQ) & _mm512_cmp_pd_mask(dq, hi_min, _CMP_LE_OQ));
      const __mmask8 rd = keep & (at_end | band);
      const __mmask8 fast = keep & __mmask8(~rd);
      _mm512_storeu_pd(S + at, _mm512_maskz_compress_pd(fast, sp));
      _mm512_storeu_pd(PX + at, _mm512_maskz_compress_pd(fast, qx));
      _mm512_storeu_pd(PY + at, _mm512_maskz_compress_pd(fast, qy));
      _mm512_storeu_pd(PZ + at, _mm512_maskz_compress_pd(fast, qz));
      _mm512_storeu_pd(DQ + at, _mm512_maskz_compress_pd(fast, dq));
      at += __builtin_popcount(fast);
      for (unsigned m = rd; m != 0; m &= m - 1)
        redo.push_back(b + static_cast<std::uint32_t>(c) + static_cast<std::uint32_t>(__builtin_ctz(m)));
    }
  }
  return at;
}
bool cpu_has_avx512() {
  static const bool yes = __builtin_cpu_supports("x86-64-v4") > 0;
  return yes;
}
#else
bool cpu_has_avx512() { return false; }
#endif

/// Phase B (vectorised): eq. (6)-(9), summed factored. The distance is sqrt(DQ) and r_hat of
/// eq. (6) is clamped to [r_hat_min, d_0]: at DQ = +inf (not a candidate, or redone exactly)
/// r = d_0, a = 0 and c = 0 / inf = 0 exactly.
UNVEIL_SIMD_CLONES
void weights(const double* __restrict S, const double* __restrict PX, const double* __restrict PY,
             const double* __restrict PZ, const double* __restrict DQ, long n, double len, double d_c, double d_0,
             double r_hat_min, double lever_min, double two_log_d0, double* out_sum, long* out_counts) {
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

/// Eq. (6)-(9) for the ray's candidates (buf.runs of the binned obstacles sx, sy, sz), summed
/// factored into acc (see FactoredAcc). Returns the number of candidates.
std::size_t evaluate(const Ray& r, const double* sx, const double* sy, const double* sz, const ControlParams& params,
                     const KernelConsts& kc, bool avx512, Batch& buf, FactoredAcc& acc) {
  std::size_t lanes = 0, tested = 0;
  for (const auto& [b, e] : buf.runs) {
    tested += e - b;
    lanes += (e - b + kChunk - 1) / kChunk * kChunk;
  }
  if (lanes == 0) return 0;
  buf.ensure(lanes);
  buf.redo.clear();
  double *S = buf.s.data(), *PX = buf.px.data(), *PY = buf.py.data(), *PZ = buf.pz.data(), *DQ = buf.dsq.data();
  const double len = r.len;
  long at = 0;
#ifdef UNVEIL_AVX512_PRETEST
  if (avx512) {
    at = pretest_avx512(sx, sy, sz, buf.runs.data(), buf.runs.size(), r.d.x(), r.d.y(), r.d.z(), len, kc, S, PX, PY,
                        PZ, DQ, buf.redo);
    for (; at % kChunk != 0; ++at) {  // a whole last vector for weights(): lanes with c = 0
      S[at] = PX[at] = PY[at] = PZ[at] = 0.0;
      DQ[at] = std::numeric_limits<double>::infinity();
    }
  }
#endif
  if (!avx512) {
    long flagged = 0;
    double* KP = buf.kp.data();
    for (const auto& [b, e] : buf.runs)
      at += pretest(sx + b, sy + b, sz + b, static_cast<long>(e - b), b, r.d.x(), r.d.y(), r.d.z(), len, kc, S + at,
                    PX + at, PY + at, PZ + at, DQ + at, KP + at, buf.src.data() + at / kChunk, &flagged);
    if (flagged)
      for (long j = 0; j < at; ++j)
        if (KP[j] != 0.0)
          buf.redo.push_back(buf.src[static_cast<std::size_t>(j / kChunk)] + static_cast<std::uint32_t>(j % kChunk));
  }
  for (std::uint32_t t : buf.redo) {  // the flagged obstacles (none in the lanes below), with pair_terms' arithmetic
    const Eigen::Vector3d p_o(sx[t], sy[t], sz[t]);
    const double sp = r.d.dot(p_o);                          // pair_terms' s, eq. (9) condition
    if (sp > 0.0 && sp < len) add_pair_exact(r, p_o, sp, params, acc);
  }
  double sum[3];
  long counts[3];
  weights(S, PX, PY, PZ, DQ, at, len, kc.d_c, kc.d_0, kc.r_hat_min, kc.lever_min, kc.two_log_d0, sum, counts);
  acc.sum += Eigen::Vector3d(sum[0], sum[1], sum[2]);
  acc.pairs += static_cast<std::size_t>(counts[0]);
  acc.r_hat_clamped += static_cast<std::size_t>(counts[1]);
  acc.lever_clamped += static_cast<std::size_t>(counts[2]);
  return tested;
}

/// The number of points is_valid_point() accepts, vectorised.
UNVEIL_SIMD_CLONES
long count_valid_raw(const double* __restrict xyz, long n) {
  long valid = 0;
#pragma omp simd reduction(+ : valid)
  for (long j = 0; j < n; ++j) {
    const double x = xyz[3 * j], y = xyz[3 * j + 1], z = xyz[3 * j + 2];
    valid += is_valid_xyz(x, y, z);
  }
  return valid;
}
std::size_t count_valid(const Points& pts) {
  static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Vector3d is three packed doubles");
  return pts.empty() ? 0 : static_cast<std::size_t>(count_valid_raw(pts.front().data(), static_cast<long>(pts.size())));
}

/// The frustum cull (vectorised): flag[j] = 1 for the valid obstacles within the rays' depth
/// range (z_lo, z_hi) whose same-depth lateral offset from some line of the rays' image bounding
/// box [amin, amax] x [bmin, bmax] is within `lateral`, else 0. Returns the number of valid
/// points (is_valid_point()), so that the obstacles are read once for the count m too. x - a z is
/// linear in a, so its range over [amin, amax] is spanned by the two ends (valid for any sign of
/// z). 64-bit flags: with bytes the loop would run 64 points per iteration and spill registers.
UNVEIL_SIMD_CLONES
long cull_flags(const double* __restrict xyz, long n, double amin, double amax, double bmin, double bmax,
                double lateral, double z_lo, double z_hi, std::int64_t* __restrict flag) {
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

/// Appends j0 + j for the set flags, in ascending order; eight flags at a time, as most are 0.
void compact_flags(const std::int64_t* flag, long n, std::uint32_t j0, std::vector<std::uint32_t>& out) {
  long j = 0;
  for (; j + 8 <= n; j += 8) {
    std::int64_t any = 0;
    for (long t = j; t < j + 8; ++t) any |= flag[t];
    if (any == 0) continue;
    for (long t = j; t < j + 8; ++t)
      if (flag[t]) out.push_back(j0 + static_cast<std::uint32_t>(t));
  }
  for (; j < n; ++j)
    if (flag[j]) out.push_back(j0 + static_cast<std::uint32_t>(j));
}

int resolve_threads(int threads) { return threads > 0 ? threads : std::max(1, omp_get_max_threads()); }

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

// ---------------------------------------------------------------------------------------------
// brute: all n m pairs.
UnveilResult run_brute(const std::vector<Ray>& rays, const Points& obs, std::size_t m, const ControlParams& params,
                       int threads) {
  std::vector<RayAcc> acc(rays.size());
  const double reach = reach_distance(params), reach_sq = reach * reach;
  const long n = static_cast<long>(rays.size());
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    const Ray& r = rays[i];
    for (const Eigen::Vector3d& p_o : obs) {
      if (!near_segment(r, p_o.x(), p_o.y(), p_o.z(), reach_sq)) continue;
      add_pair(r, p_o, params, acc[i]);  // pair_terms rejects invalid p_o itself
    }
  }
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
#pragma omp parallel num_threads(threads)
  {
    std::vector<std::uint32_t> stamp(cloud->points.size(), 0);  // last ray (+1) that saw each point
    std::vector<int> idx;
    std::vector<float> dist_sq;
    std::vector<std::uint32_t> cand;
#pragma omp for schedule(dynamic, 4)
    for (long i = 0; i < n; ++i) {
      const Ray& r = rays[i];
      // Balls centred at (k + 1/2) h, k = 0..K-1, h = |p_i| / K <= reach, of radius
      // sqrt(reach^2 + (h/2)^2), cover every point within reach of the segment. Padded for floats.
      const std::size_t K = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(r.len / reach)));
      const double h = r.len / static_cast<double>(K);
      const double radius = std::sqrt(reach_sq + 0.25 * h * h) * (1.0 + 1e-5) + 1e-5 * (1.0 + r.len);
      cand.clear();
      const std::uint32_t tag = static_cast<std::uint32_t>(i) + 1;
      // A ray so long that its balls outnumber the obstacles (huge coordinates): test them all.
      const bool all = K > cloud->points.size();
      if (all)
        for (std::size_t t = 0; t < cloud->points.size(); ++t) cand.push_back(static_cast<std::uint32_t>(t));
      for (std::size_t k = 0; !all && k < K; ++k) {
        const Eigen::Vector3d c = ((static_cast<double>(k) + 0.5) * h) * r.d;
        const pcl::PointXYZ q(static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()));
        tree.radiusSearch(q, radius, idx, dist_sq);
        for (int t : idx) {
          if (stamp[t] == tag) continue;
          stamp[t] = tag;
          cand.push_back(static_cast<std::uint32_t>(t));
        }
      }
      std::sort(cand.begin(), cand.end());  // ascending obstacle index: the oracle's order
      for (std::uint32_t t : cand) {
        const Eigen::Vector3d& p_o = obs[source[t]];
        if (!near_segment(r, p_o.x(), p_o.y(), p_o.z(), reach_sq)) continue;
        add_pair(r, p_o, params, acc[i]);
      }
    }
  }
  return finish(rays, acc, m, params);
}

// ---------------------------------------------------------------------------------------------
// frustum: depth layers x image-plane grids.

constexpr double kMinDz = 0.2;     ///< rays within ~78 deg of the optical axis use the bins
constexpr double kNearZ = 0.02;    ///< obstacles nearer than this depth [m] are tested against every ray
constexpr double kGamma = 1.25;    ///< depth ratio of one layer
constexpr int kMaxLayers = 64;
constexpr double kCellOverWindow = 0.25;  ///< grid cell / image window radius: fewer candidates, more rows
constexpr std::size_t kMaxCellsPerLayer = 1u << 16;

struct FrustumRay {
  double a, b;      ///< image coordinates x/z, y/z
  double lateral;   ///< reach / d_z: bound on the same-depth lateral offset [m]
  double z_end;     ///< p_i.z + reach: no obstacle at or beyond this depth can contribute
};

struct Layer {
  double z_lo;       ///< Z_k [m]
  double u0, v0;     ///< grid origin in image coordinates
  double cell;       ///< cell edge in image coordinates
  double inv_cell;   ///< 1 / cell: cell index floor((u - u0) inv_cell), monotonic in u (binning and windows)
  std::size_t nx, ny, base;  ///< grid size and offset of its first cell in the global cell array
};

UnveilResult run_frustum(const std::vector<Ray>& rays, const Points& obs, const ControlParams& params, int threads) {
  std::size_t m = 0;  // valid obstacles: counted in the cull's pass
  std::vector<FactoredAcc> facc(rays.size());
  auto done = [&] {
    std::vector<RayAcc> acc(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
      acc[i].w = (-rays[i].d).cross(facc[i].sum) + facc[i].w_exact;  // S(-d) sum_j c_ij (p_hat - p_o), eq. (9)-(10)
      acc[i].pairs = facc[i].pairs;
      acc[i].r_hat_clamped = facc[i].r_hat_clamped;
      acc[i].lever_clamped = facc[i].lever_clamped;
    }
    return finish(rays, acc, m, params);
  };
  if (rays.empty()) {
    m = count_valid(obs);
    return done();
  }
  const double reach = reach_distance(params);

  // Rays in front of the camera use the bins; the rest ("odd" rays) are tested against everything.
  std::vector<std::uint32_t> regular, odd;
  std::vector<FrustumRay> fr(rays.size());
  double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
  double lateral_max = 0.0, z_end_max = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    if (!(r.d.z() >= kMinDz)) { odd.push_back(static_cast<std::uint32_t>(i)); continue; }
    FrustumRay& f = fr[i];
    f.a = r.p.x() / r.p.z();
    f.b = r.p.y() / r.p.z();
    f.lateral = reach / r.d.z() * (1.0 + 1e-9);
    f.z_end = r.p.z() + reach;
    regular.push_back(static_cast<std::uint32_t>(i));
    amin = std::min(amin, f.a); amax = std::max(amax, f.a);
    bmin = std::min(bmin, f.b); bmax = std::max(bmax, f.b);
    lateral_max = std::max(lateral_max, f.lateral);
    z_end_max = std::max(z_end_max, f.z_end);
  }

  // Cull: keep obstacles within the rays' depth range whose same-depth lateral offset from some
  // line of the rays' image bounding box is within lateral_max. x - a z is linear in a, so its
  // range over [amin, amax] is spanned by the two ends (valid for any sign of z).
  // The same pass counts the valid obstacles (m) and compacts the kept ones per block.
  std::vector<std::uint32_t> kept;
  if (regular.empty()) {
    m = count_valid(obs);
  } else {
    const long mo = static_cast<long>(obs.size());
    constexpr long kBlock = 2048;
    const long blocks = (mo + kBlock - 1) / kBlock;
    std::vector<std::vector<std::uint32_t>> kept_in(static_cast<std::size_t>(blocks));
    long valid = 0;
#pragma omp parallel num_threads(threads) reduction(+ : valid)
    {
      std::int64_t flag[kBlock];
#pragma omp for schedule(static)
      for (long q = 0; q < blocks; ++q) {
        const long j0 = q * kBlock, len = std::min(kBlock, mo - j0);
        valid += cull_flags(obs[static_cast<std::size_t>(j0)].data(), len, amin, amax, bmin, bmax, lateral_max, -reach,
                            z_end_max, flag);
        compact_flags(flag, len, static_cast<std::uint32_t>(j0), kept_in[static_cast<std::size_t>(q)]);
      }
    }
    m = static_cast<std::size_t>(valid);
    for (const auto& k : kept_in) kept.insert(kept.end(), k.begin(), k.end());  // ascending j
  }
  if (m == 0) return done();

  // Near obstacles (depth < kNearZ): no useful image window; every regular ray tests them.
  std::vector<std::uint32_t> near, binned;
  double z_min = std::numeric_limits<double>::infinity();
  for (std::uint32_t j : kept) {
    if (obs[j].z() < kNearZ) { near.push_back(j); continue; }
    binned.push_back(j);
    z_min = std::min(z_min, obs[j].z());
  }

  // Depth layers [Z_k, Z_k+1), Z_k = z_min gamma^k, up to the deepest ray end.
  std::vector<Layer> layers;
  std::vector<std::uint32_t> cell_start;  // prefix sums over all layers' cells
  std::vector<double> sx, sy, sz;         // binned obstacles sorted by (layer, cell), SoA
  if (!binned.empty()) {
    const double span = std::max(z_end_max / z_min, 1.0 + 1e-12);
    double gamma = kGamma;
    if (std::log(span) / std::log(gamma) > kMaxLayers - 1) gamma = std::exp(std::log(span) / (kMaxLayers - 1));
    const int nl = std::min(kMaxLayers, static_cast<int>(std::floor(std::log(span) / std::log(gamma))) + 1);
    layers.resize(nl);
    std::size_t total_cells = 0;
    for (int k = 0; k < nl; ++k) {
      Layer& L = layers[k];
      L.z_lo = z_min * std::pow(gamma, k);
      if (k == 0) L.z_lo = z_min;
      const double w = lateral_max / L.z_lo * (1.0 + 1e-7) + 1e-12;  // widest image window in this layer
      L.u0 = amin - w;
      L.v0 = bmin - w;
      const double width = (amax - amin) + 2.0 * w, height = (bmax - bmin) + 2.0 * w;
      L.cell = kCellOverWindow * w;
      double cells = (width / L.cell + 1.0) * (height / L.cell + 1.0);
      if (cells > static_cast<double>(kMaxCellsPerLayer)) L.cell *= std::sqrt(cells / kMaxCellsPerLayer);
      L.inv_cell = 1.0 / L.cell;
      L.nx = static_cast<std::size_t>(width / L.cell) + 1;
      L.ny = static_cast<std::size_t>(height / L.cell) + 1;
      L.base = total_cells;
      total_cells += L.nx * L.ny;
    }
    // The layer of depth z: the last whose Z_k <= z (layer 0 below Z_0). A search over the few
    // ascending Z_k, not a log per obstacle (that log was 40 us of the 5x frame's serial time).
    std::vector<double> z_los(static_cast<std::size_t>(nl));
    for (int k = 0; k < nl; ++k) z_los[static_cast<std::size_t>(k)] = layers[static_cast<std::size_t>(k)].z_lo;
    auto layer_of = [&](double z) {
      return static_cast<int>(std::upper_bound(z_los.begin() + 1, z_los.end(), z) - z_los.begin()) - 1;
    };
    auto clamp_index = [](double t, std::size_t n) -> std::size_t {
      if (!(t > 0.0)) return 0;
      if (t >= static_cast<double>(n - 1)) return n - 1;
      return static_cast<std::size_t>(t);
    };
    std::vector<std::uint32_t> cell_of(binned.size());
    cell_start.assign(total_cells + 1, 0);
    for (std::size_t q = 0; q < binned.size(); ++q) {
      const Eigen::Vector3d& p = obs[binned[q]];
      const Layer& L = layers[layer_of(p.z())];
      const double u = p.x() / p.z(), v = p.y() / p.z();
      const std::size_t cx = clamp_index(std::floor((u - L.u0) * L.inv_cell), L.nx);
      const std::size_t cy = clamp_index(std::floor((v - L.v0) * L.inv_cell), L.ny);
      cell_of[q] = static_cast<std::uint32_t>(L.base + cy * L.nx + cx);
      ++cell_start[cell_of[q] + 1];
    }
    for (std::size_t c = 0; c < total_cells; ++c) cell_start[c + 1] += cell_start[c];
    std::vector<std::uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    // kChunk zeros after the last obstacle: pretest() reads up to kChunk - 1 lanes past a run.
    sx.assign(binned.size() + kChunk, 0.0); sy.assign(binned.size() + kChunk, 0.0); sz.assign(binned.size() + kChunk, 0.0);
    for (std::size_t q = 0; q < binned.size(); ++q) {  // stable: ascending j within a cell
      const std::uint32_t at = fill[cell_of[q]]++;
      const Eigen::Vector3d& p = obs[binned[q]];
      sx[at] = p.x(); sy[at] = p.y(); sz[at] = p.z();
    }
  }

  const long nr = static_cast<long>(regular.size());
  const KernelConsts kc(params);
  const bool avx512 = cpu_has_avx512() && std::getenv("UNVEIL_FRUSTUM_PORTABLE") == nullptr;
  std::size_t tested_total = 0;
#pragma omp parallel num_threads(threads) reduction(+ : tested_total)
  {
    std::size_t tested = 0;
    Batch buf;
#pragma omp for schedule(dynamic, 8) nowait
    for (long q = 0; q < nr; ++q) {
      const std::uint32_t i = regular[q];
      const Ray& r = rays[i];
      const FrustumRay& f = fr[i];
      FactoredAcc& a = facc[i];
      // The ray's runs first (independent iterations, so the rows' sqrt and floors overlap), then
      // the vector passes over them. An obstacle's cell is floor((u - u0) inv_cell), monotonic in
      // u, so every obstacle whose u lies in the window's [a - w, a + w] is in the rows' ranges.
      buf.runs.clear();
      for (const Layer& L : layers) {
        if (L.z_lo >= f.z_end) break;  // this layer and the deeper ones lie beyond p_i
        const double w = f.lateral / L.z_lo * (1.0 + 1e-7) + 1e-12;  // image window, layer depth >= Z_k
        const double ic = L.inv_cell;
        const double gx0 = std::floor((f.a - w - L.u0) * ic), gx1 = std::floor((f.a + w - L.u0) * ic);
        const double gy0 = std::floor((f.b - w - L.v0) * ic), gy1 = std::floor((f.b + w - L.v0) * ic);
        if (gx1 < 0.0 || gy1 < 0.0 || gx0 > double(L.nx - 1) || gy0 > double(L.ny - 1)) continue;
        const double cx0 = std::max(gx0, 0.0), cx1 = std::min(gx1, double(L.nx - 1));
        const std::size_t cy0 = static_cast<std::size_t>(std::max(gy0, 0.0));
        const std::size_t cy1 = static_cast<std::size_t>(std::min(gy1, double(L.ny - 1)));
        for (std::size_t cy = cy0; cy <= cy1; ++cy) {
          // The window is a disc of radius w about (a, b) (the lateral offset bound is Euclidean):
          // in this row, only the columns within sqrt(w^2 - dy^2) of a, dy the row's nearest offset.
          const double y_lo = L.v0 + static_cast<double>(cy) * L.cell, y_hi = y_lo + L.cell;
          const double dy = std::max({0.0, y_lo - f.b, f.b - y_hi});
          const double half = std::sqrt(std::max(0.0, w * w - dy * dy));
          const double rx0 = std::max(cx0, std::floor((f.a - half - L.u0) * ic));
          const double rx1 = std::min(cx1, std::floor((f.a + half - L.u0) * ic));
          if (rx0 > rx1) continue;
          const std::size_t row = L.base + cy * L.nx;
          const std::uint32_t b = cell_start[row + static_cast<std::size_t>(rx0)];
          const std::uint32_t e = cell_start[row + static_cast<std::size_t>(rx1) + 1];
          if (e > b) buf.runs.emplace_back(b, e);
        }
      }
      tested += evaluate(r, sx.data(), sy.data(), sz.data(), params, kc, avx512, buf, a);
      for (std::uint32_t j : near) {
        const Eigen::Vector3d& p_o = obs[j];
        add_pair_fast(r, p_o.x(), p_o.y(), p_o.z(), params, kc, a);
      }
    }
    const long no = static_cast<long>(odd.size());
#pragma omp for schedule(dynamic, 1)
    for (long q = 0; q < no; ++q) {
      const std::uint32_t i = odd[q];
      for (const Eigen::Vector3d& p_o : obs)
        add_pair_fast(rays[i], p_o.x(), p_o.y(), p_o.z(), params, kc, facc[i]);
    }
    tested_total += tested;
  }
  if (std::getenv("UNVEIL_PRUNE_STATS"))
    std::fprintf(stderr, "frustum: %zu rays (%zu odd), %zu obstacles kept of %zu (%zu near), %zu layers, %zu cells, %zu candidates tested\n",
                 rays.size(), odd.size(), kept.size(), m, near.size(), layers.size(),
                 cell_start.empty() ? std::size_t{0} : cell_start.size() - 1, tested_total);
  return done();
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
    case PruneMethod::brute: return run_brute(rays, obstacles, count_valid(obstacles), params, threads);
    case PruneMethod::kdtree: return run_kdtree(rays, obstacles, count_valid(obstacles), params, threads);
    case PruneMethod::frustum: return run_frustum(rays, obstacles, params, threads);  // counts in its cull
  }
  return {};
}

ControlOutput control_law_pruned(const Eigen::Vector3d& p_r, const Points& ooi, const Points& obstacles,
                                 const ControlParams& params, PruneMethod method, int threads) {
  return combine_control(p_r, unveil_velocity_pruned(ooi, obstacles, params, method, threads), params);
}

}  // namespace unveil
