// unveil bench: times the perception stages, ray pruning and the whole per-frame pipeline on
// rendered vine frames (medians), for the 5x-undersampled and the full-resolution frame.
#include <omp.h>
#include <time.h>
#if defined(__x86_64__)
#include <emmintrin.h>  // _mm_clflush
#endif

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "registry.hpp"
#include "unveil/core/error.hpp"
#include "unveil/bench/bench.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::app {
namespace {

struct Options {
  bool json = false;
  int reps = 50;
  int brute_reps = 50;
  int brute_reps_full = 3;
  std::uint64_t seed = 1;
  double distance = 0.4;
  bool no_scaling = false;
  bool busy = false;
};

/// A thread that spins (as a busy process would) until destroyed: the --busy rows run beside it.
class BusyThread {
 public:
  BusyThread() : worker_([this] {
    volatile std::uint64_t n = 0;
    while (!stop_.load(std::memory_order_relaxed)) n = n + 1;
  }) {}
  ~BusyThread() {
    stop_.store(true, std::memory_order_relaxed);
    worker_.join();
  }
  BusyThread(const BusyThread&) = delete;
  BusyThread& operator=(const BusyThread&) = delete;

 private:
  std::atomic<bool> stop_{false};
  std::thread worker_;
};

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> t) {
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

/// Runs f once, appending its wall time [ms] to t and the calling thread's CPU time to c.
template <typename F>
void time_once(F&& f, std::vector<double>& t, std::vector<double>& c) {
  const double c0 = thread_cpu_ms();
  const auto a = std::chrono::steady_clock::now();
  f();
  const auto b = std::chrono::steady_clock::now();
  c.push_back(thread_cpu_ms() - c0);
  t.push_back(std::chrono::duration<double, std::milli>(b - a).count());
}

/// Median wall time [ms]; `cpu_ms` gets the median CPU time of the calling thread, which on one
/// thread is the work itself, without the waits of a machine shared with other jobs.
template <typename F>
double median_ms(int reps, F&& f, double* cpu_ms = nullptr) {
  std::vector<double> t, c;
  t.reserve(reps);
  f();  // warm-up (page faults, caches, OpenMP pool)
  for (int r = 0; r < reps; ++r) time_once(f, t, c);
  if (cpu_ms) *cpu_ms = median(c);
  return median(t);
}

/// Medians [ms] of a and b timed in turn: each repetition of a is followed by reps_b / reps_a of
/// b, so that the drift of a shared machine's speed (tens of percent over seconds here) affects
/// both alike and their ratio stays meaningful. `cpu_a`, `cpu_b` get the calling thread's CPU times.
template <typename A, typename B>
std::pair<double, double> interleaved_ms(int reps_a, A&& a, int reps_b, B&& b, double* cpu_a, double* cpu_b) {
  std::vector<double> ta, tb, ca, cb;
  a();  // warm-up
  b();
  const int per = std::max(1, reps_b / std::max(1, reps_a));
  for (int r = 0; r < reps_a || static_cast<int>(tb.size()) < reps_b; ++r) {
    if (r < reps_a) time_once(a, ta, ca);
    for (int k = 0; k < per && static_cast<int>(tb.size()) < reps_b; ++k) time_once(b, tb, cb);
  }
  *cpu_a = median(ca);
  *cpu_b = median(cb);
  return {median(ta), median(tb)};
}

/// Medians [ms] of each of fs, timed in rounds, so that the drift of the machine's speed affects
/// all alike and the ratios between them stay meaningful (as in interleaved_ms). A round runs each
/// fs[k] in turn, `block` timed runs of it after one untimed run (warm: its data cached by the run
/// before, as in a repeated run); with `before`, before[k] runs untimed before each timed run of
/// fs[k] instead of that untimed run, e.g. to evict its data (cold).
std::vector<double> round_robin_ms(int reps, const std::vector<std::function<void()>>& fs, int block,
                                   const std::vector<std::function<void()>>& before = {}) {
  std::vector<std::vector<double>> t(fs.size()), c(fs.size());
  while (static_cast<int>(t.back().size()) < reps)
    for (std::size_t k = 0; k < fs.size(); ++k) {
      if (before.empty()) fs[k]();
      for (int q = 0; q < block && static_cast<int>(t[k].size()) < reps; ++q) {
        if (!before.empty()) before[k]();
        time_once(fs[k], t[k], c[k]);
      }
    }
  std::vector<double> out;
  for (const auto& tk : t) out.push_back(median(tk));
  return out;
}

/// One growth row: the 5x pipeline on a frame of `points` pixels (see run()).
struct Growth {
  std::size_t points = 0, pairs = 0;
  double ms = 0.0, ms_cold = 0.0, v_c2_ms = 0.0, read_ms = 0.0;
};

/// The growth rows' cost model: t = a points + b pairs, fitted by least squares on the relative
/// residuals (t - a points - b pairs) / t, so that the small frames count as much as the large ones.
/// Points are what a linear pipeline would grow with, pairs what an exact v_c2 must visit.
struct GrowthFit {
  double ns_per_point = 0.0, ns_per_pair = 0.0;
  double max_rel_residual = 0.0;  ///< the largest |a points + b pairs - t| / t over the rows
};
/// The fit of the rows' time `ms` (Growth::ms warm, Growth::ms_cold cold).
GrowthFit fit_growth(const std::vector<Growth>& rows, double Growth::*ms) {
  Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
  Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
  auto column = [&](const Growth& g) {  // one equation: column . (a, b) = 1
    return Eigen::Vector2d(static_cast<double>(g.points) / (g.*ms), static_cast<double>(g.pairs) / (g.*ms));
  };
  for (const Growth& g : rows) {
    const Eigen::Vector2d c = column(g);
    normal += c * c.transpose();
    rhs += c;
  }
  const Eigen::Vector2d ab = normal.ldlt().solve(rhs);
  GrowthFit f;
  f.ns_per_point = 1e6 * ab.x();  // ms per point -> ns
  f.ns_per_pair = 1e6 * ab.y();
  for (const Growth& g : rows) f.max_rel_residual = std::max(f.max_rel_residual, std::abs(column(g).dot(ab) - 1.0));
  return f;
}

struct Row {
  std::string what;
  std::string points;
  double ms_1t = 0.0, ms_2t = 0.0, cpu_1t = 0.0;
  double ms_1t_busy = 0.0, ms_2t_busy = 0.0;  ///< --busy: beside a busy thread
  int reps = 0;
  std::function<void()> f = nullptr;  ///< the timed work, for the --busy pass
};

/// Whether the cost model fits the growth rows: the worst relative residual within this.
constexpr double kFitTolerance = 0.10;

/// The rendered frame and the intermediate clouds that the rows time, prepared once.
struct BenchInputs {
  ControlParams control;
  SegmentParams seg;
  BenchFrame frame;
  Cloud under, labeled5, labeled_full;
  LabeledPoints pts5, pts_full;
};

BenchInputs prepare_inputs(const Options& o) {
  BenchInputs in;
  std::cerr << "unveil bench: rendering vine frames...\n";
  in.frame = render_occluded_frame(o.seed, o.distance, 1.0);
  in.under = undersample(in.frame.full, 5);
  in.labeled5 = segment(in.under, in.seg);
  in.pts5 = split_by_label(in.labeled5);
  in.labeled_full = segment(drop_invalid(in.frame.full), in.seg);
  in.pts_full = split_by_label(in.labeled_full);
  return in;
}

/// The timed rows and the results that the summary reports beside them. The rows' functions refer
/// to these results, so the object outlives the --busy pass that runs them again.
struct StageResults {
  std::vector<Row> rows;
  UnveilResult r5, r5_brute, rfull, rfull_brute;
  Row brute5, fr5, kd5, pipe5, read5, frf, brutef, pipef;
  volatile double floor_sink = 0.0;
};

/// Times f on 1 and 2 threads (medians of reps), appends the row to rows and returns it.
template <typename F>
Row time_row(std::vector<Row>& rows, const std::string& what, const std::string& points, int reps, F&& f) {
  Row r{what, points};
  r.reps = reps;
  r.f = [f] { f(); };
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    if (t == 1) r.ms_1t = median_ms(reps, f, &r.cpu_1t);
    else r.ms_2t = median_ms(reps, f);
  }
  std::cerr << "  " << what << ": " << r.ms_1t << " ms (1 thread), " << r.ms_2t << " ms (2 threads)\n";
  rows.push_back(r);
  return r;
}

