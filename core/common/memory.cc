#include "core/common/memory.h"

#include <algorithm>
#include <cstdlib>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

// ASan and TSan bring their own allocator; glibc's settings would not apply.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define DISCERN_SANITIZER_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define DISCERN_SANITIZER_ALLOCATOR 1
#endif
#endif

namespace discern::common {

absl::Status RetainFreedMemory(int64_t bytes) {
  if (bytes < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("retain_freed_memory: ", bytes, " bytes is negative"));
  }
  constexpr int64_t kMaxBytes = 0x7fffffff;  // mallopt takes an int
  if (bytes > kMaxBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "retain_freed_memory: ", bytes, " bytes is above 2^31 - 1"));
  }
  if (bytes == 0) return absl::OkStatus();
#if defined(DISCERN_SANITIZER_ALLOCATOR)
  return absl::UnimplementedError(
      "retain_freed_memory: a sanitizer's allocator replaces glibc's malloc");
#elif defined(__GLIBC__)
  // glibc refuses an mmap threshold above HEAP_MAX_SIZE / 2 (32 MiB on 64-bit).
  constexpr int64_t kMaxMmapThreshold = int64_t{32} << 20;
  if (mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMaxMmapThreshold)) != 1) {
    return absl::InternalError(
        "retain_freed_memory: glibc refused M_MMAP_THRESHOLD");
  }
  if (mallopt(M_TRIM_THRESHOLD, static_cast<int>(bytes)) != 1) {
    return absl::InternalError(
        "retain_freed_memory: glibc refused M_TRIM_THRESHOLD");
  }
  return absl::OkStatus();
#else
  return absl::UnimplementedError(
      "retain_freed_memory: needs glibc's malloc (mallopt)");
#endif
}

bool ArenaLimitFromEnvironment() {
  if (const char* max = std::getenv("MALLOC_ARENA_MAX");
      max != nullptr && *max != '\0') {
    return true;
  }
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  return tunables != nullptr &&
         absl::StrContains(tunables, "glibc.malloc.arena_max=");
}

absl::Status LimitMallocArenas(int arenas) {
  constexpr int kMaxArenas = 1024;
  if (arenas < -1 || arenas > kMaxArenas) {
    return absl::InvalidArgumentError(
        absl::StrCat("malloc_arenas: ", arenas, " is outside [-1, ", kMaxArenas,
                     "] (-1 = one per core, 0 = glibc's default)"));
  }
  if (arenas == 0 || ArenaLimitFromEnvironment()) return absl::OkStatus();
  if (arenas == -1) {
    arenas = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  }
#if defined(DISCERN_SANITIZER_ALLOCATOR)
  return absl::UnimplementedError(
      "malloc_arenas: a sanitizer's allocator replaces glibc's malloc");
#elif defined(__GLIBC__)
  if (mallopt(M_ARENA_MAX, arenas) != 1) {
    return absl::InternalError(
        absl::StrCat("malloc_arenas: glibc refused M_ARENA_MAX = ", arenas));
  }
  return absl::OkStatus();
#else
  return absl::UnimplementedError(
      "malloc_arenas: needs glibc's malloc (mallopt)");
#endif
}

bool AllocatorPolicyApplies() {
#if defined(DISCERN_SANITIZER_ALLOCATOR) || !defined(__GLIBC__)
  return false;
#else
  return true;
#endif
}

}  // namespace discern::common
