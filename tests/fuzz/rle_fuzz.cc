// Fuzz target: COCO RLE masks from outside. The bytes as JSON through the
// client's RleFromJson and DecodeRle, and the bytes as a
// discern.v1.RunLengthMask through the server-side RleToMask.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "client/rle.h"
#include "discern/v1/scene.pb.h"
#include "nlohmann/json.hpp"
#include "server/proto_conversions.h"

namespace {
// Masks beyond this many pixels are valid but only cost the fuzzer time (the
// decoders allocate h * w bytes).
constexpr int64_t kMaxFuzzPixels = int64_t{1} << 22;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json json =
      nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!json.is_discarded()) {
    absl::StatusOr<discern::client::CocoRle> rle =
        discern::client::RleFromJson(json);
    if (rle.ok() && int64_t{rle->height} * rle->width <= kMaxFuzzPixels) {
      (void)discern::client::DecodeRle(*rle);
      (void)discern::client::RleArea(*rle);
      (void)discern::client::RleBoundingBox(*rle);
    }
  }
  discern::v1::RunLengthMask mask;
  // Both sides are uint32: their product as uint64 cannot overflow (as int64
  // it could: found by the fuzzer's UBSan, kept in regressions/rle/).
  if (mask.ParseFromArray(data, static_cast<int>(size)) &&
      uint64_t{mask.height()} * uint64_t{mask.width()} <=
          static_cast<uint64_t>(kMaxFuzzPixels)) {
    (void)discern::server::RleToMask(mask, "mask");
  }
  return 0;
}
