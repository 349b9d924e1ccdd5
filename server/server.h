// File: server/server.h
//
// A running discern-server: the gRPC server (Discern service, grpc.health.v1,
// reflection), the model store, recognizer and pipeline behind it, and the
// Prometheus metrics endpoint. Used by main.cc and, in-process, by the tests
// and benchmarks.
//
// Start-up order: listen (health NOT_SERVING), open the model store and load
// its models into the recognizer, start the store watcher (live reload of
// other replicas' changes, server/model_sync.h), then serve (health SERVING).
// Health stays SERVING while the store is unreachable: analyses go on with the
// models loaded. Shutdown: health NOT_SERVING, new calls UNAVAILABLE, streams
// drain, in-flight calls get `grace` to finish (then are cancelled), the
// watcher and the workers join, the store is closed.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<DiscernServer> server,
//   DiscernServer::Start(config)); std::cout << "listening on " <<
//   server->address() << "\n"; server->Shutdown(absl::Seconds(10));

#ifndef DISCERN_SERVER_SERVER_H_
#define DISCERN_SERVER_SERVER_H_

#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/pipeline/pipeline.h"
#include "core/recognition/recognizer.h"
#include "core/store/model_store.h"
#include "grpcpp/server.h"
#include "server/discern_service.h"
#include "server/metrics.h"
#include "server/model_sync.h"
#include "server/server_config.h"

namespace httplib {
class Server;
}

namespace discern::server {

class DiscernServer {
 public:
  // kInvalidArgument for an invalid config, kNotFound for missing certificate /
  // token files, kUnavailable when the port cannot be bound, and the model
  // store's errors.
  static absl::StatusOr<std::unique_ptr<DiscernServer>> Start(
      const ServerConfig& config);
  ~DiscernServer();  // Shutdown(zero grace) if still running

  int port() const { return port_; }
  std::string address() const;                        // "host:port"
  int metrics_port() const { return metrics_port_; }  // -1 when off
  Metrics& metrics() { return metrics_; }
  const DiscernService& service() const { return *service_; }

  // Idempotent; returns once everything is stopped and the store is closed.
  void Shutdown(absl::Duration grace);

 private:
  DiscernServer() = default;

  ServerConfig config_;
  Metrics metrics_;
  std::unique_ptr<store::ModelStore> store_;
  std::unique_ptr<recognition::Recognizer> recognizer_;
  std::unique_ptr<pipeline::Pipeline> pipeline_;
  std::unique_ptr<ModelSync> sync_;  // live reload (not for ":memory:")
  std::unique_ptr<DiscernService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<httplib::Server> http_;
  std::thread http_thread_;
  int port_ = 0;
  int metrics_port_ = -1;
  absl::Mutex shutdown_mu_;
  bool stopped_ = false;
};

}  // namespace discern::server

#endif  // DISCERN_SERVER_SERVER_H_
