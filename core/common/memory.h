// File: core/common/memory.h
//
// Process-wide allocator policy for frame-rate work. Every frame allocates and
// frees buffers of a few MB (clouds, label images, edge lists, regionlet pixel
// lists). glibc's malloc serves blocks above its mmap threshold with fresh
// mmap()s and returns free memory at the top of a heap to the kernel once it
// exceeds the trim threshold, so such buffers are first-touched again on every
// frame: one page fault per 4 KiB page, which costs ~12 us on the 2-core VM
// this project is measured on (tests/bench/structure_bench: ~20 % of a
// synthetic frame, docs/structure-speed.md). RetainFreedMemory keeps freed
// memory in the process for the next frame instead, as long-running servers
// with tcmalloc or jemalloc do by default.
//
//   DISCERN_RETURN_IF_ERROR(common::RetainFreedMemory(256 << 20));

#ifndef DISCERN_CORE_COMMON_MEMORY_H_
#define DISCERN_CORE_COMMON_MEMORY_H_

#include <cstdint>

#include "absl/status/status.h"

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
// default (8 per core) alone, -1 is one per core
// (std::thread::hardware_concurrency()). Each arena keeps the peak of the
// threads that used it, and glibc does not trim its secondary heaps while
// RetainFreedMemory keeps memory, so with one arena per thread a server's
// resident memory grows with its thread count (docs/hardening.md section 5:
// 583 MB after an hour of 2 streams; 309 MB with 2 arenas on 2 cores).
// MALLOC_ARENA_MAX or a glibc.malloc.arena_max tunable in GLIBC_TUNABLES
// wins: then nothing is changed (ArenaLimitFromEnvironment() tells). Call
// once at start, before threads allocate. kInvalidArgument below -1 or above
// 1024, kUnimplemented (arenas != 0) where malloc is not glibc's, kInternal if
// glibc refuses.
absl::Status LimitMallocArenas(int arenas);

// Whether the environment sets glibc's arena limit (MALLOC_ARENA_MAX, or
// glibc.malloc.arena_max in GLIBC_TUNABLES), which LimitMallocArenas leaves
// in force.
bool ArenaLimitFromEnvironment();

// Whether RetainFreedMemory can apply here: malloc is glibc's (not another C
// library's, and not replaced by ASan's or TSan's allocator).
bool AllocatorPolicyApplies();

}  // namespace discern::common

#endif  // DISCERN_CORE_COMMON_MEMORY_H_
