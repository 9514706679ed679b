// The frustum pruning method (prune.hpp): perspective bins (depth layers x image-plane grids), the
// ray queries, and the portable versions of its vector kernels (the baseline instruction set). The
// AVX2 and AVX-512 kernels are in prune_frustum_avx2.cpp and prune_frustum_avx512.cpp.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "../core/parallel_internal.hpp"
#include "prune_internal.hpp"
#include "unveil/control/barrier.hpp"

namespace unveil::prune_detail {
namespace {

using parallel_detail::parallel_chunks;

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

UNVEIL_SHARED_KERNELS(baseline, )

/// Eq. (6)-(9) for the ray's candidates (buf.runs of the binned obstacles sx, sy, sz), summed
/// factored into acc (see FactoredAcc), with the kernels k. Returns the number of candidates.
std::size_t evaluate(const Ray& r, const double* sx, const double* sy, const double* sz, const ControlParams& params,
                     const KernelConsts& kc, const Kernels& k, Batch& buf, FactoredAcc& acc) {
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
  if (k.pretest) {  // compacted: the candidates in consecutive lanes, the flagged ones in buf.redo
    at = k.pretest(sx, sy, sz, buf.runs.data(), buf.runs.size(), r.d.x(), r.d.y(), r.d.z(), len, kc, S, PX, PY, PZ,
                   DQ, buf.redo);
    for (; at % kChunk != 0; ++at) {  // a whole last vector for weights(): lanes with c = 0
      S[at] = PX[at] = PY[at] = PZ[at] = 0.0;
      DQ[at] = std::numeric_limits<double>::infinity();
    }
  } else {  // whole chunks with a candidate; the flagged lanes found from KP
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
  k.weights(S, PX, PY, PZ, DQ, at, len, kc, sum, counts);
  acc.sum += Eigen::Vector3d(sum[0], sum[1], sum[2]);
  acc.pairs += static_cast<std::size_t>(counts[0]);
  acc.r_hat_clamped += static_cast<std::size_t>(counts[1]);
  acc.lever_clamped += static_cast<std::size_t>(counts[2]);
  return tested;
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

/// The rays split into those in front of the camera (regular: they use the bins) and the rest
/// (odd: tested against every obstacle), with the regular rays' image bounding box and reach.
struct RaySplit {
  std::vector<std::uint32_t> regular, odd;
  std::vector<FrustumRay> fr;  ///< per ray (regular ones only filled)
  double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
  double lateral_max = 0.0, z_end_max = -std::numeric_limits<double>::infinity();
};

/// The binned obstacles: near ones (depth < kNearZ, tested by every regular ray), and the others
/// sorted by (layer, cell) into SoA arrays with the cells' prefix sums.
struct Bins {
  std::vector<std::uint32_t> near;
  std::vector<Layer> layers;
  std::vector<std::uint32_t> cell_start;  ///< prefix sums over all layers' cells
  std::vector<double> sx, sy, sz;         ///< binned obstacles sorted by (layer, cell), SoA
};

RaySplit split_rays(const std::vector<Ray>& rays, double reach) {
  RaySplit s;
  s.fr.resize(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    if (!(r.d.z() >= kMinDz)) { s.odd.push_back(static_cast<std::uint32_t>(i)); continue; }
    FrustumRay& f = s.fr[i];
    f.a = r.p.x() / r.p.z();
    f.b = r.p.y() / r.p.z();
    f.lateral = reach / r.d.z() * (1.0 + 1e-9);
    f.z_end = r.p.z() + reach;
    s.regular.push_back(static_cast<std::uint32_t>(i));
    s.amin = std::min(s.amin, f.a); s.amax = std::max(s.amax, f.a);
    s.bmin = std::min(s.bmin, f.b); s.bmax = std::max(s.bmax, f.b);
    s.lateral_max = std::max(s.lateral_max, f.lateral);
    s.z_end_max = std::max(s.z_end_max, f.z_end);
  }
  return s;
}

/// Cull: keep obstacles within the rays' depth range whose same-depth lateral offset from some
/// line of the rays' image bounding box is within lateral_max. x - a z is linear in a, so its
/// range over [amin, amax] is spanned by the two ends (valid for any sign of z). The same pass
/// counts the valid obstacles (*m) and compacts the kept ones per block; returns them ascending.
std::vector<std::uint32_t> cull_obstacles(const Points& obs, const RaySplit& s, double reach, const Kernels& kern,
                                          int threads, std::size_t* m) {
  const long mo = static_cast<long>(obs.size());
  constexpr long kBlock = 4096;
  const long blocks = (mo + kBlock - 1) / kBlock;
  std::vector<std::vector<std::uint32_t>> kept_in(static_cast<std::size_t>(blocks));
  std::vector<long> valid_in(static_cast<std::size_t>(blocks), 0);
  parallel_chunks(blocks, 1, threads, [&](long q0, long q1) {
    std::int64_t flag[kBlock];
    for (long q = q0; q < q1; ++q) {
      const long j0 = q * kBlock, len = std::min(kBlock, mo - j0);
      valid_in[static_cast<std::size_t>(q)] = kern.cull(obs[static_cast<std::size_t>(j0)].data(), len, s.amin, s.amax,
                                                        s.bmin, s.bmax, s.lateral_max, -reach, s.z_end_max, flag);
      compact_flags(flag, len, static_cast<std::uint32_t>(j0), kept_in[static_cast<std::size_t>(q)]);
    }
  });
  long valid = 0;
  for (long v : valid_in) valid += v;
  *m = static_cast<std::size_t>(valid);
  std::vector<std::uint32_t> kept;
  for (const auto& k : kept_in) kept.insert(kept.end(), k.begin(), k.end());  // ascending j
  return kept;
}

/// Depth layers [Z_k, Z_k+1), Z_k = z_min gamma^k, up to the deepest ray end, each with a grid
/// over the image plane whose cell is kCellOverWindow of the layer's widest window.
std::vector<Layer> make_layers(const RaySplit& s, double z_min, std::size_t* total_cells) {
  const double span = std::max(s.z_end_max / z_min, 1.0 + 1e-12);
  double gamma = kGamma;
  if (std::log(span) / std::log(gamma) > kMaxLayers - 1) gamma = std::exp(std::log(span) / (kMaxLayers - 1));
  const int nl = std::min(kMaxLayers, static_cast<int>(std::floor(std::log(span) / std::log(gamma))) + 1);
  std::vector<Layer> layers(static_cast<std::size_t>(nl));
  *total_cells = 0;
  for (int k = 0; k < nl; ++k) {
    Layer& L = layers[static_cast<std::size_t>(k)];
    L.z_lo = z_min * std::pow(gamma, k);
    if (k == 0) L.z_lo = z_min;
    const double w = s.lateral_max / L.z_lo * (1.0 + 1e-7) + 1e-12;  // widest image window in this layer
    L.u0 = s.amin - w;
    L.v0 = s.bmin - w;
    const double width = (s.amax - s.amin) + 2.0 * w, height = (s.bmax - s.bmin) + 2.0 * w;
    L.cell = kCellOverWindow * w;
    double cells = (width / L.cell + 1.0) * (height / L.cell + 1.0);
    if (cells > static_cast<double>(kMaxCellsPerLayer)) L.cell *= std::sqrt(cells / kMaxCellsPerLayer);
    L.inv_cell = 1.0 / L.cell;
    L.nx = static_cast<std::size_t>(width / L.cell) + 1;
    L.ny = static_cast<std::size_t>(height / L.cell) + 1;
    L.base = *total_cells;
    *total_cells += L.nx * L.ny;
  }
  return layers;
}

/// Sorts the kept obstacles into the near list and the (layer, cell) bins.
Bins bin_obstacles(const Points& obs, const std::vector<std::uint32_t>& kept, const RaySplit& s) {
  Bins bins;
  std::vector<std::uint32_t> binned;
  double z_min = std::numeric_limits<double>::infinity();
  for (std::uint32_t j : kept) {
    if (obs[j].z() < kNearZ) { bins.near.push_back(j); continue; }
    binned.push_back(j);
    z_min = std::min(z_min, obs[j].z());
  }
  if (binned.empty()) return bins;
  std::size_t total_cells = 0;
  bins.layers = make_layers(s, z_min, &total_cells);
  const std::vector<Layer>& layers = bins.layers;
  // The layer of depth z: the last whose Z_k <= z (layer 0 below Z_0). A search over the few
  // ascending Z_k, not a log per obstacle (that log was 40 us of the 5x frame's serial time).
  std::vector<double> z_los(layers.size());
  for (std::size_t k = 0; k < layers.size(); ++k) z_los[k] = layers[k].z_lo;
  auto layer_of = [&](double z) {
    return static_cast<std::size_t>(std::upper_bound(z_los.begin() + 1, z_los.end(), z) - z_los.begin()) - 1;
  };
  auto clamp_index = [](double t, std::size_t n) -> std::size_t {
    if (!(t > 0.0)) return 0;
    if (t >= static_cast<double>(n - 1)) return n - 1;
    return static_cast<std::size_t>(t);
  };
  std::vector<std::uint32_t> cell_of(binned.size());
  std::vector<std::uint32_t>& cell_start = bins.cell_start;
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
  bins.sx.assign(binned.size() + kChunk, 0.0); bins.sy.assign(binned.size() + kChunk, 0.0); bins.sz.assign(binned.size() + kChunk, 0.0);
  for (std::size_t q = 0; q < binned.size(); ++q) {  // stable: ascending j within a cell
    const std::uint32_t at = fill[cell_of[q]]++;
    const Eigen::Vector3d& p = obs[binned[q]];
    bins.sx[at] = p.x(); bins.sy[at] = p.y(); bins.sz[at] = p.z();
  }
  return bins;
}

/// The runs [b, e) of binned obstacles a regular ray's windows meet, layer by layer in front of
/// p_i. An obstacle's cell is floor((u - u0) inv_cell), monotonic in u, so every obstacle whose u
/// lies in the window's [a - w, a + w] is in the rows' ranges.
void collect_runs(const FrustumRay& f, const Bins& bins, Batch& buf) {
  buf.runs.clear();
  for (const Layer& L : bins.layers) {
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
      const std::uint32_t b = bins.cell_start[row + static_cast<std::size_t>(rx0)];
      const std::uint32_t e = bins.cell_start[row + static_cast<std::size_t>(rx1) + 1];
      if (e > b) buf.runs.emplace_back(b, e);
    }
  }
}

}  // namespace

const Kernels kBaselineKernels{SimdPath::baseline, nullptr, weights_baseline, cull_baseline, count_valid_baseline};

UnveilResult run_frustum(const std::vector<Ray>& rays, const Points& obs, const ControlParams& params, int threads) {
  const Kernels& kern = active_kernels();  // throws for a bad UNVEIL_SIMD before any work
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
    m = count_valid(obs, kern);
    return done();
  }
  const double reach = reach_distance(params);
  const RaySplit split = split_rays(rays, reach);
  std::vector<std::uint32_t> kept;
  if (split.regular.empty()) m = count_valid(obs, kern);
  else kept = cull_obstacles(obs, split, reach, kern, threads, &m);
  if (m == 0) return done();
  const Bins bins = bin_obstacles(obs, kept, split);

