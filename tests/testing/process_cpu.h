// File: tests/testing/process_cpu.h
//
// CPU time of the whole process (every thread: the server's workers, OpenCV's
// and TBB's pools), for the tests that bound the work done after a deadline
// and the benchmarks that report work per call on a shared machine, where
// wall-clock time is inflated by other processes.

#ifndef DISCERN_TESTS_TESTING_PROCESS_CPU_H_
#define DISCERN_TESTS_TESTING_PROCESS_CPU_H_

#include <sys/resource.h>

namespace discern::testing {

// User plus system CPU seconds of this process so far.
inline double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec +
         1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_PROCESS_CPU_H_