/// Brute force and frustum v_c2 on the 5x frame, whose ratio is a target, timed in turn
/// (interleaved_ms); the brute row is appended, the frustum row is returned for its place later.
void time_brute_and_frustum_5x(const Options& o, const BenchInputs& in, StageResults& s) {
  const std::string nm5 = "n " + std::to_string(in.pts5.ooi.size()) + ", m " + std::to_string(in.pts5.obstacles.size());
  s.brute5 = Row{"v_c2 brute (5x)", nm5};
  s.fr5 = Row{"v_c2 frustum (5x)", nm5};
  s.brute5.reps = o.brute_reps;
  s.brute5.f = [&] { s.r5_brute = unveil_velocity_pruned(in.pts5.ooi, in.pts5.obstacles, in.control, PruneMethod::brute); };
  s.fr5.reps = o.reps;
  s.fr5.f = [&] { s.r5 = unveil_velocity_pruned(in.pts5.ooi, in.pts5.obstacles, in.control, PruneMethod::frustum); };
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    double cb = 0.0, cf = 0.0;
    const auto [b, f] = interleaved_ms(o.brute_reps, s.brute5.f, o.reps, s.fr5.f, &cb, &cf);
    (t == 1 ? s.brute5.ms_1t : s.brute5.ms_2t) = b;
    (t == 1 ? s.fr5.ms_1t : s.fr5.ms_2t) = f;
    if (t == 1) { s.brute5.cpu_1t = cb; s.fr5.cpu_1t = cf; }
  }
  s.rows.push_back(s.brute5);
  std::cerr << "  v_c2 brute (5x): " << s.brute5.ms_1t << " ms (1 thread), " << s.brute5.ms_2t << " ms (2 threads)\n";
}

