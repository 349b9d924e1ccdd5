// File: server/worker_pool.h
//
// A fixed pool of threads that run the heavy work of the service (decoding, the
// pipeline, model building), so that gRPC's callback threads only move
// messages. Tasks run in submission order; Stop() lets the queued tasks finish
// and joins the threads.
//
//   WorkerPool pool(2);
//   pool.Submit([] { ... });

#ifndef DISCERN_SERVER_WORKER_POOL_H_
#define DISCERN_SERVER_WORKER_POOL_H_

#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace discern::server {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);  // threads >= 1 (smaller values become 1)
  ~WorkerPool();                     // Stop()

  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues `task`. Returns false (and drops the task) after Stop().
  bool Submit(std::function<void()> task);

  // Tasks queued but not started.
  int QueuedCount() const;

  // Runs what is queued, then joins the threads. Idempotent.
  void Stop();

 private:
  void Loop();

  mutable absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace discern::server

#endif  // DISCERN_SERVER_WORKER_POOL_H_
