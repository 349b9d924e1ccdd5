// File: server/main.cc
//
// discern-server: flags (the only ABSL_FLAGs of the server), an optional YAML
// config file (--config; flags given on the command line, or by FLAGS_<name>
// environment variables read with --tryfromenv, override it), then
// DiscernServer until SIGTERM or SIGINT, which shut down gracefully within
// --shutdown_grace_s. Prints "discern-server listening on HOST:PORT" (and
// "discern-server metrics on HOST:PORT") on stdout once serving, so that --port
// 0 can be used by scripts.

#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/time.h"
#include "core/common/memory.h"
#include "server/logging.h"
#include "server/server.h"
#include "server/server_config.h"

ABSL_FLAG(std::string, config, "",
          "YAML config file (keys as the flags); flags given here override it");
ABSL_FLAG(std::string, host, "127.0.0.1",
          "listen address (0.0.0.0 for all interfaces)");
ABSL_FLAG(int, port, 50051, "gRPC port; 0 picks a free one and prints it");
ABSL_FLAG(std::string, metrics_host, "127.0.0.1",
          "address of the Prometheus metrics endpoint");
ABSL_FLAG(int, metrics_port, -1,
          "port of http://HOST:PORT/metrics; -1 off, 0 a free one (printed)");
ABSL_FLAG(std::string, model_store, "discern_models.db",
          "model store: a SQLite file (created when missing), or a PostgreSQL "
          "URI postgresql://user@host:5432/db?sslmode=verify-full shared by "
          "the replicas");
ABSL_FLAG(std::string, model_store_password_file, "",
          "PostgreSQL: file holding the password, used when the URI has none");
ABSL_FLAG(int, worker_threads, 2, "threads doing the analyses");
ABSL_FLAG(int, max_concurrent_analyses, 32,
          "unary calls admitted at once; beyond: RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_streams, 64,
          "StreamAnalyze calls open at once; beyond: RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_streams_per_peer, 16,
          "StreamAnalyze calls open at once from one client IP; 0 = no limit");
ABSL_FLAG(double, stream_first_message_timeout_s, 10.0,
          "seconds a stream may stay without a first message; 0 = forever");
ABSL_FLAG(double, stream_idle_timeout_s, 60.0,
          "seconds a stream may wait for the client's next message with "
          "nothing in progress; 0 = forever");
ABSL_FLAG(int, default_queued_frames, 4,
          "per-stream frame queue when the client asks for 0");
ABSL_FLAG(int, max_queued_frames, 64, "per-stream frame queue cap");
ABSL_FLAG(int64_t, max_receive_message_bytes, 16 << 20,
          "largest request message (default fits 1360x1024 RGB + depth)");
ABSL_FLAG(int64_t, max_send_message_bytes, 16 << 20,
          "largest response message");
ABSL_FLAG(std::string, tls_cert_file, "",
          "PEM server certificate chain (enables TLS)");
ABSL_FLAG(std::string, tls_key_file, "", "PEM server private key");
ABSL_FLAG(std::string, tls_client_ca_file, "",
          "PEM CA of client certificates (enables mutual TLS)");
ABSL_FLAG(std::string, auth_tokens, "",
          "comma-separated bearer tokens accepted (enables token auth)");
ABSL_FLAG(std::string, auth_token_file, "",
          "file of bearer tokens, one per line (enables token auth)");
ABSL_FLAG(int64_t, stream_window_bytes, 65535,
          "HTTP/2 receive window of each stream (bytes a client may send "
          "ahead of what the server reads); 0 = gRPC's automatic sizing");
ABSL_FLAG(double, shutdown_grace_s, 10.0,
          "seconds in-flight work may take to finish after SIGTERM/SIGINT");
ABSL_FLAG(double, max_connection_age_s, 300.0,
          "seconds a client connection lives before GOAWAY (the client "
          "reconnects and re-resolves); 0 = forever");
