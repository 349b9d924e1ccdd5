// File: server/logging.h
//
// Structured log lines: one JSON object per line on stderr, with "ts" (RFC 3339
// UTC), "level" and "event" first, then the event's fields. Lines from
// concurrent threads never interleave.
//
//   Log(LogLevel::kInfo, "listening", {{"address", "127.0.0.1:50051"}});
//   //
//   {"ts":"2026-12-13T09:00:00.123Z","level":"info","event":"listening","address":"127.0.0.1:50051"}

#ifndef DISCERN_SERVER_LOGGING_H_
#define DISCERN_SERVER_LOGGING_H_

#include <string>
#include <string_view>

#include "nlohmann/json.hpp"

namespace discern::server {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

// Lines below `level` are dropped (default kInfo).
void SetLogLevel(LogLevel level);
// "debug", "info", "warning" or "error" (config.log_level, which Validate
// checks); anything else is kInfo.
LogLevel ParseLogLevel(std::string_view level);
// The JSON line (without newline) Log would write.
std::string FormatLogLine(LogLevel level, std::string_view event,
                          const nlohmann::json& fields);
void Log(LogLevel level, std::string_view event,
         const nlohmann::json& fields = nlohmann::json::object());

// Log for events a client can cause at will (unparsable requests, protobuf's
// complaints about them): per event, a burst of kLogBurst lines, then one line
// per second; a line written after others were dropped carries "suppressed":
// N, the number dropped since the previous one. Returns whether it wrote.
inline constexpr int kLogBurst = 5;
bool LogRateLimited(LogLevel level, std::string_view event,
                    nlohmann::json fields = nlohmann::json::object());

// Routes protobuf's own log lines (for instance "String field ... contains
// invalid UTF-8 data when parsing a protocol buffer"), which it writes raw to
// stderr, into Log as event "protobuf" (level, file, line, message), rate
// limited. Process-wide; idempotent.
void RouteProtobufLogs();

}  // namespace discern::server

#endif  // DISCERN_SERVER_LOGGING_H_
