// File: server/server_config.cc

#include "server/server_config.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/common/memory.h"
#include "core/io/yaml_text.h"
#include "core/store/model_store.h"
#include "yaml-cpp/yaml.h"

namespace discern::server {
namespace {

template <typename T>
std::function<void(const YAML::Node&)> Setter(T* field) {
  return [field](const YAML::Node& node) { *field = node.as<T>(); };
}

// The text of the config file, at most kMaxConfigBytes. Read as a stream, so
// a pipe (--config=/dev/stdin) works as a regular file does.
constexpr size_t kMaxConfigBytes = size_t{1} << 20;
absl::StatusOr<std::string> ReadConfigText(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return absl::NotFoundError(
        absl::StrCat("config: ", path, " does not exist"));
  if (std::filesystem::is_directory(path, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, " is a directory"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, " cannot be opened for reading"));
  }
  // A config file is a few hundred bytes; the cap keeps a wrong path (a
  // model database, a log, a device) from being read whole.
  std::string text(kMaxConfigBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, " could not be read"));
  }
  text.resize(static_cast<size_t>(in.gcount()));
  if (text.size() > kMaxConfigBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, ": more than ", kMaxConfigBytes,
                     " bytes; at most ", kMaxConfigBytes, " are read"));
  }
  return text;
}

}  // namespace

absl::Status LoadConfigFile(const std::string& path, ServerConfig* config) {
  absl::StatusOr<std::string> text = ReadConfigText(path);
  if (!text.ok()) return text.status();
  YAML::Node root;
  try {
    root = YAML::Load(*text);
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, ": ", e.what()));
  }
  // YAML::Load keeps the first document only: a key less indented than the
  // first one, or anything after a '---', would be dropped without a word.
  // Checked before an empty first document is accepted as "no settings".
  if (absl::Status single =
          io::CheckSingleYamlDocument(*text, "a config is one mapping");
      !single.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, ": ", single.message()));
  }
  if (root.IsNull()) return absl::OkStatus();
  if (!root.IsMap())
    return absl::InvalidArgumentError(
        absl::StrCat("config: ", path, ": the top level must be a map"));
  ServerConfig& c = *config;
  const std::map<std::string, std::function<void(const YAML::Node&)>> setters =
      {
          {"host", Setter(&c.host)},
          {"port", Setter(&c.port)},
          {"metrics_host", Setter(&c.metrics_host)},
          {"metrics_port", Setter(&c.metrics_port)},
          {"model_store", Setter(&c.model_store)},
          {"model_store_password_file", Setter(&c.model_store_password_file)},
          {"worker_threads", Setter(&c.worker_threads)},
          {"max_concurrent_analyses", Setter(&c.max_concurrent_analyses)},
          {"max_streams", Setter(&c.max_streams)},
          {"max_streams_per_peer", Setter(&c.max_streams_per_peer)},
          {"stream_first_message_timeout_s",
           Setter(&c.stream_first_message_timeout_s)},
          {"stream_idle_timeout_s", Setter(&c.stream_idle_timeout_s)},
          {"default_queued_frames", Setter(&c.default_queued_frames)},
          {"max_queued_frames", Setter(&c.max_queued_frames)},
          {"max_receive_message_bytes", Setter(&c.max_receive_message_bytes)},
          {"max_send_message_bytes", Setter(&c.max_send_message_bytes)},
          {"stream_window_bytes", Setter(&c.stream_window_bytes)},
          {"tls_cert_file", Setter(&c.tls_cert_file)},
          {"tls_key_file", Setter(&c.tls_key_file)},
          {"tls_client_ca_file", Setter(&c.tls_client_ca_file)},
          {"auth_tokens", Setter(&c.auth_tokens)},
          {"auth_token_file", Setter(&c.auth_token_file)},
          {"shutdown_grace_s", Setter(&c.shutdown_grace_s)},
          {"max_connection_age_s", Setter(&c.max_connection_age_s)},
          {"max_connection_age_grace_s", Setter(&c.max_connection_age_grace_s)},
          {"retain_freed_memory_mb", Setter(&c.retain_freed_memory_mb)},
          {"malloc_arenas", Setter(&c.malloc_arenas)},
          {"log_level", Setter(&c.log_level)},
      };
  std::set<std::string> seen;
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>("");
    auto it = setters.find(key);
    if (it == setters.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("config: ", path, ": unknown key \"", key, "\""));
    }
    // yaml-cpp keeps both entries of a repeated key (the later one would win,
    // silently), so a repeat is an error.
    if (!seen.insert(key).second) {
      return absl::InvalidArgumentError(absl::StrCat(
          "config: ", path, ": key \"", key, "\" appears more than once"));
    }
    try {
      it->second(entry.second);
    } catch (const YAML::Exception& e) {
      return absl::InvalidArgumentError(absl::StrCat(
          "config: ", path, ": ", key, ": wrong type (", e.what(), ")"));
    }
  }
  return absl::OkStatus();
}

