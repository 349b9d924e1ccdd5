// File: server/server_config.h
//
// Everything discern-server can be told, as one struct: listen address, model
// store, limits, TLS, tokens, metrics, shutdown grace. Filled from an optional
// YAML file (LoadConfigFile), then from flags in main.cc (flags given on the
// command line win). Keys in the YAML file are the field names below.
//
//   ServerConfig config;
//   DISCERN_RETURN_IF_ERROR(LoadConfigFile("/etc/discern/server.yaml",
//   &config)); DISCERN_RETURN_IF_ERROR(Validate(config));

#ifndef DISCERN_SERVER_SERVER_CONFIG_H_
#define DISCERN_SERVER_SERVER_CONFIG_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "server/discern_service.h"

namespace discern::server {

struct ServerConfig {
  std::string host =
      "127.0.0.1";  // listen address ("0.0.0.0" / "[::]" for all interfaces)
  int port =
      50051;  // 0 = pick a free port (printed on stdout). Range: [0, 65535].
  // Prometheus text metrics over HTTP at
  // http://metrics_host:metrics_port/metrics; -1 = off, 0 = a free port.
  std::string metrics_host = "127.0.0.1";
  int metrics_port = -1;
  // The model store: a SQLite file (created when missing; ":memory:" =
  // private), or a PostgreSQL libpq URI "postgresql://user@host/db?sslmode=..."
  // shared by every replica (docs/deploy.md).
  std::string model_store = "discern_models.db";
  // PostgreSQL: a file holding the password (only the password; a trailing
  // newline is ignored), used when the URI has none. libpq's PGPASSWORD,
  // PGPASSFILE and ~/.pgpass work too.
  std::string model_store_password_file;
  int worker_threads = 2;  // >= 1
  int max_concurrent_analyses = 32;
  int max_streams = 64;
  // StreamAnalyze calls open at once from one client address (the peer's IP,
  // without the port), so that one host cannot take every stream slot; 0 = no
  // limit. Behind a proxy that hides the clients' addresses, 0. Range: >= 0.
  int max_streams_per_peer = 16;
  // A stream that has sent no message this long after it opened, or that
  // waits this long for the client's next message with nothing queued, being
  // analysed or being written, is ended with DEADLINE_EXCEEDED naming the
  // limit, so that silent connections free their stream slots. 0 = never.
  // Range: [0, 86400].
  double stream_first_message_timeout_s = 10.0;
  double stream_idle_timeout_s = 60.0;
  int default_queued_frames = 4;
  int max_queued_frames = 64;
  // 16 MiB: a 1360x1024 RGB8 frame (4.2 MB) plus float32 depth of the same size
  // (5.6 MB) with room to spare.
  int64_t max_receive_message_bytes = 16 << 20;  // Range: [4096, 2^31 - 1].
  int64_t max_send_message_bytes = 16 << 20;     // Range: [4096, 2^31 - 1].
  // The HTTP/2 receive window of every stream (gRPC's lookahead): how many
  // bytes of a frame the server has not asked for yet the client may send.
  // With LOSSLESS streams, a sender is then at most the queue, the frame in
  // analysis and the frame being received ahead of its results. 0 = gRPC's
  // automatic sizing from the measured bandwidth-delay product (the window
  // grows to megabytes and holds several frames; faster on long fat links).
  // Range: 0 or [65535, 2^31 - 1].
  int64_t stream_window_bytes = 65535;
  // TLS: server certificate chain and key (PEM files). With tls_client_ca_file
  // as well, clients must present a certificate signed by that CA (mutual TLS).
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;
  // Bearer tokens (inline, and/or one per line in auth_token_file); none = no
  // token authentication.
  std::vector<std::string> auth_tokens;
  std::string auth_token_file;
  double shutdown_grace_s = 10.0;  // in-flight work may finish for this long
                                   // after SIGTERM. Range: [0, 3600].
  // The longest a client connection lives: the server then sends GOAWAY, the
  // client's channel reconnects (re-resolving DNS, so under Kubernetes it
  // spreads over pods the autoscaler added). gRPC adds +-10 % jitter.
  // 0 = connections live forever. Range: [0, 604800].
  double max_connection_age_s = 300.0;
  // How long calls still open on an aged connection may continue (a stream
  // beyond it is cancelled); -1 = until they end by themselves (gRPC's
  // default), so a long robot stream is never cut. Range: -1 or [0, 604800].
  double max_connection_age_grace_s = -1.0;
  // Freed memory kept in the process for the next frames instead of returned
  // to the kernel (glibc's trim threshold; blocks up to 32 MiB come from the
  // heaps, not fresh mappings): every frame allocates buffers of a few MB, and
  // first-touching them again costs a page fault per 4 KiB
  // (core/common/memory.h, docs/server.md). 0 = glibc's defaults.
  // Range: [0, 2047].
  int retain_freed_memory_mb = 256;
  // glibc malloc arenas (M_ARENA_MAX): -1 = one per core the process may use
  // (CPU affinity, cgroup CPU quota: common::UsableCores), 0 = glibc's default
  // (8 per core), N = N. Each arena keeps the peak of the threads that used it
  // (it is not trimmed under retain_freed_memory_mb), so one per thread makes
  // resident memory grow with the thread count. One per core cost nothing on
  // single frames and about 2-5 % of throughput with both cores saturated
  // (docs/hardening.md, soak and overload).
  // MALLOC_ARENA_MAX / GLIBC_TUNABLES in the environment win. Range: [-1,
  // 1024].
  int malloc_arenas = -1;
  std::string log_level = "info";  // debug, info, warning, error
  std::string version = "0.1.0";
};

// Reads the YAML file at `path` into `config` (keys not in the file keep their
// values). kNotFound for a missing file; kInvalidArgument for a directory, a
// file over 1 MiB, a YAML syntax error, more than one YAML document (a '---'
// or a key less indented than an indented first one), a top level that is not
// a map, and, naming the key, an unknown key, a key given twice or a value of
// the wrong type. On an error `config` may hold the keys read before it; the
// caller does not start.
absl::Status LoadConfigFile(const std::string& path, ServerConfig* config);

// OK, or kInvalidArgument naming the field: ports out of range, limits < 1,
// message sizes out of range, a key without a certificate (or the reverse), a
// client CA without a server certificate, an unknown log level, a connection
// age or grace out of range.
absl::Status Validate(const ServerConfig& config);

// The service options the config implies (tokens from the file are read here:
// kNotFound / kInvalidArgument).
absl::StatusOr<ServiceOptions> ServiceOptionsFor(const ServerConfig& config);

}  // namespace discern::server

#endif  // DISCERN_SERVER_SERVER_CONFIG_H_
