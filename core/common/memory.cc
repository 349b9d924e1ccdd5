#include "core/common/memory.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

#if defined(__linux__)
#include <sched.h>
#endif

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

namespace {

// A positive integer (glibc ignores 0 and anything else for the arena limit).
bool PositiveInteger(absl::string_view text) {
  int value = 0;
  return absl::SimpleAtoi(text, &value) && value > 0;
}

std::string ReadSmallFile(const char* path) {
  std::ifstream in(path);
  std::string text;
  std::getline(in, text);
  return text;
}

}  // namespace

bool ArenaLimitFromEnvironment() {
  if (const char* max = std::getenv("MALLOC_ARENA_MAX");
      max != nullptr && PositiveInteger(max)) {
    return true;
  }
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables == nullptr) return false;
  // GLIBC_TUNABLES=name=value:name=value...
  for (absl::string_view tunable : absl::StrSplit(tunables, ':')) {
    if (absl::ConsumePrefix(&tunable, "glibc.malloc.arena_max=") &&
        PositiveInteger(tunable)) {
      return true;
    }
  }
  return false;
}

std::optional<double> CpuQuotaCores(absl::string_view cpu_max) {
  std::vector<absl::string_view> fields =
      absl::StrSplit(cpu_max, ' ', absl::SkipWhitespace());
  double quota = 0, period = 0;
  if (fields.size() != 2 || !absl::SimpleAtod(fields[0], &quota) ||
      !absl::SimpleAtod(fields[1], &period) || !(quota > 0) || !(period > 0)) {
    return std::nullopt;  // "max 100000" (no limit) or not a cpu.max line
  }
  return quota / period;
}

int UsableCores() {
  int cores = static_cast<int>(std::thread::hardware_concurrency());
#if defined(__linux__)
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int allowed = CPU_COUNT(&set);
    if (allowed > 0 && (cores <= 0 || allowed < cores)) cores = allowed;
  }
  // cgroup v2 (a container's --cpus, a Kubernetes CPU limit), then v1.
  std::optional<double> quota =
      CpuQuotaCores(ReadSmallFile("/sys/fs/cgroup/cpu.max"));
  if (!quota.has_value()) {
    quota = CpuQuotaCores(
        absl::StrCat(ReadSmallFile("/sys/fs/cgroup/cpu/cpu.cfs_quota_us"), " ",
                     ReadSmallFile("/sys/fs/cgroup/cpu/cpu.cfs_period_us")));
  }
  if (quota.has_value()) {
    const int limit = std::max(1, static_cast<int>(std::ceil(*quota)));
    if (cores <= 0 || limit < cores) cores = limit;
  }
#endif
  return std::max(1, cores);
}

absl::Status LimitMallocArenas(int arenas) {
  if (arenas < -1 || arenas > kMaxMallocArenas) {
    return absl::InvalidArgumentError(absl::StrCat(
        "malloc_arenas: ", arenas, " is outside [-1, ", kMaxMallocArenas,
        "] (-1 = one per core, 0 = glibc's default)"));
  }
  if (arenas == 0) return absl::OkStatus();
#if defined(DISCERN_SANITIZER_ALLOCATOR)
  return absl::UnimplementedError(
      "malloc_arenas: a sanitizer's allocator replaces glibc's malloc");
#elif defined(__GLIBC__)
  if (ArenaLimitFromEnvironment()) return absl::OkStatus();
  if (arenas == -1) arenas = UsableCores();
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
