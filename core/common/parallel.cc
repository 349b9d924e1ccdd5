// File: core/common/parallel.cc
//
// The pool behind ParallelForWorkers (parallel.h). Its threads wait on one
// condition variable for queued calls; a call's caller queues it, wakes the
// helpers it may use, runs tasks itself, then takes the call off the queue
// (no helper joins after that) and waits only for the helpers that joined.
// Threads are started when a call wants more helpers than are idle (nested
// calls, the server's concurrent streams), up to kMaxThreads, and are never
// stopped: the pool is created on first use and left to the process's exit.

#include "core/common/parallel.h"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace discern::parallel_internal {
namespace {

constexpr int kMaxThreads = 256;

void RunTasks(Job& job, int worker) {
  for (int i = job.next.fetch_add(1, std::memory_order_relaxed); i < job.n;
       i = job.next.fetch_add(1, std::memory_order_relaxed))
    job.run(job.f, i, worker);
}

class Pool {
 public:
  void Run(Job& job) {
    const int helpers = job.workers - 1;
    {
      std::lock_guard<std::mutex> lock(mu_);
      queue_.push_back(&job);
      const int wanted = std::min(helpers - idle_, kMaxThreads - threads_);
      for (int t = 0; t < wanted; ++t) {
        try {
          std::thread([this] { Loop(); }).detach();
        } catch (const std::system_error&) {
          break;  // no thread to be had (a process limit): fewer helpers
        }
        ++threads_;
        ++idle_;  // until it takes a call: counted before it has started, so
                  // that the next calls do not start more while it starts
      }
    }
    if (helpers == 1) {
      work_.notify_one();
    } else {
      work_.notify_all();
    }
    RunTasks(job, 0);
    std::unique_lock<std::mutex> lock(mu_);
    const auto it = std::find(queue_.begin(), queue_.end(), &job);
    if (it != queue_.end()) queue_.erase(it);
    done_.wait(lock, [&] { return job.active == 0; });
  }

  int threads() {
    std::lock_guard<std::mutex> lock(mu_);
    return threads_;
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      work_.wait(lock, [&] { return !queue_.empty(); });
      --idle_;
      Job* job = queue_.front();
      const int worker = ++job->joined;
      ++job->active;
      if (job->joined >= job->workers - 1) queue_.pop_front();
      lock.unlock();
      {
        const ScopedCancel scope(job->token);
        RunTasks(*job, worker);
      }
      lock.lock();
      if (--job->active == 0) done_.notify_all();
      ++idle_;
    }
  }

  std::mutex mu_;
  std::condition_variable work_;  // a call was queued
  std::condition_variable done_;  // a call's last helper finished
  std::deque<Job*> queue_;        // calls that may take more helpers
  int threads_ = 0;
  int idle_ = 0;  // threads waiting for a call (or starting)
};

// Never destroyed: its threads outlive every static destructor. A child of
// fork() has none of the parent's threads (and maybe a mutex a thread held):
// it starts a pool of its own.
std::atomic<Pool*> shared_pool{nullptr};

Pool& SharedPool() {
  static const bool registered = [] {
    shared_pool.store(new Pool);
    pthread_atfork(nullptr, nullptr, [] { shared_pool.store(new Pool); });
    return true;
  }();
  (void)registered;
  return *shared_pool.load();
}

}  // namespace

void RunOnPool(Job& job) { SharedPool().Run(job); }

int PoolThreads() { return SharedPool().threads(); }

}  // namespace discern::parallel_internal
