// File: core/common/parallel.h
//
// A deterministic parallel-for on std::thread for the core stages: task i
// always writes its own output slot, so results do not depend on the number of
// threads. Threads take task indices from an atomic counter. It is plain
// std::thread + std::atomic (no thread pool of a library), so ThreadSanitizer
// sees every hand-over: creating a thread publishes what the caller wrote
// before, joining it publishes what the thread wrote. The caller's CancelToken
// (core/common/cancel.h) is installed on the workers, so the inner loops of a
// task see a cancel or a deadline as the caller would.
//
//   ParallelFor(static_cast<int>(tasks.size()), num_threads, [&](int i) {
//     out[i] = Work(tasks[i]);
//   });

#ifndef DISCERN_CORE_COMMON_PARALLEL_H_
#define DISCERN_CORE_COMMON_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "core/common/cancel.h"

namespace discern {

// The thread count to use for `requested` (0 = all hardware threads), at
// least 1.
inline int ResolveThreadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// The number of workers ParallelForWorkers(n, num_threads, f) uses: worker
// ids passed to f are in [0, WorkerCount(n, num_threads)).
inline int WorkerCount(int n, int num_threads) {
  return std::max(1, std::min(ResolveThreadCount(num_threads), n));
}

// Calls f(i, worker) for i in [0, n) on up to `num_threads` threads (0 = all
// hardware threads); the calling thread is one of them (worker 0). `worker`
// identifies the calling thread, so that f can use per-worker scratch memory
// (scratch must not influence results). Returns when every call has returned.
// f must not throw.
template <typename F>
void ParallelForWorkers(int n, int num_threads, F&& f) {
  const int threads = std::min(ResolveThreadCount(num_threads), n);
  if (threads <= 1) {
    for (int i = 0; i < n; ++i) f(i, 0);
    return;
  }
  std::atomic<int> next{0};
  const CancelToken* token = CurrentCancelToken();
  auto worker = [&](int w) {
    const ScopedCancel scope(token);
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) f(i, w);
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& t : pool) t.join();
}

// Calls f(i) for i in [0, n) on up to `num_threads` threads (0 = all hardware
// threads), as ParallelForWorkers. f must not throw.
template <typename F>
void ParallelFor(int n, int num_threads, F&& f) {
  ParallelForWorkers(n, num_threads, [&](int i, int) { f(i); });
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_PARALLEL_H_
