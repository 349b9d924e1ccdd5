// File: server/request_path.h
//
// What the service does with a client's bytes before the pipeline sees them,
// as plain functions (no gRPC call, no threads), so that tests and the fuzz
// targets (tests/fuzz/request_fuzz.cc) run exactly the server's code:
//
//   Analyze:        ParseRequest -> OptionsFromProto (pipeline::Validate) ->
//                   DecodeFrame (CheckPrerequisites, then FrameFromProto)
//   StreamAnalyze:  ParseRequest -> ReceiveStreamMessage (on receipt: the
//                   frame_id cap, the message's options) -> ... queued ... ->
//                   DecodeFrame with the options in effect for the frame
//
// DiscernService calls these pieces where it runs them (a stream parses and
// receives on gRPC's thread and decodes on a worker); AnalyzeRequestPath and
// StreamRequestPath chain them the same way for one message.
//
//   v1::AnalyzeRequest request;
//   DISCERN_RETURN_IF_ERROR(ParseRequest(bytes, "Analyze", peer, &request));
//   DISCERN_ASSIGN_OR_RETURN(pipeline::PipelineOptions options,
//                            OptionsFromProto(request.options()));
//   DISCERN_ASSIGN_OR_RETURN(RgbdFrame frame,
//                            DecodeFrame(request.frame(), options));

#ifndef DISCERN_SERVER_REQUEST_PATH_H_
#define DISCERN_SERVER_REQUEST_PATH_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/pipeline/pipeline.h"
#include "discern/v1/discern_service.pb.h"
#include "discern/v1/frame.pb.h"
#include "google/protobuf/message.h"
#include "grpcpp/support/byte_buffer.h"

namespace discern::server {

// `bytes` parsed as `message` (any discern.v1 request), or INVALID_ARGUMENT
// "cannot parse request: its N bytes are not a valid <type> (...)" and a
// rate-limited "unparsable_request" log line naming `method` and `peer`.
absl::Status ParseRequest(const grpc::ByteBuffer& bytes, const char* method,
                          const std::string& peer,
                          google::protobuf::Message* message);

// OK when the frame carries what every pipeline of `options` needs
// (pipeline::CheckFrameInputs), judged from the wire message alone (nothing is
// decoded). Tabletop and Hough + mean shift need range data, so a frame
// without depth image or point set is FAILED_PRECONDITION "<field>.range:
// tabletop needs range data (a depth image or a point cloud); the frame has
// none", naming the first such pipeline; structure discovery runs image-only
// on it.
absl::Status CheckPrerequisites(const pipeline::PipelineOptions& options,
                                const v1::Frame& frame,
                                const std::string& field = "frame");

// The core frame of `frame` for an analysis with `options`: the frame_id cap
// and CheckPrerequisites before anything is decoded, then FrameFromProto (its
// size checks read the image headers before decoding). A frame without a
// colour image gets FrameFromProto's "frame.color: missing" whatever the
// options.
// Missing intrinsics are derived (FrameFromProto) with a line in `warnings`.
absl::StatusOr<RgbdFrame> DecodeFrame(
    const v1::Frame& frame, const pipeline::PipelineOptions& options,
    const std::string& field = "frame",
    std::vector<std::string>* warnings = nullptr);

// One StreamAnalyze message as the stream takes it on receipt.
struct StreamMessage {
  // The message's frame. A frame_id over wire::kMaxFrameIdBytes is refused
  // here: the frame keeps only the id's first kMaxFrameIdBytes bytes (cut at a
  // UTF-8 boundary) and its timestamp, the rest is freed.
  v1::Frame frame;
  // The frame fails with this (an over-long frame_id, else invalid options);
  // OK otherwise.
  absl::Status error;
  // The message's options when it has valid ones (they replace the stream's
  // from this frame on); nullopt when it has none or invalid ones (the stream
  // keeps its previous options).
  std::optional<pipeline::PipelineOptions> options;
};

// Takes the frame out of `request` (its options stay, for the stream's mode
// and queue length).
StreamMessage ReceiveStreamMessage(v1::StreamAnalyzeRequest* request);

// The whole Analyze path of one request's bytes: what the pipeline would get.
struct DecodedRequest {
  pipeline::PipelineOptions options;
  RgbdFrame frame;
};
absl::StatusOr<DecodedRequest> AnalyzeRequestPath(
    const grpc::ByteBuffer& bytes);

// The whole StreamAnalyze path of one message's bytes in a stream whose
// options are `*stream_options` (updated when the message brings valid
// ones): the frame the pipeline would get, or the frame's error result's
// status.
absl::StatusOr<RgbdFrame> StreamRequestPath(
    const grpc::ByteBuffer& bytes, pipeline::PipelineOptions* stream_options);

}  // namespace discern::server

#endif  // DISCERN_SERVER_REQUEST_PATH_H_
