// File: server/logging.cc

#include "server/logging.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <map>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/stubs/logging.h"

namespace discern::server {
namespace {

std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
absl::Mutex g_out_mu;

const char* LevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kError:
      return "error";
  }
  return "info";
}

// Token buckets per event: kLogBurst tokens, one more per second.
struct Bucket {
  double tokens = kLogBurst;
  absl::Time refilled = absl::InfinitePast();
  int64_t suppressed = 0;
};
absl::Mutex g_buckets_mu;
std::map<std::string, Bucket, std::less<>>* g_buckets ABSL_GUARDED_BY(
    g_buckets_mu) = new std::map<std::string, Bucket, std::less<>>;

void ProtobufLogHandler(google::protobuf::LogLevel level, const char* filename,
                        int line, const std::string& message) {
  LogLevel ours = LogLevel::kInfo;
  switch (level) {
    case google::protobuf::LOGLEVEL_INFO:
      ours = LogLevel::kInfo;
      break;
    case google::protobuf::LOGLEVEL_WARNING:
      ours = LogLevel::kWarning;
      break;
    default:
      ours = LogLevel::kError;
      break;
  }
  nlohmann::json fields = {{"protobuf_level", static_cast<int>(level)},
                           {"file", filename == nullptr ? "" : filename},
                           {"line", line},
                           {"message", message.substr(0, 512)}};
  if (level == google::protobuf::LOGLEVEL_FATAL) {
    Log(ours, "protobuf", fields);  // protobuf aborts next: never dropped
  } else {
    LogRateLimited(ours, "protobuf", std::move(fields));
  }
}

}  // namespace

bool LogRateLimited(LogLevel level, std::string_view event,
                    nlohmann::json fields) {
  if (static_cast<int>(level) < g_level.load()) return false;
  int64_t suppressed = 0;
  {
    const absl::Time now = absl::Now();
    absl::MutexLock lock(&g_buckets_mu);
    auto it = g_buckets->find(event);
    if (it == g_buckets->end())
      it = g_buckets->emplace(std::string(event), Bucket{}).first;
    Bucket& b = it->second;
    if (b.refilled != absl::InfinitePast()) {
      b.tokens = std::min<double>(
          kLogBurst, b.tokens + absl::ToDoubleSeconds(now - b.refilled));
    }
    b.refilled = now;
    if (b.tokens < 1.0) {
      ++b.suppressed;
      return false;
    }
    b.tokens -= 1.0;
    suppressed = b.suppressed;
    b.suppressed = 0;
  }
  if (suppressed > 0 && fields.is_object()) fields["suppressed"] = suppressed;
  Log(level, event, fields);
  return true;
}

void RouteProtobufLogs() {
  google::protobuf::SetLogHandler(&ProtobufLogHandler);
}

void SetLogLevel(LogLevel level) { g_level = static_cast<int>(level); }

LogLevel ParseLogLevel(std::string_view level) {
  if (level == "debug") return LogLevel::kDebug;
  if (level == "warning") return LogLevel::kWarning;
  if (level == "error") return LogLevel::kError;
  return LogLevel::kInfo;
}

std::string FormatLogLine(LogLevel level, std::string_view event,
                          const nlohmann::json& fields) {
  // nlohmann::ordered_json keeps ts/level/event first.
  nlohmann::ordered_json line;
  line["ts"] = absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(),
                                absl::UTCTimeZone());
  line["level"] = LevelName(level);
  line["event"] = std::string(event);
  if (fields.is_object()) {
    for (auto it = fields.begin(); it != fields.end(); ++it)
      line[it.key()] = it.value();
  }
  return line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void Log(LogLevel level, std::string_view event, const nlohmann::json& fields) {
  if (static_cast<int>(level) < g_level.load()) return;
  const std::string text = FormatLogLine(level, event, fields);
  absl::MutexLock lock(&g_out_mu);
  std::fprintf(stderr, "%s\n", text.c_str());
  std::fflush(stderr);
}

}  // namespace discern::server