/// The rows of the table, in their order: the 5x stages, v_c2 by method, the 5x pipeline and its
/// memory floor, then the full-resolution frame.
void time_stages(const Options& o, const BenchInputs& in, StageResults& s) {
  const Cloud& full = in.frame.full;
  const Cloud& under = in.under;
  const SegmentParams& seg = in.seg;
  const ControlParams& control = in.control;
  const LabeledPoints& pts5 = in.pts5;
  const LabeledPoints& pts_full = in.pts_full;
  const std::string nfull = std::to_string(full.size()), n5 = std::to_string(under.size());
  time_row(s.rows, "undersample --every 5", nfull + " -> " + n5, o.reps, [&] { return undersample(full, 5).size(); });
  time_row(s.rows, "segment (5x)", n5, o.reps, [&] { return segment(under, seg).size(); });
  time_row(s.rows, "split by label (5x)", n5, o.reps, [&] { return split_by_label(in.labeled5).ooi.size(); });
  time_row(s.rows, "crop --max-range 1 (5x)", n5, o.reps, [&] { return crop(under, 1.0).size(); });
  time_row(s.rows, "voxel --leaf 0.005 (5x)", n5, std::max(5, o.reps / 5), [&] { return voxel(under, 0.005).size(); });
  time_brute_and_frustum_5x(o, in, s);
  s.kd5 = time_row(s.rows, "v_c2 kdtree (5x)", s.fr5.points, o.reps, [&] {
    return unveil_velocity_pruned(pts5.ooi, pts5.obstacles, control, PruneMethod::kdtree).pairs;
  });
  s.rows.push_back(s.fr5);
  std::cerr << "  v_c2 frustum (5x): " << s.fr5.ms_1t << " ms (1 thread), " << s.fr5.ms_2t << " ms (2 threads)\n";
  if (s.r5.pairs != s.r5_brute.pairs) throw Error("frustum and brute force disagree on the pairs (5x)");
  s.pipe5 = time_row(s.rows, "pipeline 5x: undersample, segment, prune, v_c2", nfull, o.reps, [&] {
    return frame_pipeline(full, in.frame.p_r, 5, seg, control).pairs;
  });
  // The front end's memory floor: a plain read of the bytes it must read (every 5th point).
  s.read5 = time_row(s.rows, "read every 5th point (memory floor)", nfull + " -> " + n5, o.reps, [&] {
    s.floor_sink = s.floor_sink + read_every_point(full, 5);
  });
  const std::string nmf = "n " + std::to_string(pts_full.ooi.size()) + ", m " + std::to_string(pts_full.obstacles.size());
  time_row(s.rows, "segment (full)", std::to_string(in.labeled_full.size()), o.reps, [&] { return segment(full, seg).size(); });
  s.frf = time_row(s.rows, "v_c2 frustum (full)", nmf, o.reps, [&] {
    s.rfull = unveil_velocity_pruned(pts_full.ooi, pts_full.obstacles, control, PruneMethod::frustum);
  });
  s.brutef = Row{"v_c2 brute (full)", nmf};
  if (o.brute_reps_full > 0) {
    s.brutef = time_row(s.rows, "v_c2 brute (full)", nmf, o.brute_reps_full, [&] {
      s.rfull_brute = unveil_velocity_pruned(pts_full.ooi, pts_full.obstacles, control, PruneMethod::brute);
    });
    if (s.rfull.pairs != s.rfull_brute.pairs) throw Error("frustum and brute force disagree on the pairs (full)");
  }
  s.pipef = time_row(s.rows, "pipeline full: segment, prune, v_c2", nfull, o.reps, [&] {
    return frame_pipeline(full, in.frame.p_r, 1, seg, control).pairs;
  });
}

