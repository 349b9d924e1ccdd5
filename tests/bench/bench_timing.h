// File: tests/bench/bench_timing.h
//
// The CPU clocks and the median the benchmarks report with, one copy for all
// of them: process CPU (every thread) and the calling thread's CPU, in
// milliseconds, from clock_gettime (nanosecond resolution, where getrusage
// has microseconds), and the median of a sample.
//
//   const double cpu0 = ProcessCpuMs();
//   Run();
//   cpu_ms.push_back(ProcessCpuMs() - cpu0);
//   state.counters["median_cpu_ms"] = Median(cpu_ms);

#ifndef DISCERN_TESTS_BENCH_BENCH_TIMING_H_
#define DISCERN_TESTS_BENCH_BENCH_TIMING_H_

#include <time.h>

#include <algorithm>
#include <vector>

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

// The median of `v` (the mean of the middle two for an even count; 0 for
// none).
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_BENCH_TIMING_H_
