// File: server/result_size.h
//
// Keeps every result within the send limit: a result whose serialized size
// exceeds max_send_message_bytes would make gRPC fail the whole call (a stream
// then loses every later frame) and, beyond 2 GiB, abort in protobuf's
// serializer. FitResultToSize cuts the largest repeated parts instead, in a
// fixed order, and says so in the result (truncated, truncated_reason).
//
//   FitResultToSize(options.max_send_message_bytes, response.mutable_result());

#ifndef DISCERN_SERVER_RESULT_SIZE_H_
#define DISCERN_SERVER_RESULT_SIZE_H_

#include <cstddef>
#include <cstdint>
#include <string>

#include "discern/v1/scene.pb.h"

namespace discern::server {

// Bytes kept free below the limit for the message that wraps the result
// (AnalyzeResponse / StreamAnalyzeResponse: a tag and a length) and for
// truncated_reason.
inline constexpr uint64_t kResultSizeReserveBytes = 1024;

// Leaves `result` unchanged when its serialized size is at most
// `max_send_bytes` - kResultSizeReserveBytes. Otherwise removes, until it fits:
// structure masks (lowest rank first), the label image, the object image,
// structure features
// (lowest rank first), whole structures (lowest rank first), detections (last
// first), planes (last first), warnings, dropped_frame_ids (the count in
// dropped_frames_before stays), timings; then sets truncated and
// truncated_reason ("result of N bytes exceeds max_send_message_bytes M; cut:
// ..."). Indices between structures and detections are kept consistent (-1
// for a removed partner). frame_id, timestamp_ns, error, image size and the
// dropped count are never removed; with frame_id and the error message within
// their caps (256 bytes each and a few hundred) any limit of 4096 bytes or more
// is met. Returns true when something was cut.
bool FitResultToSize(uint64_t max_send_bytes, v1::AnalyzeResult* result);

// Cuts `text` to at most `max_bytes` without splitting a UTF-8 sequence (a
// proto3 string must stay valid UTF-8, or the peer cannot parse the message);
// the memory of a longer text is released.
void TruncateUtf8(size_t max_bytes, std::string* text);

}  // namespace discern::server

#endif  // DISCERN_SERVER_RESULT_SIZE_H_
