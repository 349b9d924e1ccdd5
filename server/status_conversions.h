// File: server/status_conversions.h
//
// absl::Status <-> grpc::Status and the per-frame error of a stream result.
// absl::StatusCode values are the gRPC codes (absl/status/status.h), so the
// mapping keeps the code and the message.
//
//   if (!frame.ok()) return ToGrpcStatus(frame.status());

#ifndef DISCERN_SERVER_STATUS_CONVERSIONS_H_
#define DISCERN_SERVER_STATUS_CONVERSIONS_H_

#include <cstddef>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "discern/v1/scene.pb.h"
#include "grpcpp/support/status.h"

namespace discern::server {

// Error messages that reach a client are at most about this long. A longer
// message first has its quoted tokens ("..." or '...') over 64 bytes (client
// strings such as parameter names, labels and ids are quoted) cut to their
// first 48 bytes and their length ("kkk...(100009 bytes)"); if it is still too
// long it keeps its first 300 and last 180 bytes around "... [N bytes cut]
// ...", so that the field named at the front and the reason at the end survive,
// and gRPC's status metadata limit is never hit.
inline constexpr size_t kMaxErrorMessageBytes = 512;

// `message` cut as above, at UTF-8 sequence boundaries, with invalid UTF-8
// bytes replaced by '?' (FrameError.message is a proto3 string).
std::string ClientErrorMessage(absl::string_view message);

// Code and ClientErrorMessage of the message.
grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

// The FrameError of a failed frame (code number and ClientErrorMessage).
void ToFrameError(const absl::Status& status, v1::FrameError* error);
absl::Status FromFrameError(const v1::FrameError& error);

// "INVALID_ARGUMENT", "OK", ... (the canonical upper-case gRPC names, for logs
// and metrics labels).
const char* GrpcCodeName(int code);

}  // namespace discern::server

#endif  // DISCERN_SERVER_STATUS_CONVERSIONS_H_