/// --busy: the worst ratios over the rows of 2 threads busy to 1 thread busy and to 1 thread idle.
struct BusyRatios {
  double worst = 0.0, worst_vs_idle = 0.0;
};

/// --busy: the rows again, on 1 and on 2 threads, beside a thread of this process that spins
/// (as a busy process would) on one of the cores; it stops when these rows are done.
BusyRatios time_beside_busy_thread(std::vector<Row>& rows) {
  BusyRatios b;
  std::cerr << "unveil bench: the rows again beside a busy thread...\n";
  const BusyThread spinner;
  for (Row& r : rows) {
    if (!r.f || r.reps < 1) continue;
    omp_set_num_threads(1);
    r.ms_1t_busy = median_ms(r.reps, r.f);
    omp_set_num_threads(2);
    r.ms_2t_busy = median_ms(r.reps, r.f);
    b.worst = std::max(b.worst, r.ms_2t_busy / r.ms_1t_busy);
    b.worst_vs_idle = std::max(b.worst_vs_idle, r.ms_2t_busy / r.ms_1t);
    std::cerr << "  " << r.what << " beside a busy thread: " << r.ms_1t_busy << " ms (1 thread), " << r.ms_2t_busy
              << " ms (2 threads)\n";
  }
  return b;
}

/// The growth measurement: one row per frame size, the JSON rows and the cost model's fits.
struct Scaling {
  nlohmann::json json = nlohmann::json::array();
  std::vector<Growth> growth;
  GrowthFit fit_warm, fit_cold;
};

/// The timed work of each growth frame (see time_growth).
struct GrowthWork {
  std::vector<std::function<void()>> pipeline, flush, v_c2, read;
};

/// The work to time on each frame: the 5x pipeline, the eviction of the frame's cache lines
/// (clflush on x86-64; elsewhere a read of `flush_buf`), the frustum v_c2 into v_c2_out[k] and
/// the read of every 5th point. The functions refer to the arguments, which must outlive them.
GrowthWork growth_work(const BenchInputs& in, const std::vector<BenchFrame>& frames,
                       const std::vector<LabeledPoints>& classified, std::vector<UnveilResult>& v_c2_out,
                       [[maybe_unused]] const std::vector<std::uint64_t>& flush_buf,
                       [[maybe_unused]] volatile std::uint64_t& flush_sink, volatile double& read_sink) {
  const std::size_t nf = frames.size();
  GrowthWork w{std::vector<std::function<void()>>(nf), std::vector<std::function<void()>>(nf),
               std::vector<std::function<void()>>(nf), std::vector<std::function<void()>>(nf)};
  for (std::size_t k = 0; k < nf; ++k) {
    const BenchFrame& bf = frames[k];
    const LabeledPoints& pts = classified[k];
    w.pipeline[k] = [&] { frame_pipeline(bf.full, bf.p_r, 5, in.seg, in.control); };
    w.flush[k] = [&] {
#if defined(__x86_64__)
      const char* p = reinterpret_cast<const char*>(bf.full.points.data());
      const std::size_t bytes = bf.full.points.size() * sizeof(Point);
      for (std::size_t off = 0; off < bytes; off += 64) _mm_clflush(p + off);
      _mm_mfence();
#else
      std::uint64_t acc = 0;
      for (std::size_t q = 0; q < flush_buf.size(); q += 8) acc += flush_buf[q];  // one read per 64-byte line
      flush_sink = flush_sink + acc;
#endif
    };
    UnveilResult& out = v_c2_out[k];
    w.v_c2[k] = [&] { out = unveil_velocity_pruned(pts.ooi, pts.obstacles, in.control, PruneMethod::frustum); };
    w.read[k] = [&] { read_sink = read_sink + read_every_point(bf.full, 5); };
  }
  return w;
}

