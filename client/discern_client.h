// File: client/discern_client.h
//
// A typed wrapper over the generated discern.v1.Discern client returning
// absl::Status / StatusOr, plus the standard grpc.health.v1 check. One channel
// serves every call: with several addresses it is one `ipv4:`/`ipv6:`
// multi-address target with the round_robin load-balancing policy (each call, a
// stream included, goes to the next ready replica), and the service config
// carries a retry policy for UNAVAILABLE with exponential back-off.
//
//   DISCERN_ASSIGN_OR_RETURN(auto client, DiscernClient::Create({.servers =
//   "127.0.0.1:50051,127.0.0.1:50052"}));
//   DISCERN_ASSIGN_OR_RETURN(v1::AnalyzeResponse r, client->Analyze(request));

#ifndef DISCERN_CLIENT_DISCERN_CLIENT_H_
#define DISCERN_CLIENT_DISCERN_CLIENT_H_

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "discern/v1/discern_service.grpc.pb.h"
#include "grpcpp/grpcpp.h"

namespace discern::client {

struct ConnectionOptions {
  // One address or a comma-separated list: "host:port", "[v6]:port", or a full
  // gRPC target ("dns:///h:p", "unix:/path", "ipv4:a:p,b:p") given alone.
  // Several host:port entries are resolved here and become one multi-address
  // target balanced round-robin.
  std::string servers = "127.0.0.1:50051";
  int deadline_ms =
      0;  // per unary call, and for a whole stream; 0 = none. >= 0
  // Retries on UNAVAILABLE (gRPC retry policy in the service config, then the
  // client's own loop around unary calls with the same back-off): attempts 1..5
  // (gRPC's own cap), back-off initial, doubling, capped.
  int max_attempts = 5;
  double initial_backoff_s = 0.2;  // > 0
  double max_backoff_s = 3.0;      // >= initial_backoff_s
  // TLS: the CA that signed the server's certificate (turns TLS on); with cert
  // + key, mutual TLS.
  std::string tls_ca_file;
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_server_name;  // overrides the name checked against the
                                // server's certificate
  std::string token;  // sent as "authorization: Bearer <token>" on every call
};

// OK, or kInvalidArgument naming the field.
absl::Status Validate(const ConnectionOptions& options);

// The gRPC target for `servers`: a single entry as is; several host:port
// entries resolved (getaddrinfo) to "ipv4:a:p,b:p" (or "ipv6:[a]:p,...").
// Errors (kInvalidArgument): an empty list or entry, an entry without a port, a
// name that does not resolve, IPv4 and IPv6 mixed, a full target inside a list.
absl::StatusOr<std::string> ChannelTarget(const std::string& servers);

// The service config JSON: round_robin, and the retry policy for
// discern.v1.Discern and grpc.health.v1.Health.
std::string ServiceConfigJson(const ConnectionOptions& options);

class DiscernClient {
 public:
  // Builds the channel (no connection is made yet). Errors: Validate,
  // ChannelTarget, unreadable TLS files.
  static absl::StatusOr<std::unique_ptr<DiscernClient>> Create(
      const ConnectionOptions& options);

  // True once the channel is READY (at least one replica connected) within
  // `timeout`.
  bool WaitForConnected(std::chrono::milliseconds timeout);
  // Calls GetServerInfo (any answer counts, errors included) until each of the
  // replica_count() addresses has answered, as told by the calls' peer
  // addresses, or `timeout` passes: round_robin only picks replicas that are
  // connected, so this makes the next calls spread over all of them. Returns
  // how many answered.
  int WaitForReplicas(std::chrono::milliseconds timeout);
  // The number of addresses the channel balances over.
  int replica_count() const { return replica_count_; }

  absl::StatusOr<v1::AnalyzeResponse> Analyze(
      const v1::AnalyzeRequest& request);
  absl::StatusOr<v1::GetServerInfoResponse> GetServerInfo();
  absl::StatusOr<v1::RegisterObjectResponse> RegisterObject(
      const v1::RegisterObjectRequest& request);
  absl::StatusOr<v1::ListObjectsResponse> ListObjects(
      const v1::ListObjectsRequest& request);
  absl::StatusOr<v1::GetObjectResponse> GetObject(int64_t model_id);
  absl::Status DeleteObject(int64_t model_id);
  // grpc.health.v1.Health/Check: "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN" or
  // "UNKNOWN"; an RPC error as a status. `service` empty = the server as a
  // whole.
  absl::StatusOr<std::string> HealthCheck(const std::string& service = "");

  // A StreamAnalyze call. Write frames, WritesDone, Read results until false,
  // then Finish.
  class Stream {
   public:
    bool Write(const v1::StreamAnalyzeRequest& request) {
      return stream_->Write(request);
    }
    bool WritesDone() { return stream_->WritesDone(); }
    bool Read(v1::StreamAnalyzeResponse* response) {
      return stream_->Read(response);
    }
    absl::Status Finish();
    // Cancels the call (Finish then reports CANCELLED).
    void Cancel() { context_.TryCancel(); }

   private:
    friend class DiscernClient;
    grpc::ClientContext context_;
    std::unique_ptr<grpc::ClientReaderWriter<v1::StreamAnalyzeRequest,
                                             v1::StreamAnalyzeResponse>>
        stream_;
  };
  std::unique_ptr<Stream> StartStream();

 private:
  DiscernClient(ConnectionOptions options,
                std::shared_ptr<grpc::Channel> channel, int replica_count);
  void Prepare(grpc::ClientContext* context) const;
  // Runs `call` (a unary RPC on a fresh context) until it is not UNAVAILABLE or
  // attempts run out.
  template <typename F>
  grpc::Status WithRetry(F&& call);

  ConnectionOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Discern::Stub> stub_;
  int replica_count_ = 1;
};

// absl::Status of a grpc::Status (the codes are the same numbers).
absl::Status FromGrpc(const grpc::Status& status);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_DISCERN_CLIENT_H_
