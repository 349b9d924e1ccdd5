// File: client/proto_convert.h
//
// The client's side of the wire: core frames (core/common/rgbd_frame.h) to
// discern.v1.Frame messages, and discern.v1.AnalyzeResult messages back to
// FrameResult (core result types). Both use the conversions the server uses too
// (proto/wire_conversions.h); this file adds what only the client does (keeping
// one pipeline's structures, re-pointing detections).
//
//   DISCERN_ASSIGN_OR_RETURN(v1::Frame wire, FrameToProto(frame, {.encode_png =
//   true})); DISCERN_ASSIGN_OR_RETURN(FrameResult r,
//   FrameResultFromProto(response.result()));

#ifndef DISCERN_CLIENT_PROTO_CONVERT_H_
#define DISCERN_CLIENT_PROTO_CONVERT_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/rgbd_frame.h"
#include "discern/v1/discern_service.pb.h"
#include "proto/wire_conversions.h"

namespace discern::client {

// The wire form of a frame: raw or PNG-encoded (FrameEncoding::encode_png).
using WireOptions = wire::FrameEncoding;
using wire::FrameToProto;

struct ResultOptions {
  // Keep the structures of this pipeline (the one the label image belongs to);
  // UNSPECIFIED = the pipeline of the result's first structure.
  v1::Pipeline pipeline = v1::PIPELINE_UNSPECIFIED;
};

// The client's form of a result: the chosen pipeline's structures with their
// masks cut to their boxes, every plane and detection (detection -> structure
// indices re-pointed into the kept structures, -1 when the structure was
// dropped), timings, warnings, the decoded label image. Errors
// (kInvalidArgument naming the field): an image size of 0, a mask of another
// size than the image or whose counts do not sum to it, a label image that is
// not a 16-bit one-channel PNG of the image's size, a detection index out of
// range.
absl::StatusOr<FrameResult> FrameResultFromProto(
    const v1::AnalyzeResult& result, const ResultOptions& options = {});

// absl::Status of a gRPC status / a per-frame stream error (codes are the same
// numbers).
absl::Status FromFrameError(const v1::FrameError& error);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_PROTO_CONVERT_H_
