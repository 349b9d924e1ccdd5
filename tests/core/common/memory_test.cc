#include "core/common/memory.h"

#include <barrier>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace discern::common {
namespace {

using ::testing::HasSubstr;

TEST(RetainFreedMemory, OutOfRangeBytesAreRefusedByName) {
  const absl::Status status = RetainFreedMemory(-1);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("retain_freed_memory"));
  EXPECT_TRUE(RetainFreedMemory(0).ok());
  EXPECT_THAT(RetainFreedMemory(int64_t{1} << 31).message(),
              HasSubstr("above 2^31 - 1"));
}

#if defined(__GLIBC__)
// Bytes of the process in mmap()ed blocks, and free bytes kept in the heaps.
size_t MappedBytes() { return mallinfo2().hblkhd; }
size_t KeptFreeBytes() { return mallinfo2().fordblks; }

// Frame-sized buffers. With glibc's defaults a block above the mmap
// threshold (128 KiB at the start, then raised to the largest mapped block
// freed so far) is a fresh mapping, unmapped again when freed; with the policy
// blocks up to 32 MiB come from the heap and their memory stays there, free,
// for the next frame. The 24 MiB block is larger than any block freed before
// in this process, so without the policy it would be mapped.
TEST(RetainFreedMemory, FrameBuffersComeFromTheHeapAndStayForReuse) {
  if (!AllocatorPolicyApplies()) {
    EXPECT_EQ(RetainFreedMemory(1 << 20).code(),
              absl::StatusCode::kUnimplemented);
    GTEST_SKIP() << "malloc is not glibc's here (a sanitizer build)";
  }
  {
    constexpr size_t kBytes = size_t{8} << 20;
    const size_t mapped_before = MappedBytes();
    void* block = std::malloc(kBytes);
    ASSERT_NE(block, nullptr);
    std::memset(block, 1, 4096);
    EXPECT_GE(MappedBytes(), mapped_before + kBytes)
        << "glibc's default: an 8 MiB block is a fresh mapping";
    std::free(block);
    EXPECT_LT(MappedBytes(), mapped_before + kBytes);
  }
  ASSERT_TRUE(RetainFreedMemory(int64_t{256} << 20).ok());
  constexpr size_t kBytes = size_t{24} << 20;
  const size_t mapped_before = MappedBytes();
  void* block = std::malloc(kBytes);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBytes);
  EXPECT_EQ(MappedBytes(), mapped_before)
      << "with the policy the block comes from the heap";
  std::free(block);
  EXPECT_GE(KeptFreeBytes(), kBytes)
      << "the freed block was returned to the kernel instead of kept";
}

// The heaps of the process, one per malloc arena, from malloc_info's XML.
int Heaps() {
  char* text = nullptr;
  size_t size = 0;
  FILE* out = open_memstream(&text, &size);
  if (out == nullptr) return -1;
  malloc_info(0, out);
  std::fclose(out);
  const std::string xml(text, size);
  std::free(text);
  int heaps = 0;
  for (size_t at = xml.find("<heap nr="); at != std::string::npos;
       at = xml.find("<heap nr=", at + 1)) {
    ++heaps;
  }
  return heaps;
}

void* volatile g_block;  // keeps the compiler from eliding the allocations

// The heaps while `threads` threads are alive together, each holding a block
// it allocated: glibc gives each thread an arena at its first allocation (one
// left free by an exited thread, else a new one while under the limit).
int HeapsWithThreadsAlive(int threads) {
  std::barrier allocated(threads + 1);
  std::barrier counted(threads + 1);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      void* block = std::malloc(64 << 10);
      std::memset(block, 1, 64 << 10);
      g_block = block;
      allocated.arrive_and_wait();
      counted.arrive_and_wait();
      std::free(block);
    });
  }
  allocated.arrive_and_wait();
  const int heaps = Heaps();
  counted.arrive_and_wait();
  for (std::thread& t : pool) t.join();
  return heaps;
}

