// Fuzz target: bytes a client sends on the wire. Parsed as a
// discern.v1.AnalyzeRequest, then converted exactly as the service does
// (FrameFromProto, OptionsFromProto); the same bytes parsed as an AnalyzeResult
// go through SceneResultFromProto (the client's decoder of server answers). Any
// outcome is fine except a crash, a sanitizer report or an exception.

#include <cstddef>
#include <cstdint>

#include "discern/v1/discern_service.pb.h"
#include "server/proto_conversions.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  discern::v1::AnalyzeRequest request;
  if (request.ParseFromArray(data, static_cast<int>(size))) {
    (void)discern::server::FrameFromProto(request.frame());
    (void)discern::server::OptionsFromProto(request.options());
  }
  discern::v1::AnalyzeResult result;
  if (result.ParseFromArray(data, static_cast<int>(size))) {
    (void)discern::server::SceneResultFromProto(result);
  }
  return 0;
}
