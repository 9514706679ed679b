// The frustum kernels for AVX-512 (x86-64-v4), see prune_internal.hpp. The pre-test is written
// with intrinsics because it compacts the candidate pairs into consecutive lanes (vcompresspd),
// which GCC does not vectorise; the other loops are the shared ones, vectorised for AVX-512.
#include "prune_internal.hpp"

#ifdef UNVEIL_X86_KERNELS
#include <immintrin.h>

namespace unveil::prune_detail {
namespace {

/// PretestCompact for AVX-512: eight lanes a chunk, the same decisions as the portable pretest()
/// (the same expressions on the same values), the kept lanes compressed (_mm512_maskz_compress_pd).
UNVEIL_TARGET_AVX512
long pretest_avx512(const double* sx, const double* sy, const double* sz, const Run* runs, std::size_t n_runs,
                    double dx_, double dy_, double dz_, double len_, const KernelConsts& kc, double* S, double* PX,
                    double* PY, double* PZ, double* DQ, std::vector<std::uint32_t>& redo) {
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

UNVEIL_SHARED_KERNELS(avx512, UNVEIL_TARGET_AVX512)

}  // namespace

const Kernels kAvx512Kernels{SimdPath::avx512, pretest_avx512, weights_avx512, cull_avx512, count_valid_avx512};

}  // namespace unveil::prune_detail
#endif