absl::Status Validate(const ServerConfig& c) {
  auto bad = [](const char* field, const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", why));
  };
  if (c.host.empty()) return bad("host", "empty");
  if (c.port < 0 || c.port > 65535)
    return bad("port", absl::StrCat(c.port, " is outside [0, 65535]"));
  if (c.metrics_port < -1 || c.metrics_port > 65535) {
    return bad("metrics_port",
               absl::StrCat(c.metrics_port, " is outside [-1, 65535]"));
  }
  if (c.model_store.empty()) return bad("model_store", "empty");
  if (c.retain_freed_memory_mb < 0 || c.retain_freed_memory_mb > 2047) {
    return bad("retain_freed_memory_mb",
               absl::StrCat(c.retain_freed_memory_mb, " is outside [0, 2047]"));
  }
  if (c.malloc_arenas < -1 || c.malloc_arenas > common::kMaxMallocArenas) {
    return bad("malloc_arenas",
               absl::StrCat(c.malloc_arenas, " is outside [-1, ",
                            common::kMaxMallocArenas, "]"));
  }
  if (c.worker_threads < 1) return bad("worker_threads", "must be >= 1");
  if (c.max_concurrent_analyses < 1)
    return bad("max_concurrent_analyses", "must be >= 1");
  if (c.max_streams < 1) return bad("max_streams", "must be >= 1");
  if (c.max_streams_per_peer < 0)
    return bad("max_streams_per_peer", "must be >= 0");
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"stream_first_message_timeout_s",
                                       c.stream_first_message_timeout_s},
        {"stream_idle_timeout_s", c.stream_idle_timeout_s}}) {
    if (!(value >= 0.0 && value <= 86400.0))
      return bad(name, absl::StrCat(value, " is outside [0, 86400]"));
  }
  if (c.default_queued_frames < 1)
    return bad("default_queued_frames", "must be >= 1");
  if (c.max_queued_frames < c.default_queued_frames)
    return bad("max_queued_frames", "must be >= default_queued_frames");
  constexpr int64_t kMaxMessage = (int64_t{1} << 31) - 1;
  if (c.max_receive_message_bytes < 4096 ||
      c.max_receive_message_bytes > kMaxMessage) {
    return bad("max_receive_message_bytes",
               absl::StrCat(c.max_receive_message_bytes,
                            " is outside [4096, 2^31 - 1]"));
  }
  if (c.max_send_message_bytes < 4096 ||
      c.max_send_message_bytes > kMaxMessage) {
    return bad(
        "max_send_message_bytes",
        absl::StrCat(c.max_send_message_bytes, " is outside [4096, 2^31 - 1]"));
  }
  if (!(c.stream_window_bytes == 0 ||
        (c.stream_window_bytes >= 65535 &&
         c.stream_window_bytes <= std::numeric_limits<int32_t>::max()))) {
    return bad("stream_window_bytes",
               absl::StrCat(c.stream_window_bytes,
                            " is neither 0 nor inside [65535, 2147483647]"));
  }
  if (c.tls_cert_file.empty() != c.tls_key_file.empty()) {
    return bad("tls_cert_file", "tls_cert_file and tls_key_file go together");
  }
  if (!c.tls_client_ca_file.empty() && c.tls_cert_file.empty()) {
    return bad("tls_client_ca_file",
               "mutual TLS needs tls_cert_file and tls_key_file too");
  }
  if (!(c.shutdown_grace_s >= 0.0 && c.shutdown_grace_s <= 3600.0)) {
    return bad("shutdown_grace_s",
               absl::StrCat(c.shutdown_grace_s, " is outside [0, 3600]"));
  }
  // A week at most: gRPC takes milliseconds as an int.
  constexpr double kMaxConnectionAgeS = 7 * 24 * 3600.0;
  if (!(c.max_connection_age_s >= 0.0 &&
        c.max_connection_age_s <= kMaxConnectionAgeS)) {
    return bad("max_connection_age_s",
               absl::StrCat(c.max_connection_age_s, " is outside [0, 604800]"));
  }
  if (!(c.max_connection_age_grace_s == -1.0 ||
        (c.max_connection_age_grace_s >= 0.0 &&
         c.max_connection_age_grace_s <= kMaxConnectionAgeS))) {
    return bad("max_connection_age_grace_s",
               absl::StrCat(c.max_connection_age_grace_s,
                            " is neither -1 nor inside [0, 604800]"));
  }
  if (c.log_level != "debug" && c.log_level != "info" &&
      c.log_level != "warning" && c.log_level != "error") {
    return bad("log_level",
               absl::StrCat("\"", c.log_level,
                            "\" is not debug, info, warning or error"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ServiceOptions> ServiceOptionsFor(const ServerConfig& c) {
  ServiceOptions o;
  o.worker_threads = c.worker_threads;
  o.max_concurrent_analyses = c.max_concurrent_analyses;
  o.max_streams = c.max_streams;
  o.max_streams_per_peer = c.max_streams_per_peer;
  o.stream_first_message_timeout_s = c.stream_first_message_timeout_s;
  o.stream_idle_timeout_s = c.stream_idle_timeout_s;
  o.default_queued_frames = c.default_queued_frames;
  o.max_queued_frames = c.max_queued_frames;
  o.tokens = c.auth_tokens;
  if (!c.auth_token_file.empty()) {
    std::ifstream in(c.auth_token_file);
    if (!in)
      return absl::NotFoundError(
          absl::StrCat("auth_token_file: cannot read ", c.auth_token_file));
    std::string line;
    while (std::getline(in, line)) {
      const std::string token(absl::StripAsciiWhitespace(line));
      if (!token.empty() && token[0] != '#') o.tokens.push_back(token);
    }
    if (o.tokens.empty())
      return absl::InvalidArgumentError("auth_token_file: holds no token");
  }
  o.version = c.version;
  o.model_store_backend = store::ModelStore::IsPostgresLocation(c.model_store)
                              ? "postgresql"
                              : "sqlite";
  o.max_receive_message_bytes =
      static_cast<uint64_t>(c.max_receive_message_bytes);
  o.max_send_message_bytes = static_cast<uint64_t>(c.max_send_message_bytes);
  o.tls = !c.tls_cert_file.empty();
  o.stream_window_bytes = static_cast<uint64_t>(c.stream_window_bytes);
  // The builder only ages connections for a positive age (server.cc), and
  // only bounds the grace for a non-negative one.
  o.max_connection_age_s = std::max(c.max_connection_age_s, 0.0);
  o.max_connection_age_grace_s =
      o.max_connection_age_s > 0.0 && c.max_connection_age_grace_s >= 0.0
          ? c.max_connection_age_grace_s
          : -1.0;
  return o;
}

}  // namespace discern::server
