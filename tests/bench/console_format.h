// File: tests/bench/console_format.h
//
// Whether a benchmark binary's output is Google Benchmark's console format
// (the default): the benchmarks that print ratios after the run do so through
// their own console reporter, and only then.
//
//   if (ConsoleFormatRequested(argc, argv)) { /* own reporter, ratios */ }

#ifndef DISCERN_TESTS_BENCH_CONSOLE_FORMAT_H_
#define DISCERN_TESTS_BENCH_CONSOLE_FORMAT_H_

#include <cstring>

namespace discern::bench {

// False when a --benchmark_format= other than console is among the arguments.
inline bool ConsoleFormatRequested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--benchmark_format=", 19) == 0 &&
        std::strcmp(argv[i] + 19, "console") != 0)
      return false;
  }
  return true;
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_CONSOLE_FORMAT_H_