// Growth: the 5x pipeline on frames rendered at 1/4 .. 4 times the pixel count (the same field
// of view, denser). The five frames are timed in rounds (round_robin_ms), so that their ratios to
// the 1x frame do not carry the machine's drift between one frame's runs and the next's.
// Warm: runs of the same frame in a row (blocks of 10), as in the rows above; a 1x frame
// (29 MB) stays in this machine's last-level cache and a 4x one (118 MB) does not. Cold: the
// frame's cache lines evicted before each run (clflush on x86-64; elsewhere by reading a 256 MB
// buffer), so that it is read from memory, as a new camera frame would be. Beside them, the v_c2
// part (frustum) and the memory floor: a read of the bytes the front end must read (every 5th
// point), each warm.
Scaling time_growth(const Options& o, const BenchInputs& in) {
  Scaling sc;
  omp_set_num_threads(2);
#if !defined(__x86_64__)
  const std::vector<std::uint64_t> flush_buf((256u << 20) / sizeof(std::uint64_t), 1);  // evicts everything: pessimistic
#else
  const std::vector<std::uint64_t> flush_buf;
#endif
  volatile std::uint64_t flush_sink = 0;
  const std::vector<double> factors = {0.25, 0.5, 1.0, 2.0, 4.0};
  std::vector<BenchFrame> frames;
  std::vector<LabeledPoints> classified;
  for (double f : factors) {
    frames.push_back(f == 1.0 ? in.frame : render_bench_frame(in.frame.seed, o.distance, std::sqrt(f)));
    classified.push_back(classify_frame(frames.back().full, 5, in.seg));
  }
  const std::size_t nf = frames.size();
  std::vector<UnveilResult> v_c2_out(nf);  // the pipeline's v_c2 part: its n, m and pairs are the pipeline's
  volatile double read_sink = 0.0;
  const GrowthWork w = growth_work(in, frames, classified, v_c2_out, flush_buf, flush_sink, read_sink);
  constexpr int kBlock = 10;  // warm: 10 runs of a frame in a row, then the next frame
  const std::vector<double> warm = round_robin_ms(o.reps, w.pipeline, kBlock);
  const std::vector<double> cold = round_robin_ms(o.reps, w.pipeline, 1, w.flush);
  const std::vector<double> v_c2_ms = round_robin_ms(o.reps, w.v_c2, kBlock);
  const std::vector<double> read_ms = round_robin_ms(o.reps, w.read, kBlock);
  for (std::size_t k = 0; k < nf; ++k) {
    Growth g;
    g.points = frames[k].full.size();
    g.ms = warm[k];
    g.ms_cold = cold[k];
    g.v_c2_ms = v_c2_ms[k];
    g.read_ms = read_ms[k];
    const UnveilResult& out = v_c2_out[k];
    g.pairs = out.pairs;
    sc.json.push_back({{"points", g.points}, {"ms", g.ms}, {"ms_cold", g.ms_cold}, {"v_c2_ms", g.v_c2_ms},
                       {"read_ms", g.read_ms}, {"n", out.n}, {"m", out.m}, {"pairs", out.pairs}});
    sc.growth.push_back(g);
    std::cerr << "  scaling x" << factors[k] << ": " << g.points << " points, " << g.ms << " ms (cold " << g.ms_cold
              << "), v_c2 " << g.v_c2_ms << " ms, read " << g.read_ms << " ms, pairs " << out.pairs << "\n";
  }
  sc.fit_warm = fit_growth(sc.growth, &Growth::ms);
  sc.fit_cold = fit_growth(sc.growth, &Growth::ms_cold);
  return sc;
}