// Without a limit, threads that find no free arena make new ones (glibc: up to
// 8 per core); with one, they share the arenas there are. Both halves in one
// process, in this order. The thread counts are relative to the arenas that
// exist (any left free by earlier threads are taken first), so the test holds
// in a process that ran other tests before, as long as glibc has not fixed its
// limit yet (it does once more than 8 arenas exist).
TEST(LimitMallocArenas, ThreadsShareTheArenasOnceTheLimitIsReached) {
  EXPECT_EQ(LimitMallocArenas(-2).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(LimitMallocArenas(1025).message(), HasSubstr("malloc_arenas"));
  if (!AllocatorPolicyApplies()) {
    EXPECT_EQ(LimitMallocArenas(2).code(), absl::StatusCode::kUnimplemented);
    GTEST_SKIP() << "malloc is not glibc's here (a sanitizer build)";
  }
  if (ArenaLimitFromEnvironment()) {
    GTEST_SKIP() << "MALLOC_ARENA_MAX / GLIBC_TUNABLES set the limit here";
  }
  static bool capped = false;  // by an earlier run in this process (repeat)
  if (capped) GTEST_SKIP() << "this process's arenas are capped already";
  const int at_start = Heaps();
  ASSERT_GE(at_start, 1);
  if (at_start > 4) {
    GTEST_SKIP() << at_start << " arenas exist already (glibc may have fixed "
                 << "its limit); this test needs a fresh process";
  }
  // At most at_start - 1 arenas are free (the main one is the main thread's),
  // so at_start + 2 threads make at least 3 new ones.
  const int before = HeapsWithThreadsAlive(at_start + 2);
  EXPECT_GE(before, at_start + 3)
      << "without a limit, threads that find no free arena make their own";
  ASSERT_TRUE(LimitMallocArenas(before).ok());
  capped = true;
  EXPECT_EQ(HeapsWithThreadsAlive(before + 3), before)
      << "threads made new arenas beyond the limit";
}
#endif

// Only a limit glibc applies counts: a positive MALLOC_ARENA_MAX, or the
// arena_max tunable itself (not another malloc tunable).
TEST(ArenaLimitFromEnvironment, CountsOnlyALimitGlibcApplies) {
  const char* max = std::getenv("MALLOC_ARENA_MAX");
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const std::string saved_max = max != nullptr ? max : "";
  const std::string saved_tunables = tunables != nullptr ? tunables : "";
  unsetenv("GLIBC_TUNABLES");
  setenv("MALLOC_ARENA_MAX", "3", 1);
  EXPECT_TRUE(ArenaLimitFromEnvironment());
  setenv("MALLOC_ARENA_MAX", "0", 1);
  EXPECT_FALSE(ArenaLimitFromEnvironment());
  setenv("MALLOC_ARENA_MAX", "many", 1);
  EXPECT_FALSE(ArenaLimitFromEnvironment());
  unsetenv("MALLOC_ARENA_MAX");
  setenv("GLIBC_TUNABLES", "glibc.malloc.arena_test=2", 1);
  EXPECT_FALSE(ArenaLimitFromEnvironment());
  setenv("GLIBC_TUNABLES",
         "glibc.malloc.trim_threshold=1:glibc.malloc.arena_max=2", 1);
  EXPECT_TRUE(ArenaLimitFromEnvironment());
  unsetenv("GLIBC_TUNABLES");
  if (max != nullptr) setenv("MALLOC_ARENA_MAX", saved_max.c_str(), 1);
  if (tunables != nullptr) setenv("GLIBC_TUNABLES", saved_tunables.c_str(), 1);
}

TEST(CpuQuotaCores, ReadsCgroupCpuMaxLines) {
  EXPECT_EQ(CpuQuotaCores("200000 100000"), 2.0);
  EXPECT_EQ(CpuQuotaCores("150000 100000\n"), 1.5);
  EXPECT_EQ(CpuQuotaCores("max 100000"), std::nullopt);  // no quota
  EXPECT_EQ(CpuQuotaCores("-1 100000"), std::nullopt);   // cgroup v1: none
  EXPECT_EQ(CpuQuotaCores(""), std::nullopt);
  EXPECT_EQ(CpuQuotaCores("200000"), std::nullopt);
  EXPECT_GE(UsableCores(), 1);
}

}  // namespace
}  // namespace discern::common
