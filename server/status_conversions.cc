// File: server/status_conversions.cc

#include "server/status_conversions.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace discern::server {

namespace {

// The length of the valid UTF-8 sequence at text[i], or 0 if there is none.
size_t Utf8Length(absl::string_view text, size_t i) {
  const auto byte = [&](size_t k) {
    return static_cast<unsigned char>(text[k]);
  };
  const unsigned char c = byte(i);
  size_t n = c < 0x80           ? 1
             : (c >> 5) == 0x6  ? 2
             : (c >> 4) == 0xE  ? 3
             : (c >> 3) == 0x1E ? 4
                                : 0;
  if (n == 0 || i + n > text.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  }
  return n;
}

void AppendValidUtf8(absl::string_view text, std::string* out) {
  for (size_t i = 0; i < text.size();) {
    const size_t n = Utf8Length(text, i);
    if (n == 0) {
      out->push_back('?');
      ++i;
    } else {
      out->append(text.data() + i, n);
      i += n;
    }
  }
}

// Quoted tokens ("..." or '...') over kMaxQuotedBytes keep their first 48 bytes
// and say how long they were: client strings (parameter names, labels, ids) are
// quoted in the messages, often more than once.
std::string ShortenQuoted(absl::string_view message) {
  constexpr size_t kMaxQuotedBytes = 64, kKeep = 48;
  std::string out;
  size_t i = 0;
  while (i < message.size()) {
    const size_t open = message.find_first_of("\"'", i);
    if (open == absl::string_view::npos) break;
    const size_t close = message.find(message[open], open + 1);
    if (close == absl::string_view::npos) break;
    out.append(message.data() + i, open + 1 - i);
    const absl::string_view token = message.substr(open + 1, close - open - 1);
    if (token.size() > kMaxQuotedBytes) {
      size_t keep = kKeep;
      while (keep > 0 &&
             (static_cast<unsigned char>(token[keep]) & 0xC0) == 0x80)
        --keep;
      out.append(token.data(), keep);
      absl::StrAppend(&out, "...(", token.size(), " bytes)");
    } else {
      out.append(token.data(), token.size());
    }
    out.push_back(message[open]);
    i = close + 1;
  }
  if (i < message.size()) out.append(message.data() + i, message.size() - i);
  return out;
}

}  // namespace

std::string ClientErrorMessage(absl::string_view original) {
  constexpr size_t kHead = 300, kTail = 180;
  std::string out;
  const std::string shortened = original.size() > kMaxErrorMessageBytes
                                    ? ShortenQuoted(original)
                                    : std::string(original);
  const absl::string_view message = shortened;
  if (message.size() <= kMaxErrorMessageBytes) {
    AppendValidUtf8(message, &out);
    return out;
  }
  size_t head = kHead;  // back to the start of a sequence
  while (head > 0 && (static_cast<unsigned char>(message[head]) & 0xC0) == 0x80)
    --head;
  size_t tail = message.size() - kTail;  // on to the start of a sequence
  while (tail < message.size() &&
         (static_cast<unsigned char>(message[tail]) & 0xC0) == 0x80)
    ++tail;
  AppendValidUtf8(message.substr(0, head), &out);
  out += absl::StrCat(" ... [", tail - head, " bytes cut] ... ");
  AppendValidUtf8(message.substr(tail), &out);
  return out;
}

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      ClientErrorMessage(status.message()));
}

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      status.error_message());
}

void ToFrameError(const absl::Status& status, v1::FrameError* error) {
  error->set_code(static_cast<int>(status.code()));
  error->set_message(ClientErrorMessage(status.message()));
}

absl::Status FromFrameError(const v1::FrameError& error) {
  if (error.code() == 0) return absl::OkStatus();
  if (error.code() < 0 || error.code() > 16) {
    return absl::UnknownError("frame error with code " +
                              std::to_string(error.code()) + ": " +
                              error.message());
  }
  return absl::Status(static_cast<absl::StatusCode>(error.code()),
                      error.message());
}

const char* GrpcCodeName(int code) {
  static constexpr const char* kNames[] = {"OK",
                                           "CANCELLED",
                                           "UNKNOWN",
                                           "INVALID_ARGUMENT",
                                           "DEADLINE_EXCEEDED",
                                           "NOT_FOUND",
                                           "ALREADY_EXISTS",
                                           "PERMISSION_DENIED",
                                           "RESOURCE_EXHAUSTED",
                                           "FAILED_PRECONDITION",
                                           "ABORTED",
                                           "OUT_OF_RANGE",
                                           "UNIMPLEMENTED",
                                           "INTERNAL",
                                           "UNAVAILABLE",
                                           "DATA_LOSS",
                                           "UNAUTHENTICATED"};
  if (code < 0 || code > 16) return "UNKNOWN";
  return kNames[code];
}

}  // namespace discern::server