nlohmann::json bench_json(const Options& o, const BenchInputs& in, SimdPath simd, const StageResults& s,
                          const BusyRatios& busy, const Scaling& sc) {
  const Cloud& full = in.frame.full;
  nlohmann::json j;
  j["frame"] = {{"seed", in.frame.seed}, {"width", full.width}, {"height", full.height},
                {"stalk_distance_m", in.frame.stalk_distance_m}, {"visible_fraction", in.frame.visible_fraction}};
  j["simd"] = to_string(simd);
  j["reps"] = o.reps;
  j["brute_reps"] = o.brute_reps;
  j["pipeline_ms_5x_1t"] = s.pipe5.ms_1t;
  j["pipeline_ms_5x_2t"] = s.pipe5.ms_2t;
  j["pipeline_ms_full_1t"] = s.pipef.ms_1t;
  j["pipeline_ms_full_2t"] = s.pipef.ms_2t;
  j["read_ms_5x_1t"] = s.read5.ms_1t;
  j["read_ms_5x_2t"] = s.read5.ms_2t;
  j["pipeline_over_read_5x_1t"] = s.pipe5.ms_1t / s.read5.ms_1t;
  j["pipeline_over_read_5x_2t"] = s.pipe5.ms_2t / s.read5.ms_2t;
  j["brute_over_pruned_5x_1t"] = s.brute5.ms_1t / s.fr5.ms_1t;
  if (o.busy) {
    j["busy_worst_2t_over_1t"] = busy.worst;
    j["busy_worst_2t_over_idle_1t"] = busy.worst_vs_idle;
  }
  j["brute_ms_5x"] = s.brute5.ms_2t;
  j["pruned_ms_5x"] = s.fr5.ms_2t;
  j["brute_over_pruned_5x"] = s.brute5.ms_2t / s.fr5.ms_2t;
  j["brute_ms_5x_1t"] = s.brute5.ms_1t;
  j["pruned_ms_5x_1t"] = s.fr5.ms_1t;
  j["kdtree_ms_5x"] = s.kd5.ms_2t;
  j["n_5x"] = s.r5.n;
  j["m_5x"] = s.r5.m;
  j["pairs_5x"] = s.r5.pairs;
  j["brute_ms_full"] = s.brutef.ms_2t;
  j["pruned_ms_full"] = s.frf.ms_2t;
  j["n_full"] = s.rfull.n;
  j["m_full"] = s.rfull.m;
  j["pairs_full"] = s.rfull.pairs;
  j["scaling"] = sc.json;
  if (!sc.growth.empty()) {
    auto fit_json = [](const GrowthFit& f) {
      return nlohmann::json{{"ns_per_point", f.ns_per_point}, {"ns_per_pair", f.ns_per_pair},
                            {"max_rel_residual", f.max_rel_residual}, {"fits", f.max_rel_residual <= kFitTolerance}};
    };
    j["growth_fit"] = {{"warm", fit_json(sc.fit_warm)}, {"cold", fit_json(sc.fit_cold)}};
  }
  nlohmann::json stages = nlohmann::json::array();
  for (const Row& r : s.rows) {
    nlohmann::json row{{"what", r.what}, {"points", r.points}, {"ms_1t", r.ms_1t}, {"ms_2t", r.ms_2t}, {"cpu_ms_1t", r.cpu_1t}};
    if (o.busy) {
      row["ms_1t_busy"] = r.ms_1t_busy;
      row["ms_2t_busy"] = r.ms_2t_busy;
    }
    stages.push_back(row);
  }
  j["pipeline_cpu_ms_5x_1t"] = s.pipe5.cpu_1t;
  j["pruned_cpu_ms_5x_1t"] = s.fr5.cpu_1t;
  j["brute_cpu_ms_5x_1t"] = s.brute5.cpu_1t;
  j["stages"] = stages;
  return j;
}

