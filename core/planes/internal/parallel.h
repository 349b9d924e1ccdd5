// File: core/planes/internal/parallel.h
//
// A minimal parallel for over [0, n) on up to `threads` std::threads (0 = the
// hardware's count). Work items must be independent, so the result does not
// depend on the thread count. The caller's CancelToken (core/common/cancel.h)
// is installed on the workers.

#ifndef DISCERN_CORE_PLANES_INTERNAL_PARALLEL_H_
#define DISCERN_CORE_PLANES_INTERNAL_PARALLEL_H_

#include <algorithm>
#include <thread>
#include <vector>

#include "core/common/cancel.h"

namespace discern::planes_internal {

// Calls f(begin, end) on contiguous chunks covering [0, n); chunks smaller than
// `min_chunk` are not split off.
template <typename F>
void ParallelFor(int n, int threads, int min_chunk, F&& f) {
  if (threads <= 0)
    threads =
        static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, std::max(1, n / std::max(1, min_chunk)));
  if (threads <= 1) {
    if (n > 0) f(0, n);
    return;
  }
  std::vector<std::thread> workers;
  workers.reserve(threads - 1);
  const int chunk = (n + threads - 1) / threads;
  for (int t = 1; t < threads; ++t) {
    const int begin = t * chunk, end = std::min(n, begin + chunk);
    if (begin < end) {
      workers.emplace_back([&f, begin, end, token = CurrentCancelToken()] {
        const ScopedCancel scope(token);
        f(begin, end);
      });
    }
  }
  f(0, std::min(n, chunk));
  for (std::thread& w : workers) w.join();
}

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_PARALLEL_H_
