// File: server/server.cc

#include "server/server.h"

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "httplib.h"
#include "server/logging.h"

namespace discern::server {
namespace {

absl::StatusOr<std::string> ReadPem(const std::string& path,
                                    const char* field) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return absl::NotFoundError(absl::StrCat(field, ": cannot read ", path));
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str().find("-----BEGIN") == std::string::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", path, " is not a PEM file"));
  }
  return ss.str();
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(
    const ServerConfig& c) {
  if (c.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  DISCERN_ASSIGN_OR_RETURN(pair.cert_chain,
                           ReadPem(c.tls_cert_file, "tls_cert_file"));
  DISCERN_ASSIGN_OR_RETURN(pair.private_key,
                           ReadPem(c.tls_key_file, "tls_key_file"));
  ssl.pem_key_cert_pairs.push_back(pair);
  if (!c.tls_client_ca_file.empty()) {
    DISCERN_ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadPem(c.tls_client_ca_file,
                                                         "tls_client_ca_file"));
    ssl.client_certificate_request =
        GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  } else {
    ssl.client_certificate_request = GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE;
  }
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

absl::StatusOr<std::unique_ptr<DiscernServer>> DiscernServer::Start(
    const ServerConfig& config) {
  DISCERN_RETURN_IF_ERROR(Validate(config));
  SetLogLevel(ParseLogLevel(config.log_level));
  RouteProtobufLogs();
  DISCERN_ASSIGN_OR_RETURN(ServiceOptions service_options,
                           ServiceOptionsFor(config));
  DISCERN_RETURN_IF_ERROR(Validate(service_options));
  DISCERN_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                           Credentials(config));

  std::unique_ptr<DiscernServer> s(new DiscernServer());
  s->config_ = config;
  s->service_ = std::make_unique<DiscernService>(service_options, &s->metrics_);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(absl::StrCat(config.host, ":", config.port),
                           credentials, &s->port_);
  builder.SetMaxReceiveMessageSize(
      static_cast<int>(config.max_receive_message_bytes));
  builder.SetMaxSendMessageSize(
      static_cast<int>(config.max_send_message_bytes));
  // GOAWAY after max_connection_age_s, so that clients re-resolve and spread
  // over new replicas (docs/deploy.md); unset = gRPC's default (forever).
  if (config.max_connection_age_s > 0.0) {
    builder.AddChannelArgument(
        GRPC_ARG_MAX_CONNECTION_AGE_MS,
        static_cast<int>(config.max_connection_age_s * 1000.0));
    if (config.max_connection_age_grace_s >= 0.0) {
      builder.AddChannelArgument(
          GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
          static_cast<int>(config.max_connection_age_grace_s * 1000.0));
    }
  }
  // LOSSLESS back-pressure that reaches the sender (docs/server.md): a frame
  // the stream has not asked for may only fill a fixed HTTP/2 window, rather
  // than one grown from the measured bandwidth-delay product to megabytes,
  // which held several frames in the transport ahead of a full queue.
  if (config.stream_window_bytes > 0) {
    builder.AddChannelArgument(GRPC_ARG_HTTP2_BDP_PROBE, 0);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES,
                               static_cast<int>(config.stream_window_bytes));
  }
  builder.RegisterService(s->service_.get());
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", config.host, ":", config.port));
  }
  grpc::HealthCheckServiceInterface* health =
      s->server_->GetHealthCheckService();
  // The service's own name answers as the server ("") does: a client written
  // from the .proto asks for "discern.v1.Discern". SetServingStatus(bool)
  // then sets both.
  health->SetServingStatus(v1::Discern::service_full_name(), false);
  health->SetServingStatus(false);

  // The model store and the recognizer; health turns SERVING only once they are
  // ready.
  store::ModelStoreOptions store_options;
  if (!config.model_store_password_file.empty()) {
    std::ifstream in(config.model_store_password_file, std::ios::binary);
    if (!in) {
      s->Shutdown(absl::ZeroDuration());
      return absl::NotFoundError(
          absl::StrCat("model_store_password_file: cannot read ",
                       config.model_store_password_file));
    }
    std::stringstream ss;
    ss << in.rdbuf();
    store_options.password = ss.str();
    while (!store_options.password.empty() &&
           (store_options.password.back() == '\n' ||
            store_options.password.back() == '\r')) {
      store_options.password.pop_back();
    }
  }
  absl::StatusOr<std::unique_ptr<store::ModelStore>> store =
      store::ModelStore::Open(config.model_store, store_options);
  if (!store.ok()) {
    s->Shutdown(absl::ZeroDuration());
    return absl::Status(
        store.status().code(),
        absl::StrCat("model_store: ", store.status().message()));
  }
  s->store_ = *std::move(store);
  DISCERN_ASSIGN_OR_RETURN(s->recognizer_, recognition::Recognizer::Create());
  DISCERN_ASSIGN_OR_RETURN(
      s->pipeline_,
      pipeline::Pipeline::Create(s->recognizer_.get(), s->store_.get()));
  absl::StatusOr<int> loaded = s->pipeline_->LoadModels();
  if (!loaded.ok()) {
    s->Shutdown(absl::ZeroDuration());
    return loaded.status();
  }
  recognition::Recognizer* recognizer = s->recognizer_.get();
  s->metrics_.SetModelCountSource(
      [recognizer] { return recognizer->ModelCount(); });
  const pipeline::Pipeline* pipeline = s->pipeline_.get();
  s->metrics_.SetStoreRevisionSource(
      [pipeline] { return pipeline->AppliedRevision(); });
  if (config.model_store != ":memory:") {
    s->sync_ = std::make_unique<ModelSync>(s->pipeline_.get(), s->store_.get(),
                                           &s->metrics_);
    s->sync_->Start();
  }

  if (config.metrics_port >= 0) {
    s->http_ = std::make_unique<httplib::Server>();
    Metrics* metrics = &s->metrics_;
    s->http_->Get("/metrics",
                  [metrics](const httplib::Request&, httplib::Response& res) {
                    res.set_content(metrics->RenderPrometheus(),
                                    "text/plain; version=0.0.4; charset=utf-8");
                  });
    if (config.metrics_port == 0) {
      s->metrics_port_ = s->http_->bind_to_any_port(config.metrics_host);
    } else {
      s->metrics_port_ =
          s->http_->bind_to_port(config.metrics_host, config.metrics_port)
              ? config.metrics_port
              : -1;
    }
    if (s->metrics_port_ <= 0) {
      s->Shutdown(absl::ZeroDuration());
      return absl::UnavailableError(absl::StrCat("metrics: cannot listen on ",
                                                 config.metrics_host, ":",
                                                 config.metrics_port));
    }
    httplib::Server* http = s->http_.get();
    s->http_thread_ = std::thread([http] { http->listen_after_bind(); });
  }

  s->service_->SetPipeline(s->pipeline_.get());
  health->SetServingStatus(true);
  Log(LogLevel::kInfo, "serving",
      {{"address", s->address()},
       {"tls", !config.tls_cert_file.empty()},
       {"mutual_tls", !config.tls_client_ca_file.empty()},
       {"token_auth", !service_options.tokens.empty()},
       {"models", *loaded},
       {"model_store", s->store_->Describe()},
       {"model_store_backend", s->store_->Backend()},
       {"model_store_revision", s->pipeline_->AppliedRevision()},
       {"metrics_port", s->metrics_port_}});
  return s;
}

std::string DiscernServer::address() const {
  return absl::StrCat(config_.host, ":", port_);
}

void DiscernServer::Shutdown(absl::Duration grace) {
  absl::MutexLock lock(&shutdown_mu_);
  if (stopped_) return;
  stopped_ = true;
  Log(LogLevel::kInfo, "shutting_down",
      {{"grace_s", absl::ToDoubleSeconds(grace)}});
  if (server_ != nullptr) {
    server_->GetHealthCheckService()->SetServingStatus(false);
    service_->BeginShutdown();
    server_->Shutdown(absl::ToChronoTime(absl::Now() + grace));
  }
  if (service_ != nullptr) service_->Stop();
  if (http_ != nullptr) {
    http_->stop();
    if (http_thread_.joinable()) http_thread_.join();
  }
  if (sync_ != nullptr) sync_->Stop();
  server_.reset();
  sync_.reset();
  pipeline_.reset();
  recognizer_.reset();
  store_.reset();  // closes the database (SQLite: WAL checkpoint)
  Log(LogLevel::kInfo, "stopped");
}

DiscernServer::~DiscernServer() {
  Shutdown(absl::ZeroDuration());
  service_.reset();
}

}  // namespace discern::server