void print_stage_table(const Options& o, const BenchInputs& in, SimdPath simd, const StageResults& s,
                       const BusyRatios& busy) {
  const Cloud& full = in.frame.full;
  std::printf("unveil bench: vine scene seed %llu, %ux%u frame, stalk at %.2f m, %.0f %% of it visible; medians of %d "
              "runs (brute force: %d on 5x, %d on full)\n",
              static_cast<unsigned long long>(in.frame.seed), full.width, full.height, in.frame.stalk_distance_m,
              100.0 * in.frame.visible_fraction, o.reps, o.brute_reps, o.brute_reps_full);
  std::printf("frustum kernel: %s (UNVEIL_SIMD=auto|avx512|avx2|baseline picks it)\n", to_string(simd).c_str());
  std::printf("| %-48s | %-26s | %10s | %10s | %12s |", "step", "points", "1 thread", "2 threads", "1 thread CPU");
  if (o.busy) std::printf(" %10s | %10s | %9s |", "1t busy", "2t busy", "2t / 1t");
  std::printf("\n|%s|%s|%s|%s|%s|", std::string(50, '-').c_str(), std::string(28, '-').c_str(),
              std::string(12, '-').c_str(), std::string(12, '-').c_str(), std::string(14, '-').c_str());
  if (o.busy) std::printf("%s|%s|%s|", std::string(12, '-').c_str(), std::string(12, '-').c_str(), std::string(11, '-').c_str());
  std::printf("\n");
  for (const Row& r : s.rows) {
    if (r.ms_1t == 0.0 && r.ms_2t == 0.0) continue;
    std::printf("| %-48s | %-26s | %7.3f ms | %7.3f ms | %9.3f ms |", r.what.c_str(), r.points.c_str(), r.ms_1t,
                r.ms_2t, r.cpu_1t);
    if (o.busy) std::printf(" %7.3f ms | %7.3f ms | %8.2fx |", r.ms_1t_busy, r.ms_2t_busy, r.ms_2t_busy / r.ms_1t_busy);
    std::printf("\n");
  }
  if (o.busy)
    std::printf("\nbeside a busy thread, the worst 2-thread row is %.2fx its 1-thread time beside it (%.2fx the idle "
                "1-thread time)\n", busy.worst, busy.worst_vs_idle);
  std::printf("\npairs: 5x %zu (brute %zu), full %zu; brute / frustum on 5x: %.0fx (1 thread), %.0fx (2 threads)\n",
              s.r5.pairs, s.r5_brute.pairs, s.rfull.pairs, s.brute5.ms_1t / s.fr5.ms_1t, s.brute5.ms_2t / s.fr5.ms_2t);
  std::printf("5x pipeline / read of every 5th point (memory floor), warm: %.2fx (1 thread), %.2fx (2 threads)\n",
              s.pipe5.ms_1t / s.read5.ms_1t, s.pipe5.ms_2t / s.read5.ms_2t);
}

