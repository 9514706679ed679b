// The frustum kernels for AVX2 + FMA (x86-64-v3, e.g. AMD EPYC without AVX-512), see
// prune_internal.hpp. AVX2 has no compress instruction: the pre-test compacts the candidate pairs
// with a shuffle table instead. Each half of a chunk (four doubles, one __m256d) yields a 4-bit
// movemask of its candidates; table row `mask` holds the 32-bit lane indices that move those
// doubles, in order, to the front of the vector (_mm256_permutevar8x32_ps on the doubles' bits),
// which is then stored whole, and the write position advances by popcount(mask). The other loops
// are the shared ones, vectorised for AVX2.
#include "prune_internal.hpp"

#ifdef UNVEIL_X86_KERNELS
#include <immintrin.h>

#include <array>

namespace unveil::prune_detail {
namespace {

/// Row m: for the set bits i of m (ascending), the 32-bit lanes 2i, 2i + 1 of double i; the
/// remaining lanes are don't-cares (0), overwritten by the next store or padded by evaluate().
constexpr std::array<std::int32_t, 16 * 8> make_compaction_table() {
  std::array<std::int32_t, 16 * 8> t{};
  for (int m = 0; m < 16; ++m) {
    int k = 0;
    for (int i = 0; i < 4; ++i)
      if (m & (1 << i)) {
        t[static_cast<std::size_t>(m * 8 + 2 * k)] = 2 * i;
        t[static_cast<std::size_t>(m * 8 + 2 * k + 1)] = 2 * i + 1;
        ++k;
      }
  }
  return t;
}
alignas(32) constexpr std::array<std::int32_t, 16 * 8> kCompaction = make_compaction_table();

/// Stores the lanes of v selected by perm (a kCompaction row) at out, a whole vector.
UNVEIL_TARGET_AVX2 inline void store_compacted(double* out, __m256d v, __m256i perm) {
  _mm256_storeu_pd(out, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), perm)));
}

/// The movemask of a comparison: bit i for double lane i.
UNVEIL_TARGET_AVX2 inline unsigned bits(__m256d cmp) { return static_cast<unsigned>(_mm256_movemask_pd(cmp)); }

