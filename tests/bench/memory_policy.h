// File: tests/bench/memory_policy.h
//
// discern-server's freed-memory policy for a benchmark binary
// (--retain_freed_memory_mb, default 256; docs/server.md), so that the
// figures are the service's: freed frame buffers stay in the heap for the
// next frame instead of going back to the kernel and faulting in again.
// `--retain_freed_memory_mb=0` gives glibc's defaults, for comparison. The
// server's arena cap (malloc_arenas) is not applied: one frame at a time ran
// alike with and without it (docs/hardening.md); MALLOC_ARENA_MAX sets it.
//
//   int main(int argc, char** argv) {
//     if (int rc = discern::bench::ApplyServerMemoryPolicy(argc, argv))
//       return rc;
//     benchmark::Initialize(&argc, argv);

#ifndef DISCERN_TESTS_BENCH_MEMORY_POLICY_H_
#define DISCERN_TESTS_BENCH_MEMORY_POLICY_H_

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "benchmark/benchmark.h"
#include "core/common/memory.h"

namespace discern::bench {

// Takes --retain_freed_memory_mb=N out of argv, applies it (default 256) and
// records it in the benchmark context. Returns 0, or 2 after printing why
// (a value outside [0, 2047], or the policy could not be applied).
inline int ApplyServerMemoryPolicy(int& argc, char** argv) {
  constexpr const char kRetain[] = "--retain_freed_memory_mb=";
  int64_t retain_mb = 256;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], kRetain, sizeof(kRetain) - 1) == 0) {
      if (!absl::SimpleAtoi(argv[i] + sizeof(kRetain) - 1, &retain_mb) ||
          retain_mb < 0 || retain_mb > 2047) {
        std::fprintf(stderr, "%s: want an integer in [0, 2047]\n", argv[i]);
        return 2;
      }
      continue;
    }
    argv[kept++] = argv[i];
  }
  argc = kept;
  if (absl::Status s = common::RetainFreedMemory(retain_mb << 20); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 2;
  }
  benchmark::AddCustomContext("retain_freed_memory_mb",
                              std::to_string(retain_mb));
  return 0;
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_MEMORY_POLICY_H_
