// Fuzz target: PCD file bytes (ascii, binary, binary_compressed) through
// DecodePcd.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/io/pcd_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)discern::io::DecodePcd(
      std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