ABSL_FLAG(double, max_connection_age_grace_s, -1.0,
          "seconds calls open on an aged connection may continue; -1 = until "
          "they end");
ABSL_FLAG(int, retain_freed_memory_mb, 256,
          "freed memory kept for the next frames (MiB; 0 = glibc's defaults)");
ABSL_FLAG(int, malloc_arenas, -1,
          "glibc malloc arenas: -1 = one per core, 0 = glibc's default (8 per "
          "core); MALLOC_ARENA_MAX in the environment wins");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error");

namespace {

std::vector<std::string>
    g_args;  // argv as given, to tell which flags were on the command line

// The command-line value of `name` (`--name=v`, `-name=v`, `--name v`), or
// nullopt. Boolean flags may stand alone: then the value is "".
std::optional<std::string> CommandLineValue(absl::string_view name) {
  for (size_t i = 0; i < g_args.size(); ++i) {
    const std::string& arg = g_args[i];
    if (arg == "--") break;
    for (const char* dashes : {"--", "-"}) {
      const std::string flag = absl::StrCat(dashes, name);
      if (arg == flag) {
        return i + 1 < g_args.size() && g_args[i + 1].rfind("-", 0) != 0
                   ? g_args[i + 1]
                   : std::string();
      }
      if (absl::StartsWith(arg, flag + "=")) return arg.substr(flag.size() + 1);
    }
  }
  return std::nullopt;
}

// True when the flag was set by the command line, or by its FLAGS_<name>
// environment variable through --fromenv / --tryfromenv (abseil's names for
// "read these flags from the environment"; the container image uses them).
bool Given(const char* name) {
  if (CommandLineValue(name).has_value()) return true;
  if (std::getenv(absl::StrCat("FLAGS_", name).c_str()) == nullptr) {
    return false;
  }
  for (const char* list : {"fromenv", "tryfromenv"}) {
    const std::optional<std::string> names = CommandLineValue(list);
    if (!names.has_value()) continue;
    for (absl::string_view n : absl::StrSplit(*names, ',')) {
      if (absl::StripAsciiWhitespace(n) == name) return true;
    }
  }
  return false;
}

// Precedence: command line > FLAGS_<name> environment variables read with
// --fromenv / --tryfromenv > the --config file > the flag defaults. Flags
// override the config file only when given, so that a file's values are not
// reset to flag defaults.
void ApplyFlags(discern::server::ServerConfig& c, bool from_file) {
#define DISCERN_APPLY(field) \
  if (!from_file || Given(#field)) c.field = absl::GetFlag(FLAGS_##field)
  DISCERN_APPLY(host);
  DISCERN_APPLY(port);
  DISCERN_APPLY(metrics_host);
  DISCERN_APPLY(metrics_port);
  DISCERN_APPLY(model_store);
  DISCERN_APPLY(model_store_password_file);
  DISCERN_APPLY(worker_threads);
  DISCERN_APPLY(max_concurrent_analyses);
  DISCERN_APPLY(max_streams);
  DISCERN_APPLY(max_streams_per_peer);
  DISCERN_APPLY(stream_first_message_timeout_s);
  DISCERN_APPLY(stream_idle_timeout_s);
  DISCERN_APPLY(default_queued_frames);
  DISCERN_APPLY(max_queued_frames);
  DISCERN_APPLY(max_receive_message_bytes);
  DISCERN_APPLY(max_send_message_bytes);
  DISCERN_APPLY(stream_window_bytes);
  DISCERN_APPLY(tls_cert_file);
  DISCERN_APPLY(tls_key_file);
  DISCERN_APPLY(tls_client_ca_file);
  DISCERN_APPLY(auth_token_file);
  DISCERN_APPLY(shutdown_grace_s);
  DISCERN_APPLY(max_connection_age_s);
  DISCERN_APPLY(max_connection_age_grace_s);
  DISCERN_APPLY(retain_freed_memory_mb);
  DISCERN_APPLY(malloc_arenas);
  DISCERN_APPLY(log_level);
#undef DISCERN_APPLY
  if (!from_file || Given("auth_tokens")) {
    c.auth_tokens.clear();
    for (absl::string_view t : absl::StrSplit(absl::GetFlag(FLAGS_auth_tokens),
                                              ',', absl::SkipWhitespace())) {
      c.auth_tokens.emplace_back(t);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "discern-server: the discern.v1 gRPC service (see docs/server.md)");
  // --help lists the server's own flags (absl's default matches only files
  // named after the binary).
  absl::FlagsUsageConfig usage;
  usage.contains_help_flags = [](absl::string_view path) {
    return absl::StrContains(path, "server/");
  };
  usage.contains_helpshort_flags = usage.contains_help_flags;
  usage.normalize_filename = [](absl::string_view path) {
    const size_t at = path.rfind("server/");
    return std::string(at == absl::string_view::npos ? path : path.substr(at));
  };
  absl::SetFlagsUsageConfig(usage);
  g_args.assign(argv + 1, argv + argc);
  absl::ParseCommandLine(argc, argv);

  // Block the shutdown signals before any thread starts, so that every thread
  // inherits the mask and the main thread receives them in sigwait below.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  discern::server::ServerConfig config;
  const std::string config_file = absl::GetFlag(FLAGS_config);
  if (!config_file.empty()) {
    absl::Status loaded = discern::server::LoadConfigFile(config_file, &config);
    if (!loaded.ok()) {
      discern::server::Log(discern::server::LogLevel::kError, "config_error",
                           {{"error", loaded.ToString()}});
      return 2;
    }
  }
  ApplyFlags(config, !config_file.empty());
  if (absl::Status valid = discern::server::Validate(config); !valid.ok()) {
    discern::server::Log(discern::server::LogLevel::kError, "start_failed",
                         {{"error", valid.ToString()}});
    return 1;
  }
  // The level first, so that the allocator's lines below obey it too.
  discern::server::SetLogLevel(
      discern::server::ParseLogLevel(config.log_level));
  // Before the server's threads allocate (core/common/memory.h).
  if (absl::Status retained = discern::common::RetainFreedMemory(
          int64_t{config.retain_freed_memory_mb} << 20);
      !retained.ok()) {
    discern::server::Log(discern::server::LogLevel::kWarning,
                         "allocator_policy_not_applied",
                         {{"error", retained.ToString()}});
  }
  if (absl::Status arenas =
          discern::common::LimitMallocArenas(config.malloc_arenas);
      !arenas.ok()) {
    discern::server::Log(discern::server::LogLevel::kWarning,
                         "allocator_policy_not_applied",
                         {{"error", arenas.ToString()}});
  } else if (config.malloc_arenas != 0 &&
             discern::common::ArenaLimitFromEnvironment()) {
    discern::server::Log(
        discern::server::LogLevel::kInfo, "malloc_arenas_from_environment",
        {{"note",
          "MALLOC_ARENA_MAX / GLIBC_TUNABLES set the arena limit; "
          "malloc_arenas is not applied"}});
  }

  absl::StatusOr<std::unique_ptr<discern::server::DiscernServer>> server =
      discern::server::DiscernServer::Start(config);
  if (!server.ok()) {
    discern::server::Log(discern::server::LogLevel::kError, "start_failed",
                         {{"error", server.status().ToString()}});
    return 1;
  }
  std::printf("discern-server listening on %s\n", (*server)->address().c_str());
  if ((*server)->metrics_port() > 0) {
    std::printf("discern-server metrics on %s:%d\n",
                config.metrics_host.c_str(), (*server)->metrics_port());
  }
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  discern::server::Log(
      discern::server::LogLevel::kInfo, "signal",
      {{"signal", signal_number == SIGTERM ? "SIGTERM" : "SIGINT"}});
  (*server)->Shutdown(absl::Seconds(config.shutdown_grace_s));
  server->reset();
  return 0;
}
