// File: server/status_conversions.h
//
// absl::Status <-> grpc::Status and the per-frame error of a stream result.
// absl::StatusCode values are the gRPC codes (absl/status/status.h), so the
// mapping keeps the code and the message.
//
//   if (!frame.ok()) return ToGrpcStatus(frame.status());

#ifndef DISCERN_SERVER_STATUS_CONVERSIONS_H_
#define DISCERN_SERVER_STATUS_CONVERSIONS_H_

#include "absl/status/status.h"
#include "discern/v1/scene.pb.h"
#include "grpcpp/support/status.h"

namespace discern::server {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

// The FrameError of a failed frame (code number and message).
void ToFrameError(const absl::Status& status, v1::FrameError* error);
absl::Status FromFrameError(const v1::FrameError& error);

// "INVALID_ARGUMENT", "OK", ... (the canonical upper-case gRPC names, for logs
// and metrics labels).
const char* GrpcCodeName(int code);

}  // namespace discern::server

#endif  // DISCERN_SERVER_STATUS_CONVERSIONS_H_
