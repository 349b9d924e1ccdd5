// Fuzz target: ROS 1 bag bytes (format 2.0) through the recording reader
// (records, chunks none / bz2 / lz4, connections, a bag cut short), then every
// message it lists read back and decoded as its topic's ROS type.

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/io/recording.h"
#include "tests/fuzz/ros_decode.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Chunks up to 16 MiB, as in the mcap target.
  absl::StatusOr<std::unique_ptr<discern::io::Recording>> rec =
      discern::io::OpenRos1BagBytes(
          std::string(reinterpret_cast<const char*>(data), size), "fuzz.bag",
          {.max_block_bytes = 16 << 20});
  if (rec.ok()) discern::fuzz::DecodeRecording(**rec);
  return 0;
}
