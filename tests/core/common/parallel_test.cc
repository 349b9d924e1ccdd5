#include "core/common/parallel.h"

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "core/common/cancel.h"
#include "gtest/gtest.h"

namespace discern {
namespace {

#if defined(__SANITIZE_THREAD__)
constexpr bool kThreadSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr bool kThreadSanitizer = true;
#else
constexpr bool kThreadSanitizer = false;
#endif
#else
constexpr bool kThreadSanitizer = false;
#endif

// Every task runs exactly once, whatever the thread count (the property every
// stage's "same result for any thread count" rests on).
TEST(ParallelFor, RunsEveryTaskOnceForAnyThreadCount) {
  for (int threads : {0, 1, 2, 3, 8}) {
    for (int n : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> runs(n);
      ParallelFor(n, threads, [&](int i) { runs[i].fetch_add(1); });
      for (int i = 0; i < n; ++i)
        ASSERT_EQ(runs[i].load(), 1)
            << "task " << i << " of " << n << ", " << threads << " threads";
    }
  }
}

// Worker ids are in [0, WorkerCount) and no two threads share one during a
// call, so per-worker scratch is never written by two threads at once.
TEST(ParallelFor, WorkerIdsAreInRangeAndOwnedByOneThread) {
  constexpr int kTasks = 2000;
  for (int threads : {2, 4}) {
    const int workers = WorkerCount(kTasks, threads);
    std::vector<std::thread::id> owner(workers);
    std::mutex mu;
    bool clash = false;
    int out_of_range = 0;
    ParallelForWorkers(kTasks, threads, [&](int, int worker) {
      std::lock_guard<std::mutex> lock(mu);
      if (worker < 0 || worker >= workers) {
        ++out_of_range;
        return;
      }
      if (owner[worker] == std::thread::id())
        owner[worker] = std::this_thread::get_id();
      clash |= owner[worker] != std::this_thread::get_id();
    });
    EXPECT_EQ(out_of_range, 0) << threads << " threads";
    EXPECT_FALSE(clash) << threads << " threads";
  }
}

// The caller's thread is worker 0: a call on one thread never leaves it.
TEST(ParallelFor, OneThreadRunsOnTheCaller) {
  std::set<std::thread::id> seen;
  ParallelFor(100, 1, [&](int) { seen.insert(std::this_thread::get_id()); });
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(*seen.begin(), std::this_thread::get_id());
}

// A task may call ParallelFor (the stages nest them) without deadlock, and
// the inner calls run every task once.
TEST(ParallelFor, NestedCallsFinish) {
  constexpr int kOuter = 16, kInner = 64;
  std::vector<std::atomic<int>> runs(kOuter * kInner);
  ParallelFor(kOuter, 2, [&](int o) {
    ParallelFor(kInner, 2, [&](int i) { runs[o * kInner + i].fetch_add(1); });
  });
  for (int k = 0; k < kOuter * kInner; ++k) ASSERT_EQ(runs[k].load(), 1);
}

// Many threads call at once (the server's streams), sharing the pool; each
// call gets all its tasks run and returns.
TEST(ParallelFor, ConcurrentCallersShareThePool) {
  constexpr int kCallers = 8, kCalls = 50, kTasks = 97;
  std::vector<std::thread> callers;
  std::atomic<int> wrong{0};
  for (int c = 0; c < kCallers; ++c) {
    callers.emplace_back([&, c] {
      for (int k = 0; k < kCalls; ++k) {
        std::vector<int> out(kTasks, 0);
        ParallelFor(kTasks, 2, [&](int i) { out[i] = i * c + k; });
        for (int i = 0; i < kTasks; ++i) wrong += out[i] != i * c + k;
      }
    });
  }
  for (std::thread& t : callers) t.join();
  EXPECT_EQ(wrong.load(), 0);
  // Threads are kept for the next calls, not made per call.
  EXPECT_LE(parallel_internal::PoolThreads(), kCallers + 8);
}

// The caller's cancel token is the current one on every helper during the
// call, and none is left installed on a helper after it.
TEST(ParallelFor, HelpersSeeTheCallersCancelToken) {
  CancelToken token;
  std::atomic<int> other{0};
  {
    const ScopedCancel scope(&token);
    ParallelFor(500, 2, [&](int) { other += CurrentCancelToken() != &token; });
  }
  EXPECT_EQ(other.load(), 0);
  std::atomic<int> left{0};
  ParallelFor(500, 2, [&](int) { left += CurrentCancelToken() != nullptr; });
  EXPECT_EQ(left.load(), 0);
}

// A child of fork() has none of the parent's pool threads; its calls still run
// every task (on a pool of its own) and return.
TEST(ParallelFor, ForkedChildRunsItsOwnCalls) {
  if (kThreadSanitizer)
    GTEST_SKIP() << "ThreadSanitizer does not start threads after a fork of "
                    "a process with threads";
  ParallelFor(64, 2, [](int) {});  // the parent's pool has started
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::vector<std::atomic<int>> runs(300);
    ParallelFor(300, 2, [&](int i) { runs[i].fetch_add(1); });
    for (auto& r : runs)
      if (r.load() != 1) _exit(1);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace discern
