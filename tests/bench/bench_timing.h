// File: tests/bench/bench_timing.h
//
// The CPU clocks the benchmarks report with, one copy for all of them:
// process CPU (every thread) and the calling thread's CPU, in milliseconds,
// from clock_gettime (nanosecond resolution, where getrusage has
// microseconds); the wall and process CPU of one call; and the
// median_wall_ms / median_cpu_ms counters (medians by eval::MedianMs, the
// one the evaluations report with).
//
//   std::vector<double> wall, cpu;
//   for (auto _ : state) TimeCall(wall, cpu, [&] { Run(); });
//   RecordMedians(state, wall, cpu);

#ifndef DISCERN_TESTS_BENCH_BENCH_TIMING_H_
#define DISCERN_TESTS_BENCH_BENCH_TIMING_H_

#include <time.h>

#include <chrono>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/eval/dataset_evaluation.h"

namespace discern::bench {

// CPU milliseconds of every thread of the process so far.
inline double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// CPU milliseconds of the calling thread so far.
inline double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Calls f() and appends its wall and process-CPU milliseconds.
template <typename F>
void TimeCall(std::vector<double>& wall_ms, std::vector<double>& cpu_ms,
              F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = ProcessCpuMs();
  f();
  cpu_ms.push_back(ProcessCpuMs() - c0);
  wall_ms.push_back(std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - t0)
                        .count());
}

// The counters median_wall_ms and median_cpu_ms of a run.
inline void RecordMedians(benchmark::State& state,
                          const std::vector<double>& wall_ms,
                          const std::vector<double>& cpu_ms) {
  state.counters["median_wall_ms"] = eval::MedianMs(wall_ms);
  state.counters["median_cpu_ms"] = eval::MedianMs(cpu_ms);
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_BENCH_TIMING_H_
