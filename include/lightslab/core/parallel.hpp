// SPDX-License-Identifier: MIT
/// @file
/// Execution policies (`Serial`, `Parallel`) and the small persistent thread pool behind them.
///
/// `parallel_for(policy, n, fn)` calls fn(begin, end) on disjoint chunks covering [0, n). With
/// `Parallel` the chunks run on the calling thread plus up to `threads - 1` pool workers (the pool
/// has hardware_concurrency() - 1 workers, started on first use); results must not depend on which
/// thread ran a chunk, and in the library they do not: chunking never changes arithmetic. A call
/// made from inside a parallel_for runs serially (no nested parallelism, no deadlock). The first
/// exception thrown by fn is rethrown on the calling thread after all chunks have stopped.
#pragma once

#include <algorithm>
#include <atomic>
#include <concepts>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace lightslab {

/// Run on the calling thread only.
struct Serial {};

/// Run on up to `threads` threads (0: all the pool has, plus the caller), in chunks of `grain`
/// items (0: the library picks).
struct Parallel {
  unsigned threads = 0;
  std::size_t grain = 0;
};

template <class E>
concept ExecutionPolicy = std::same_as<E, Serial> || std::same_as<E, Parallel>;

namespace detail {

inline thread_local bool in_parallel_region = false;

class ThreadPool {
 public:
  explicit ThreadPool(unsigned workers) {
    threads_.reserve(workers);
    for (unsigned i = 0; i < workers; ++i) threads_.emplace_back([this] { worker_loop(); });
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() {
    {
      std::lock_guard lk(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }

  unsigned workers() const noexcept { return static_cast<unsigned>(threads_.size()); }

  /// Calls chunk(i) for every i in [0, chunks), on the caller and up to `helpers` workers.
  template <class F>
  void run(std::size_t chunks, unsigned helpers, F&& chunk) {
    helpers = std::min<unsigned>(helpers, workers());
    if (chunks < 2 || helpers == 0 || in_parallel_region) {
      for (std::size_t i = 0; i < chunks; ++i) chunk(i);
      return;
    }
    helpers = static_cast<unsigned>(std::min<std::size_t>(helpers, chunks - 1));
    std::lock_guard one_job(run_m_);
    Job job;
    job.chunks = chunks;
    job.ctx = &chunk;
    job.call = [](void* ctx, std::size_t i) { (*static_cast<std::remove_reference_t<F>*>(ctx))(i); };
    {
      std::lock_guard lk(m_);
      job_ = &job;
      wanted_ = helpers;
      ++generation_;
    }
    wake_.notify_all();
    in_parallel_region = true;
    work(job);
    in_parallel_region = false;
    {
      std::unique_lock lk(m_);
      wanted_ = 0;
      done_.wait(lk, [this] { return busy_ == 0; });
      job_ = nullptr;
    }
    if (job.error) std::rethrow_exception(job.error);
  }

 private:
  struct Job {
    std::size_t chunks = 0;
    void* ctx = nullptr;
    void (*call)(void*, std::size_t) = nullptr;
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr error;  // written once, by the thread that set `failed`
  };

  static void work(Job& job) noexcept {
    for (;;) {
      const std::size_t i = job.next.fetch_add(1, std::memory_order_relaxed);
      if (i >= job.chunks) return;
      if (job.failed.load(std::memory_order_relaxed)) continue;
      try {
        job.call(job.ctx, i);
      } catch (...) {
        if (!job.failed.exchange(true)) job.error = std::current_exception();
      }
    }
  }

  void worker_loop() {
    in_parallel_region = true;
    std::uint64_t seen = 0;
    std::unique_lock lk(m_);
    for (;;) {
      wake_.wait(lk, [&] { return stop_ || (generation_ != seen && wanted_ > 0); });
      if (stop_) return;
      seen = generation_;
      --wanted_;
      ++busy_;
      Job* job = job_;
      lk.unlock();
      work(*job);
      lk.lock();
      if (--busy_ == 0) done_.notify_all();
    }
  }

  std::vector<std::thread> threads_;
  std::mutex m_;
  std::condition_variable wake_, done_;
  Job* job_ = nullptr;
  std::uint64_t generation_ = 0;
  unsigned wanted_ = 0, busy_ = 0;
  bool stop_ = false;
  std::mutex run_m_;
};

}  // namespace detail

/// Threads available to Parallel, the caller included.
inline unsigned hardware_threads() noexcept {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1u : n;
}

/// The process-wide pool (hardware_threads() - 1 workers), started on first use.
inline detail::ThreadPool& default_thread_pool() {
  static detail::ThreadPool pool(hardware_threads() - 1);
  return pool;
}

/// Calls fn(begin, end) on disjoint chunks covering [0, n). `default_grain` is the chunk size used
/// when the policy does not give one.
template <ExecutionPolicy E, class F>
void parallel_for(const E& policy, std::size_t n, std::size_t default_grain, F&& fn) {
  if (n == 0) return;
  if constexpr (std::same_as<E, Serial>) {
    fn(std::size_t{0}, n);
  } else {
    const std::size_t grain = std::max<std::size_t>(1, policy.grain ? policy.grain : default_grain);
    const std::size_t chunks = (n + grain - 1) / grain;
    const unsigned threads = policy.threads ? policy.threads : hardware_threads();
    if (chunks < 2 || threads < 2) {
      fn(std::size_t{0}, n);
      return;
    }
    default_thread_pool().run(chunks, threads - 1, [&](std::size_t c) {
      const std::size_t b = c * grain;
      fn(b, std::min(n, b + grain));
    });
  }
}

}  // namespace lightslab
