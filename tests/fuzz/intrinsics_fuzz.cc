// Fuzz target: intrinsics files (OpenCV YAML/XML, PCL grabber XML,
// JSON) through ParseIntrinsics.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/io/intrinsics_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)discern::io::ParseIntrinsics(
      std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
