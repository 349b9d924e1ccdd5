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

}  // namespace discern::server

#endif  // DISCERN_SERVER_LOGGING_H_