  const long nr = static_cast<long>(split.regular.size());
  const KernelConsts kc(params);
  const long no = static_cast<long>(split.odd.size());
  // Counted only for UNVEIL_PRUNE_STATS: an atomic written per chunk shares a cache line with
  // this call's locals, which the helper reads for every ray.
  const bool stats = std::getenv("UNVEIL_PRUNE_STATS") != nullptr;
  std::atomic<std::size_t> tested_total{0};
  // The regular rays, then the odd ones, in chunks of 8 (see parallel_internal.hpp). A ray's sums
  // are kept in a local and stored once: neighbouring rays' FactoredAcc share cache lines, and
  // the two threads' chunks meet there.
  parallel_chunks(nr + no, 8, threads, [&](long q0, long q1) {
    static thread_local Batch buf;  // the scratch of this thread, kept from call to call
    std::size_t tested = 0;
    for (long q = q0; q < std::min(q1, nr); ++q) {
      const std::uint32_t i = split.regular[static_cast<std::size_t>(q)];
      FactoredAcc a;
      collect_runs(split.fr[i], bins, buf);  // the ray's runs, then the vector passes over them
      tested += evaluate(rays[i], bins.sx.data(), bins.sy.data(), bins.sz.data(), params, kc, kern, buf, a);
      for (std::uint32_t j : bins.near) {
        const Eigen::Vector3d& p_o = obs[j];
        add_pair_fast(rays[i], p_o.x(), p_o.y(), p_o.z(), params, kc, a);
      }
      facc[i] = a;
    }
    for (long q = std::max(q0, nr); q < q1; ++q) {
      const std::uint32_t i = split.odd[static_cast<std::size_t>(q - nr)];
      FactoredAcc a;
      for (const Eigen::Vector3d& p_o : obs) add_pair_fast(rays[i], p_o.x(), p_o.y(), p_o.z(), params, kc, a);
      facc[i] = a;
    }
    if (stats) tested_total.fetch_add(tested, std::memory_order_relaxed);
  });
  if (stats)
    std::fprintf(stderr, "frustum: %zu rays (%zu odd), %zu obstacles kept of %zu (%zu near), %zu layers, %zu cells, %zu candidates tested\n",
                 rays.size(), split.odd.size(), kept.size(), m, bins.near.size(), bins.layers.size(),
                 bins.cell_start.empty() ? std::size_t{0} : bins.cell_start.size() - 1, tested_total.load());
  return done();
}


}  // namespace unveil::prune_detail