void print_growth_table(const Scaling& sc) {
  const std::vector<Growth>& growth = sc.growth;
  const GrowthFit& fit_warm = sc.fit_warm;
  const GrowthFit& fit_cold = sc.fit_cold;
  std::printf("\n5x pipeline on 2 threads, the five frames timed in rounds; warm: 10 runs of a frame in a row; cold: the "
              "frame evicted from the caches before each run; v_c2 and the read of every 5th point warm\n");
  std::printf("| %-16s | %8s | %8s | %10s | %6s | %10s | %6s | %10s | %6s | %10s | %6s |\n", "frame of", "points",
              "pairs", "warm", "vs 1x", "cold", "vs 1x", "v_c2", "vs 1x", "read", "vs 1x");
  std::printf("|%s|%s|%s|%s|%s|%s|%s|%s|%s|%s|%s|\n", std::string(18, '-').c_str(), std::string(10, '-').c_str(),
              std::string(10, '-').c_str(), std::string(12, '-').c_str(), std::string(8, '-').c_str(),
              std::string(12, '-').c_str(), std::string(8, '-').c_str(), std::string(12, '-').c_str(),
              std::string(8, '-').c_str(), std::string(12, '-').c_str(), std::string(8, '-').c_str());
  const char* names[] = {"1/4 x 1280x720", "1/2 x", "1 x (1280x720)", "2 x", "4 x"};
  const Growth& one = growth[2];
  for (std::size_t k = 0; k < growth.size(); ++k) {
    const Growth& g = growth[k];
    std::printf("| %-16s | %8zu | %8zu | %7.3f ms | %5.2fx | %7.3f ms | %5.2fx | %7.3f ms | %5.2fx | %7.3f ms | %5.2fx |\n",
                names[k], g.points, g.pairs, g.ms, g.ms / one.ms, g.ms_cold, g.ms_cold / one.ms_cold, g.v_c2_ms,
                g.v_c2_ms / one.v_c2_ms, g.read_ms, g.read_ms / one.read_ms);
  }
  const Growth& four = growth.back();
  auto fits = [](const GrowthFit& f) { return f.max_rel_residual <= kFitTolerance ? "fits" : "does not fit"; };
  std::printf("\ncost model t = a points + b pairs, least squares over the five frames (relative residuals):\n"
              "  warm %.3f ns a point + %.3f ns a pair (worst residual %.1f %%: %s the five rows within %.0f %%)\n"
              "  cold %.3f ns a point + %.3f ns a pair (worst residual %.1f %%: %s the five rows within %.0f %%)\n"
              "from 1x to 4x the points grow %.2fx, the pairs %.2fx\n",
              fit_warm.ns_per_point, fit_warm.ns_per_pair, 100.0 * fit_warm.max_rel_residual, fits(fit_warm),
              100.0 * kFitTolerance, fit_cold.ns_per_point, fit_cold.ns_per_pair, 100.0 * fit_cold.max_rel_residual,
              fits(fit_cold), 100.0 * kFitTolerance,
              static_cast<double>(four.points) / static_cast<double>(one.points),
              static_cast<double>(four.pairs) / static_cast<double>(one.pairs));
}

int run(const Options& o) {
  if (o.reps < 1 || o.brute_reps < 1 || o.brute_reps_full < 0) throw Error("--reps and --brute-reps must be >= 1");
  if (!(o.distance >= 0.3 && o.distance <= 0.5)) throw Error("--distance must be in [0.3, 0.5] m");
  const SimdPath simd = simd_path();  // a bad UNVEIL_SIMD fails here, before any work
  const BenchInputs in = prepare_inputs(o);
  StageResults stages;
  time_stages(o, in, stages);
  const BusyRatios busy = o.busy ? time_beside_busy_thread(stages.rows) : BusyRatios{};
  const Scaling scaling = o.no_scaling ? Scaling{} : time_growth(o, in);
  if (o.json) {
    std::cout << bench_json(o, in, simd, stages, busy, scaling).dump() << std::endl;
    return 0;
  }
  print_stage_table(o, in, simd, stages, busy);
  if (!scaling.growth.empty()) print_growth_table(scaling);
  return 0;
}

const Registrar reg("bench",
                    "Times the perception stages, ray pruning and the per-frame pipeline on rendered vine frames "
                    "(medians; 1 and 2 threads)",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_flag("--json", o->json, "print one JSON object instead of the table");
                      sub.add_option("--reps", o->reps, "repetitions per median");
                      sub.add_option("--brute-reps", o->brute_reps, "repetitions of brute-force v_c2 on the 5x frame");
                      sub.add_option("--brute-reps-full", o->brute_reps_full,
                                     "repetitions of brute-force v_c2 on the full frame (0: skip; it takes seconds)");
                      sub.add_option("--seed", o->seed, "first vine scene seed tried (a partly occluded stalk is searched from it)");
                      sub.add_option("--distance", o->distance, "camera to stalk distance [m], 0.3-0.5");
                      sub.add_flag("--busy", o->busy,
                                   "time the rows again, on 1 and 2 threads, beside a busy thread of this process "
                                   "(it stops when they are done)");
                      sub.add_flag("--no-scaling", o->no_scaling, "skip the growth measurement (1/4 .. 4x points; warm, cold, v_c2, memory read and the points + pairs cost model)");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
