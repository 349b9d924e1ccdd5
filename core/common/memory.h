// File: core/common/memory.h
//
// Process-wide allocator policy for frame-rate work. Every frame allocates and
// frees buffers of a few MB (clouds, label images, edge lists, regionlet pixel
// lists). glibc's malloc serves blocks above its mmap threshold with fresh
// mmap()s and returns free memory at the top of a heap to the kernel once it
// exceeds the trim threshold, so such buffers are first-touched again on every
// frame: one page fault per 4 KiB page, which costs ~12 us on the 2-core VM
// this project is measured on (tests/bench/structure_bench: ~20 % of a
// synthetic frame, docs/performance.md). RetainFreedMemory keeps freed
// memory in the process for the next frame instead, as long-running servers
// with tcmalloc or jemalloc do by default.
//
//   DISCERN_RETURN_IF_ERROR(common::RetainFreedMemory(256 << 20));

#ifndef DISCERN_CORE_COMMON_MEMORY_H_
#define DISCERN_CORE_COMMON_MEMORY_H_

#include <cstdint>
#include <optional>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace discern::common {

// Keeps up to `bytes` of freed memory per heap for reuse (glibc's
// M_TRIM_THRESHOLD) and serves blocks up to 32 MiB from the heaps rather than
// from fresh mappings (M_MMAP_THRESHOLD, glibc's largest). 0 leaves glibc's
// defaults alone. Process-wide; call once at start, before threads allocate.
// kInvalidArgument for a negative `bytes` or one above 2^31 - 1, kUnimplemented
// (bytes > 0) where malloc is not glibc's (another C library, or an ASan / TSan
// build), kInternal if glibc refuses a setting.
absl::Status RetainFreedMemory(int64_t bytes);

// Caps glibc's malloc arenas (M_ARENA_MAX) at `arenas`: 0 leaves glibc's
// default (8 per core) alone, -1 is one per core (UsableCores()). Each arena
// keeps the peak of the threads that used it, and glibc does not trim its
// secondary heaps while RetainFreedMemory keeps memory, so with one arena per
// thread a server's resident memory grows with its thread count
// (docs/hardening.md, soak and overload: 2 streams on 2 cores stood at 551 MB
// after 20 minutes with glibc's arenas and at 309 MB with 2). A positive
// MALLOC_ARENA_MAX, or glibc.malloc.arena_max in GLIBC_TUNABLES, wins: then
// nothing is changed (ArenaLimitFromEnvironment() tells). Call once at start,
// before threads allocate: glibc fixes its limit once it has made more than 8
// arenas. kInvalidArgument below -1 or above 1024, kUnimplemented (arenas !=
// 0) where malloc is not glibc's, kInternal if glibc refuses.
inline constexpr int kMaxMallocArenas = 1024;
absl::Status LimitMallocArenas(int arenas);

// Whether the environment sets glibc's arena limit (a positive
// MALLOC_ARENA_MAX, or glibc.malloc.arena_max in GLIBC_TUNABLES), which
// LimitMallocArenas leaves in force.
bool ArenaLimitFromEnvironment();

// The cores this process may use: the online CPUs, fewer if its CPU affinity
// allows fewer, and fewer again under a cgroup CPU quota (a container's
// --cpus, a Kubernetes CPU limit; rounded up). At least 1.
int UsableCores();

// The cores a cgroup v2 `cpu.max` line grants ("200000 100000" -> 2.0), or
// nullopt for "max ..." (no quota) and text that is not such a line. Also
// reads cgroup v1's "<cfs_quota_us> <cfs_period_us>" (-1 = no quota).
std::optional<double> CpuQuotaCores(absl::string_view cpu_max);

// Whether RetainFreedMemory can apply here: malloc is glibc's (not another C
// library's, and not replaced by ASan's or TSan's allocator).
bool AllocatorPolicyApplies();

}  // namespace discern::common

#endif  // DISCERN_CORE_COMMON_MEMORY_H_