/// PretestCompact for AVX2: a chunk of eight lanes as two vectors of four, the same decisions as
/// the portable pretest() and the AVX-512 one (the same expressions on the same values, FMA
/// contractions included), the kept lanes compacted through kCompaction.
UNVEIL_TARGET_AVX2
long pretest_avx2(const double* sx, const double* sy, const double* sz, const Run* runs, std::size_t n_runs,
                  double dx_, double dy_, double dz_, double len_, const KernelConsts& kc, double* S, double* PX,
                  double* PY, double* PZ, double* DQ, std::vector<std::uint32_t>& redo) {
  const __m256d dx = _mm256_set1_pd(dx_), dy = _mm256_set1_pd(dy_), dz = _mm256_set1_pd(dz_);
  const __m256d len = _mm256_set1_pd(len_), reach = _mm256_set1_pd(kc.reach), reach_sq = _mm256_set1_pd(kc.reach_sq);
  const __m256d lo_d0 = _mm256_set1_pd(kc.lo_d0), lo_min = _mm256_set1_pd(kc.lo_min);
  const __m256d hi_min = _mm256_set1_pd(kc.hi_min), on_ray_sq = _mm256_set1_pd(kc.on_ray_sq);
  const __m256d tiny = _mm256_set1_pd(1e-12), zero = _mm256_setzero_pd(), sign = _mm256_set1_pd(-0.0);
  struct Half {
    __m256d sp, qx, qy, qz, dq;
    unsigned keep, rd;
  };
  // One half (four lanes at o): the pre-test's values and its keep / redo masks.
  auto half = [&](const double* ox, const double* oy, const double* oz, unsigned tail) UNVEIL_TARGET_AVX2 {
    Half h;
    const __m256d x = _mm256_loadu_pd(ox), y = _mm256_loadu_pd(oy), z = _mm256_loadu_pd(oz);
    h.sp = _mm256_fmadd_pd(dz, z, _mm256_fmadd_pd(dy, y, _mm256_mul_pd(dx, x)));  // d'p_o
    h.qx = _mm256_fmsub_pd(h.sp, dx, x);                                         // p_hat - p_o, eq. (5)
    h.qy = _mm256_fmsub_pd(h.sp, dy, y);
    h.qz = _mm256_fmsub_pd(h.sp, dz, z);
    h.dq = _mm256_fmadd_pd(h.qz, h.qz, _mm256_fmadd_pd(h.qy, h.qy, _mm256_mul_pd(h.qx, h.qx)));
    const __m256d e = _mm256_mul_pd(tiny, _mm256_add_pd(_mm256_add_pd(len, _mm256_andnot_pd(sign, h.sp)), reach));
    h.keep = tail & bits(_mm256_and_pd(_mm256_and_pd(_mm256_cmp_pd(h.dq, reach_sq, _CMP_LT_OQ),
                                                     _mm256_cmp_pd(h.sp, _mm256_sub_pd(zero, e), _CMP_GT_OQ)),
                                       _mm256_cmp_pd(h.sp, _mm256_add_pd(len, e), _CMP_LT_OQ)));
    h.rd = 0;
    if (h.keep == 0) return h;
    const __m256d at_end =
        _mm256_or_pd(_mm256_cmp_pd(h.sp, e, _CMP_LE_OQ), _mm256_cmp_pd(h.sp, _mm256_sub_pd(len, e), _CMP_GE_OQ));
    // (dq <= hi_d0 holds in every kept lane, as reach^2 < hi_d0: the portable test's d_0 band.)
    const __m256d band = _mm256_or_pd(
        _mm256_or_pd(_mm256_cmp_pd(h.dq, lo_d0, _CMP_GE_OQ), _mm256_cmp_pd(h.dq, on_ray_sq, _CMP_LE_OQ)),
        _mm256_and_pd(_mm256_cmp_pd(h.dq, lo_min, _CMP_GE_OQ), _mm256_cmp_pd(h.dq, hi_min, _CMP_LE_OQ)));
    h.rd = h.keep & bits(_mm256_or_pd(at_end, band));
    return h;
  };
  long at = 0;
  auto emit = [&](const Half& h, std::uint32_t first) UNVEIL_TARGET_AVX2 {
    const unsigned fast = h.keep & ~h.rd;
    const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompaction.data() + 8 * fast));
    store_compacted(S + at, h.sp, perm);
    store_compacted(PX + at, h.qx, perm);
    store_compacted(PY + at, h.qy, perm);
    store_compacted(PZ + at, h.qz, perm);
    store_compacted(DQ + at, h.dq, perm);
    at += __builtin_popcount(fast);
    for (unsigned m = h.rd; m != 0; m &= m - 1) redo.push_back(first + static_cast<std::uint32_t>(__builtin_ctz(m)));
  };
  for (std::size_t q = 0; q < n_runs; ++q) {
    const std::uint32_t b = runs[q].first;
    const long n = static_cast<long>(runs[q].second - b);
    const double *ox = sx + b, *oy = sy + b, *oz = sz + b;
    for (long c = 0; c < n; c += kChunk) {
      // Lanes past the run's end read the next obstacles (the arrays are padded) and are masked out.
      const unsigned tail = n - c >= kChunk ? 0xFFu : (1u << (n - c)) - 1u;
      const Half lo = half(ox + c, oy + c, oz + c, tail & 0xFu);
      const Half hi = half(ox + c + 4, oy + c + 4, oz + c + 4, tail >> 4);
      if ((lo.keep | hi.keep) == 0) continue;
      const std::uint32_t first = b + static_cast<std::uint32_t>(c);
      emit(lo, first);
      emit(hi, first + 4);
    }
  }
  return at;
}

UNVEIL_SHARED_KERNELS(avx2, UNVEIL_TARGET_AVX2)

}  // namespace

const Kernels kAvx2Kernels{SimdPath::avx2, pretest_avx2, weights_avx2, cull_avx2, count_valid_avx2};

}  // namespace unveil::prune_detail
#endif
