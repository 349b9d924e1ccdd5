// Fuzz target: encoded image bytes (PNG, JPEG, TIFF, PPM/PGM, BMP) as the
// server receives them, through DecodeColorImage (colour and kept-grey) and
// DecodeDepthImage.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)discern::io::DecodeColorImage(bytes);
  (void)discern::io::DecodeColorImage(bytes, {.keep_gray = true});
  (void)discern::io::DecodeDepthImage(bytes, 1000.0);
  return 0;
}
