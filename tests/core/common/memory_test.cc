#include "core/common/memory.h"

#include <cstdlib>
#include <cstring>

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
#endif

}  // namespace
}  // namespace discern::common
