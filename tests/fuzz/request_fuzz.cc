// Fuzz targets: a client's request bytes through the server's own request path
// (server/request_path.h), as gRPC hands them to the service: a
// grpc::ByteBuffer (here of two slices, so that parsing crosses a slice
// boundary) -> ParseRequest -> options (pipeline::Validate) -> the pipeline
// prerequisites -> the frame decoded with its size limits read from the
// headers. Everything up to the pipeline itself.
//
//   analyze_request (DISCERN_REQUEST_FUZZ_STREAM unset): the bytes as one
//       discern.v1.AnalyzeRequest (AnalyzeRequestPath).
//   stream_request (DISCERN_REQUEST_FUZZ_STREAM=1): the bytes as a stream's
//       discern.v1.StreamAnalyzeRequest: ReceiveStreamMessage (the frame_id
//       cap, the message's options), then DecodeFrame with the options in
//       force (StreamRequestPath).
//
// Any outcome is fine except a crash, a sanitizer report, an exception or a
// timeout; the seeds are AnalyzeRequests / StreamAnalyzeRequests of real
// frames (tests/fuzz/make_seeds.cc).

#include <cstddef>
#include <cstdint>

#include "grpcpp/support/byte_buffer.h"
#include "grpcpp/support/slice.h"
#include "server/request_path.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const char* bytes = reinterpret_cast<const char*>(data);
  const size_t cut = size / 3;
  grpc::Slice slices[2] = {grpc::Slice(bytes, cut),
                           grpc::Slice(bytes + cut, size - cut)};
  const grpc::ByteBuffer buffer(slices, 2);
#if DISCERN_REQUEST_FUZZ_STREAM
  discern::pipeline::PipelineOptions stream_options;
  (void)discern::server::StreamRequestPath(buffer, &stream_options);
#else
  (void)discern::server::AnalyzeRequestPath(buffer);
#endif
  return 0;
}
