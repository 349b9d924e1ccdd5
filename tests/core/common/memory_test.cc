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
// it allocated: glibc gives each thread an arena at its first allocation (a
// free one, or a new one while under the limit). Counted while they hold
// them: malloc_info does not list every arena of exited threads.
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

// Without a limit every new thread adds an arena (glibc: up to 8 per core);
// with one, threads share the arenas there are. Both halves in one process,
// in this order: glibc fixes its limit once more than 8 arenas exist.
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
  const int at_start = Heaps();
  ASSERT_GE(at_start, 1);
  const int with_three = HeapsWithThreadsAlive(3);
  EXPECT_EQ(with_three, at_start + 3)
      << "without a limit, each of 3 threads takes an arena of its own";
  ASSERT_TRUE(LimitMallocArenas(with_three).ok());
  EXPECT_EQ(HeapsWithThreadsAlive(6), with_three)
      << "6 threads alive made new arenas beyond the limit";
}
#endif

}  // namespace
}  // namespace discern::common
