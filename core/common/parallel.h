// File: core/common/parallel.h
//
// A deterministic parallel-for for the core stages: task i always writes its
// own output slot, so results do not depend on the number of threads. Threads
// take task indices from an atomic counter. The caller runs tasks itself and
// is helped by the threads of one process-wide pool, which live as long as
// the process: a stage's parallel-for costs a wake-up, not a thread creation
// and join (the objects stage, six calls a frame, took 8-10 % less so;
// docs/performance.md). Hand-overs go through one mutex and condition
// variables, so ThreadSanitizer sees every one: queueing a call publishes what
// the caller wrote before, a helper's finish publishes what it wrote. The
// caller's CancelToken (core/common/cancel.h) is installed on the helpers for
// the call, so the inner loops of a task see a cancel or a deadline as the
// caller would. Calls may nest (a task may call ParallelFor)
// and may come from many threads at once (the server's streams): a caller
// never waits for a helper that has not started, so every call finishes with
// or without help.
//
//   ParallelFor(static_cast<int>(tasks.size()), num_threads, [&](int i) {
//     out[i] = Work(tasks[i]);
//   });

#ifndef DISCERN_CORE_COMMON_PARALLEL_H_
#define DISCERN_CORE_COMMON_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <thread>
#include <type_traits>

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

namespace parallel_internal {

// One parallel-for call: tasks [0, n) handed out by `next`, run by the caller
// (worker 0) and up to workers - 1 helpers of the pool (ids 1, 2, ...).
struct Job {
  void (*run)(void* f, int i, int worker) = nullptr;
  void* f = nullptr;
  int n = 0;
  int workers = 1;
  const CancelToken* token = nullptr;
  std::atomic<int> next{0};
  // Guarded by the pool's mutex.
  int joined = 0;  // helpers that took the job
  int active = 0;  // helpers still running its tasks
};

// Runs `job` on the calling thread and the pool's helpers; returns when every
// task has returned (parallel.cc).
void RunOnPool(Job& job);

// The pool's threads so far (they are started as calls ask for them).
int PoolThreads();

}  // namespace parallel_internal

// Calls f(i, worker) for i in [0, n) on up to `num_threads` threads (0 = all
// hardware threads); the calling thread is one of them (worker 0). `worker`
// identifies the thread within this call, so that f can use per-worker scratch
// memory (scratch must not influence results). Returns when every call has
// returned. f must not throw.
template <typename F>
void ParallelForWorkers(int n, int num_threads, F&& f) {
  const int workers = std::min(ResolveThreadCount(num_threads), n);
  if (workers <= 1) {
    for (int i = 0; i < n; ++i) f(i, 0);
    return;
  }
  using Fn = std::remove_reference_t<F>;
  parallel_internal::Job job;
  job.run = [](void* fp, int i, int worker) {
    (*static_cast<Fn*>(fp))(i, worker);
  };
  job.f = const_cast<void*>(static_cast<const void*>(&f));
  job.n = n;
  job.workers = workers;
  job.token = CurrentCancelToken();
  parallel_internal::RunOnPool(job);
}

// Calls f(i) for i in [0, n) on up to `num_threads` threads (0 = all hardware
// threads), as ParallelForWorkers. f must not throw.
template <typename F>
void ParallelFor(int n, int num_threads, F&& f) {
  ParallelForWorkers(n, num_threads, [&](int i, int) { f(i); });
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_PARALLEL_H_
