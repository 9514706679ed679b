/// @file
/// Ray pruning for v_c2, eq. (9)-(11). An obstacle point p_o contributes to the ray camera -> p_i
/// only if its projection s = d'p_o (d = p_i/|p_i|) lies in (0, |p_i|) and its distance to the ray
/// |p_o - s d| is below d_c + d_0 (then r_hat = distance - d_c < d_0, eq. (6)-(7)). The pruned
/// methods find a superset of those pairs with an index, then evaluate every surviving candidate
/// with pair_terms() (eq. (5)-(9)), so they find exactly the brute-force pairs; w_i, eq. (10), sums
/// a ray's pairs in the order the index yields them, and v_c2, eq. (11), sums the rays in input
/// order (within ~1e-15 relative of brute force; brute is bit-identical to the oracle).
///
/// Methods:
/// - brute:   every (i, j) pair, the rays shared by the work pool; a cheap exact pre-test skips pair_terms for
///            pairs that are obviously out of range. Same arithmetic and order as
///            unveil_velocity_brute(), so bit-identical to it.
/// - kdtree:  a FLANN KD-tree (pcl::KdTreeFLANN) over all obstacles; each segment 0 -> p_i is
///            covered by balls of radius sqrt(R^2 + (h/2)^2) centred every h along it.
/// - frustum: perspective bins. A point within distance R of the line through the camera and p_i
///            has, at its own depth z_o, a lateral offset |(x_o - a z_o, y_o - b z_o)| <= R / d_z
///            from the line ((a, b) = p_i's image coordinates x/z, y/z), i.e. an image-plane offset
///            <= R / (d_z z_o). Obstacles are culled against the rays' image bounding box, then
///            bucketed into geometric depth layers [Z_k, gamma Z_k), each with a 2-D grid over the
///            image plane whose cell is a quarter of the layer's window R / (d_z Z_k). A ray visits
///            only the layers in front of p_i and, in each, the cells that meet the disc of that
///            radius around its own image point. The candidates are evaluated in batches: a
///            branch-free pre-test that compacts the candidate pairs into consecutive lanes, then
///            vector loops for sqrt, log and division (glibc's libmvec); decisions that rounding
///            could flip are redone with pair_terms()' own arithmetic. Building is O(m), a query
///            O(candidates). The vector code exists for AVX-512, AVX2 and the baseline instruction
///            set, picked at run time (SimdPath, simd_path()).
#pragma once
#include <string>
#include <vector>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"
#include "unveil/control/unveil.hpp"

namespace unveil {

/// How v_c2 finds the contributing pairs (see the file comment).
enum class PruneMethod { brute, kdtree, frustum };

/// The default of `unveil velocity --prune`: the fastest method measured by `unveil bench`.
constexpr PruneMethod kFastestPrune = PruneMethod::frustum;

/// "brute", "kdtree" or "frustum".
std::string to_string(PruneMethod m);
/// "brute", "kdtree" or "frustum"; throws Error naming `what` and the text otherwise.
PruneMethod parse_prune_method(const std::string& text, const std::string& what = "--prune");
/// Every method, in declaration order.
std::vector<PruneMethod> all_prune_methods();

/// The instruction sets of the frustum kernel's vector code: baseline (x86-64's SSE2, or the
/// target's own elsewhere; the pre-test keeps whole chunks of 8 lanes), avx2 (x86-64-v3: AVX2 +
/// FMA, the candidates compacted through a shuffle table) and avx512 (x86-64-v4, compacted with
/// vcompresspd). All three find the same pairs as the oracle; v_c2 agrees to rounding.
enum class SimdPath { baseline, avx2, avx512 };
/// "baseline", "avx2" or "avx512".
std::string to_string(SimdPath p);
/// The paths in increasing order of width.
std::vector<SimdPath> all_simd_paths();
/// Whether this build and this CPU can run `p` (baseline: always).
bool simd_supported(SimdPath p);
/// The path the frustum kernel takes, read at each call: the environment variable UNVEIL_SIMD =
/// auto (or unset or empty: the widest the CPU supports), avx512, avx2 or baseline. Throws Error
/// (one line) for another value or for a path the CPU or the build lacks.
SimdPath simd_path();

/// v_c2 of eq. (10)-(11) with the chosen pruning method, on `threads` threads (0:
/// omp_get_max_threads(); every method runs on the work pool, which does not wait for a
/// thread that has not started, see lib/src/core/parallel_internal.hpp). Same fields as unveil_velocity_brute(): n, m, pairs, clamp counts.
UnveilResult unveil_velocity_pruned(const Points& ooi, const Points& obstacles, const ControlParams& params,
                                    PruneMethod method = kFastestPrune, int threads = 0);

/// u_c = v_c1 + v_c2, eq. (1), with the pruned v_c2.
ControlOutput control_law_pruned(const Eigen::Vector3d& p_r, const Points& ooi, const Points& obstacles,
                                 const ControlParams& params, PruneMethod method = kFastestPrune, int threads = 0);

}  // namespace unveil
