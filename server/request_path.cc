// File: server/request_path.cc

#include "server/request_path.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "grpcpp/support/proto_buffer_reader.h"
#include "server/logging.h"
#include "server/proto_conversions.h"
#include "server/result_size.h"

namespace discern::server {
absl::Status ParseRequest(const grpc::ByteBuffer& bytes, const char* method,
                          const std::string& peer,
                          google::protobuf::Message* message) {
  grpc::ByteBuffer copy(bytes);  // shares the slices
  const size_t size = copy.Length();
  grpc::ProtoBufferReader reader(&copy);
  if (reader.status().ok() && message->ParseFromZeroCopyStream(&reader)) {
    return absl::OkStatus();
  }
  const std::string type = message->GetDescriptor()->full_name();
  LogRateLimited(LogLevel::kWarning, "unparsable_request",
                 {{"method", method},
                  {"type", type},
                  {"bytes", size},
                  {"peer", peer.substr(0, 128)}});
  return absl::InvalidArgumentError(absl::StrCat(
      "cannot parse request: its ", size, " bytes are not a valid ", type,
      " (truncated, not protobuf, a string field that is not UTF-8, or nested "
      "too deep)"));
}

absl::Status CheckPrerequisites(const pipeline::PipelineOptions& options,
                                const v1::Frame& frame,
                                const std::string& field) {
  const bool has_range = frame.has_range() && frame.range().data_case() !=
                                                  v1::RangeData::DATA_NOT_SET;
  return pipeline::CheckFrameInputs(options, has_range, field,
                                    frame.has_color());
}

absl::StatusOr<RgbdFrame> DecodeFrame(const v1::Frame& frame,
                                      const pipeline::PipelineOptions& options,
                                      const std::string& field,
                                      std::vector<std::string>* warnings) {
  DISCERN_RETURN_IF_ERROR(wire::CheckFrameId(frame.frame_id(), field));
  // A frame with neither colour nor range data gets FrameFromProto's
  // "missing" first.
  if (frame.has_color() || frame.has_range())
    DISCERN_RETURN_IF_ERROR(CheckPrerequisites(options, frame, field));
  return FrameFromProto(frame, field, warnings);
}

StreamMessage ReceiveStreamMessage(v1::StreamAnalyzeRequest* request) {
  StreamMessage message;
  message.frame = std::move(*request->mutable_frame());
  if (absl::Status id = wire::CheckFrameId(message.frame.frame_id(), "frame");
      !id.ok()) {
    // Only the id's first bytes and the timestamp are kept (for the error
    // result or the dropped-frame report); the rest is freed now.
    v1::Frame refused;
    refused.set_timestamp_ns(message.frame.timestamp_ns());
    refused.set_frame_id(std::move(*message.frame.mutable_frame_id()));
    TruncateUtf8(wire::kMaxFrameIdBytes, refused.mutable_frame_id());
    message.frame = std::move(refused);
    message.error = std::move(id);
  }
  if (request->has_options()) {
    absl::StatusOr<pipeline::PipelineOptions> options =
        OptionsFromProto(request->options());
    if (options.ok()) {
      message.options = *std::move(options);
    } else if (message.error.ok()) {
      message.error = options.status();
    }
  }
  return message;
}

absl::StatusOr<DecodedRequest> AnalyzeRequestPath(
    const grpc::ByteBuffer& bytes) {
  v1::AnalyzeRequest request;
  DISCERN_RETURN_IF_ERROR(ParseRequest(bytes, "Analyze", "", &request));
  DecodedRequest decoded;
  DISCERN_ASSIGN_OR_RETURN(decoded.options,
                           OptionsFromProto(request.options()));
  DISCERN_ASSIGN_OR_RETURN(decoded.frame,
                           DecodeFrame(request.frame(), decoded.options));
  return decoded;
}

absl::StatusOr<RgbdFrame> StreamRequestPath(
    const grpc::ByteBuffer& bytes, pipeline::PipelineOptions* stream_options) {
  v1::StreamAnalyzeRequest request;
  DISCERN_RETURN_IF_ERROR(ParseRequest(bytes, "StreamAnalyze", "", &request));
  StreamMessage message = ReceiveStreamMessage(&request);
  if (message.options.has_value())
    *stream_options = *std::move(message.options);
  DISCERN_RETURN_IF_ERROR(message.error);
  return DecodeFrame(message.frame, *stream_options);
}

}  // namespace discern::server
