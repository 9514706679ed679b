// Work sharing for the per-frame kernels (the frustum method, classify_frame) that degrades
// gracefully beside busy processes.
//
// Why not an OpenMP parallel region: libgomp's threads spin at the join barrier and between
// regions (GOMP_SPINCOUNT, 300000 pauses by default: milliseconds on this class of CPU). When
// another process holds one of the two cores, a 2-thread region waits at its join for a thread
// that has not even started, and a spinning thread takes the time slice the late one needs: a
// 1 ms stage took 8-24 ms (4 ms scheduler ticks). OMP_WAIT_POLICY=passive cures that, but libgomp
// reads it once, in its own constructor, which runs before any code of this library, so a library
// cannot set it; and passive costs a futex wake-up per region when idle.
//
// Here instead the calling thread and up to threads - 1 helper threads take chunks [b, e) of
// [0, n) from one atomic counter, and the call returns once every chunk is done: the caller waits
// only for chunks a helper has taken and not finished, never for a helper that has not started
// (that one, when it runs, finds the job closed and goes back to waiting). Beside a busy process
// the caller thus does the work alone, at about its 1-thread speed. Idle, a helper spins for
// kSpinMicros after each job (a frame's jobs follow each other within that time, as do the frames
// of a tight loop), then blocks on a condition variable, so that it costs nothing between frames
// of a real camera; the wake-up then costs one notify. The spin yields its core every 64 pauses:
// beside a busy process the scheduler may put the helper on the caller's core, and a helper that
// only paused would hold the caller off that core for the whole spin, after every job.
#pragma once
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>

#if defined(__x86_64__)
#include <immintrin.h>  // _mm_pause
#endif

