// File: core/common/parallel.h
//
// A deterministic parallel-for on std::thread for the core stages: task i
// always writes its own output slot, so results do not depend on the number of
// threads. Threads take task indices from an atomic counter. It is plain
// std::thread + std::atomic (no thread pool of a library), so ThreadSanitizer
// sees every hand-over: creating a thread publishes what the caller wrote
// before, joining it publishes what the thread wrote.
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

namespace discern {

// The thread count to use for `requested` (0 = all hardware threads), at
// least 1.
inline int ResolveThreadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Calls f(i) for i in [0, n) on up to `num_threads` threads (0 = all hardware
// threads); the calling thread is one of them. Returns when every call has
// returned. f must not throw.
template <typename F>
void ParallelFor(int n, int num_threads, F&& f) {
  const int threads = std::min(ResolveThreadCount(num_threads), n);
  if (threads <= 1) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) f(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_PARALLEL_H_
