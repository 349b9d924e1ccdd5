// Fuzz target: MCAP file bytes through the recording reader (records, chunks
// uncompressed / zstd / lz4, the summary and the linear scan of a file cut
// short), then every message it lists read back and decoded as its topic's
// ROS type.

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/io/recording.h"
#include "tests/fuzz/ros_decode.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Chunks up to 16 MiB: enough for any seed, small enough to keep the
  // fuzzer fast on inputs that claim large chunks.
  absl::StatusOr<std::unique_ptr<discern::io::Recording>> rec =
      discern::io::OpenMcapBytes(
          std::string(reinterpret_cast<const char*>(data), size), "fuzz.mcap",
          {.max_block_bytes = 16 << 20});
  if (rec.ok()) discern::fuzz::DecodeRecording(**rec);
  return 0;
}