namespace unveil::parallel_detail {

inline void cpu_relax() {
#if defined(__x86_64__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

/// The helper threads (created on first use, up to the most ever asked for; never destroyed: they
/// block while idle, and the process's exit ends them).
class ChunkPool {
 public:
  static constexpr int kSpinMicros = 200;  ///< a helper's spin after a job before it blocks

  static ChunkPool& instance() {
    static ChunkPool* pool = new ChunkPool;  // leaked on purpose: no join at exit
    return *pool;
  }

  /// body(b, e) over the chunks [b, e) of [0, n), `chunk` long, on the caller and up to
  /// `threads` - 1 helpers, in no particular order. Returns when all are done. A job already
  /// running (another caller, or a body calling this) makes this one run on the caller alone.
  /// An exception from body on the caller is rethrown once the helpers are out of the job; body
  /// must not throw on a helper (std::terminate).
  template <typename F>
  void run(long n, long chunk, int threads, F&& body) {
    chunk = std::max(1L, chunk);
    const int helpers = std::min(threads - 1, static_cast<int>((n + chunk - 1) / chunk) - 1);
    std::unique_lock<std::mutex> busy(run_mutex_, std::defer_lock);
    if (helpers <= 0 || in_job() || !busy.try_lock()) {
      for (long b = 0; b < n; b += chunk) body(b, std::min(n, b + chunk));
      return;
    }
    ensure_helpers(helpers);
    // Publish the job: its fields, then the state (generation, open bit) that helpers acquire.
    n_ = n;
    chunk_ = chunk;
    helpers_wanted_ = helpers;
    ctx_ = &body;
    call_ = [](void* ctx, long b, long e) { (*static_cast<std::remove_reference_t<F>*>(ctx))(b, e); };
    next_.store(0, std::memory_order_relaxed);
    const std::uint64_t open = ((++generation_) << 1) | 1u;
    state_.store(open, std::memory_order_seq_cst);
    if (sleepers_.load(std::memory_order_seq_cst) > 0) {
      { std::lock_guard<std::mutex> lk(wake_mutex_); }
      wake_.notify_all();
    }
    in_job() = true;
    std::exception_ptr error;
    try {
      work();
    } catch (...) {
      error = std::current_exception();
      next_.store(n, std::memory_order_relaxed);  // no more chunks for the helpers either
    }
    in_job() = false;
    // Close: a helper that joins from now on sees the state changed and leaves; wait for the ones
    // that joined before (each on at most one chunk now, as the counter is past n).
    state_.store(open & ~std::uint64_t{1}, std::memory_order_seq_cst);
    for (int spins = 0; inflight_.load(std::memory_order_seq_cst) != 0; ++spins) {
      if (spins < 4096) cpu_relax();
      else std::this_thread::yield();  // the helper was descheduled mid-chunk
    }
    if (error) std::rethrow_exception(error);
  }

 private:
  ChunkPool() = default;

  /// Takes chunks of the current job until none is left.
  void work() {
    const long n = n_, chunk = chunk_;
    for (long b; (b = next_.fetch_add(chunk, std::memory_order_relaxed)) < n;) call_(ctx_, b, std::min(n, b + chunk));
  }

  /// Whether this thread is inside a job (as its caller or a helper).
  static bool& in_job() {
    static thread_local bool inside = false;
    return inside;
  }

  void ensure_helpers(int count) {
    while (static_cast<int>(started_) < count) {
      const int id = static_cast<int>(started_++);
      std::thread([this, id] { helper(id); }).detach();
    }
  }

  void helper(int id) {
    in_job() = true;  // a body that calls run() runs that job alone
    std::uint64_t seen = state_.load(std::memory_order_acquire) >> 1;  // jobs before this thread: not its own
    for (;;) {
      std::uint64_t s = state_.load(std::memory_order_acquire);
      if (!fresh(s, seen)) {
        const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(kSpinMicros);
        int k = 0;
        while (!fresh(s = state_.load(std::memory_order_acquire), seen)) {
          cpu_relax();
          if ((++k & 63) != 0) continue;
          if (std::chrono::steady_clock::now() > until) break;
          // A thread waiting for this core (the caller itself, when the scheduler has put both
          // here beside a busy process) runs now instead of after this spin.
          std::this_thread::yield();
        }
        if (!fresh(s, seen)) {
          std::unique_lock<std::mutex> lk(wake_mutex_);
          sleepers_.fetch_add(1, std::memory_order_seq_cst);
          wake_.wait(lk, [&] { return fresh(s = state_.load(std::memory_order_seq_cst), seen); });
          sleepers_.fetch_sub(1, std::memory_order_seq_cst);
        }
      }
      seen = s >> 1;
      inflight_.fetch_add(1, std::memory_order_seq_cst);
      // Still open: the caller waits for us, and the job's fields are its own. Fewer helpers wanted: skip it.
      if (state_.load(std::memory_order_seq_cst) == s && id < helpers_wanted_) work();
      inflight_.fetch_sub(1, std::memory_order_seq_cst);
    }
  }

  /// An open job this helper has not taken part in yet.
  static bool fresh(std::uint64_t s, std::uint64_t seen) { return (s & 1u) != 0 && (s >> 1) != seen; }

  std::mutex run_mutex_;  ///< one job at a time
  std::atomic<std::uint64_t> state_{0};  ///< generation << 1 | open
  std::uint64_t generation_ = 0;
  std::atomic<long> next_{0};
  std::atomic<int> inflight_{0}, sleepers_{0};
  // The job, written before state_ opens it, read by helpers after they acquire it.
  long n_ = 0, chunk_ = 1;
  int helpers_wanted_ = 0;
  void* ctx_ = nullptr;
  void (*call_)(void*, long, long) = nullptr;
  std::atomic<unsigned> started_{0};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
};

/// body(b, e) over the chunks of [0, n) on `threads` threads (see ChunkPool).
template <typename F>
void parallel_chunks(long n, long chunk, int threads, F&& body) {
  ChunkPool::instance().run(n, chunk, threads, std::forward<F>(body));
}

}  // namespace unveil::parallel_detail
