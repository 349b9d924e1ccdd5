#include "client/discern_client.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/io/image_io.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor.pb.h"
#include "google/protobuf/dynamic_message.h"
#include "google/protobuf/text_format.h"
#include "grpcpp/generic/generic_stub.h"

namespace discern::client {
namespace {

constexpr int kMaxMessageBytes = 256 << 20;

struct HostPort {
  std::string host;
  std::string port;
};

absl::StatusOr<HostPort> SplitHostPort(absl::string_view entry) {
  HostPort hp;
  if (absl::ConsumePrefix(&entry, "[")) {
    const size_t close = entry.find(']');
    if (close == absl::string_view::npos || close + 1 >= entry.size() ||
        entry[close + 1] != ':') {
      return absl::InvalidArgumentError(
          absl::StrCat("servers: \"[", entry, "\" is not [ipv6]:port"));
    }
    hp.host = std::string(entry.substr(0, close));
    hp.port = std::string(entry.substr(close + 2));
  } else {
    const size_t colon = entry.rfind(':');
    if (colon == absl::string_view::npos || entry.find(':') != colon) {
      return absl::InvalidArgumentError(
          absl::StrCat("servers: \"", entry, "\" is not host:port"));
    }
    hp.host = std::string(entry.substr(0, colon));
    hp.port = std::string(entry.substr(colon + 1));
  }
  int port = 0;
  if (hp.host.empty() || !absl::SimpleAtoi(hp.port, &port) || port <= 0 ||
      port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat(
        "servers: \"", entry, "\" needs a host and a port in 1..65535"));
  }
  return hp;
}

// The first address `hp` resolves to, as "a.b.c.d:port" (family AF_INET) or
// "[v6]:port" (AF_INET6).
absl::StatusOr<std::pair<int, std::string>> Resolve(const HostPort& hp) {
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (int rc = ::getaddrinfo(hp.host.c_str(), hp.port.c_str(), &hints, &found);
      rc != 0 || found == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat(
        "servers: cannot resolve \"", hp.host, "\": ", ::gai_strerror(rc)));
  }
  // Prefer IPv4 so that "localhost" lists stay in one family.
  const addrinfo* pick = found;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    if (a->ai_family == AF_INET) {
      pick = a;
      break;
    }
  }
  char text[INET6_ADDRSTRLEN] = {0};
  std::pair<int, std::string> out;
  if (pick->ai_family == AF_INET) {
    ::inet_ntop(AF_INET,
                &reinterpret_cast<const sockaddr_in*>(pick->ai_addr)->sin_addr,
                text, sizeof(text));
    out = {AF_INET, absl::StrCat(text, ":", hp.port)};
  } else {
    ::inet_ntop(
        AF_INET6,
        &reinterpret_cast<const sockaddr_in6*>(pick->ai_addr)->sin6_addr, text,
        sizeof(text));
    out = {AF_INET6, absl::StrCat("[", text, "]:", hp.port)};
  }
  ::freeaddrinfo(found);
  return out;
}

// grpc.health.v1 messages, described at run time in a private pool: the
// standard health.proto is not installed by Debian's gRPC packages, and a
// generated copy could clash with one linked in by another library.
constexpr char kHealthProto[] = R"pb(
  name: "discern_client_health.proto"
  package: "grpc.health.v1"
  syntax: "proto3"
  message_type {
    name: "HealthCheckRequest"
    field {
      name: "service"
      number: 1
      label: LABEL_OPTIONAL
      type: TYPE_STRING
      json_name: "service"
    }
  }
  message_type {
    name: "HealthCheckResponse"
    field {
      name: "status"
      number: 1
      label: LABEL_OPTIONAL
      type: TYPE_ENUM
      type_name: ".grpc.health.v1.HealthCheckResponse.ServingStatus"
      json_name: "status"
    }
    enum_type {
      name: "ServingStatus"
      value { name: "UNKNOWN" number: 0 }
      value { name: "SERVING" number: 1 }
      value { name: "NOT_SERVING" number: 2 }
      value { name: "SERVICE_UNKNOWN" number: 3 }
    }
  }
)pb";

struct HealthMessages {
  google::protobuf::DescriptorPool pool;
  mutable google::protobuf::DynamicMessageFactory factory{&pool};
  const google::protobuf::Descriptor* request = nullptr;
  const google::protobuf::Descriptor* response = nullptr;
};

const HealthMessages& Health() {
  static const HealthMessages* messages = [] {
    auto* m = new HealthMessages;
    google::protobuf::FileDescriptorProto file;
    if (google::protobuf::TextFormat::ParseFromString(kHealthProto, &file) &&
        m->pool.BuildFile(file) != nullptr) {
      m->request =
          m->pool.FindMessageTypeByName("grpc.health.v1.HealthCheckRequest");
      m->response =
          m->pool.FindMessageTypeByName("grpc.health.v1.HealthCheckResponse");
    }
    return m;
  }();
  return *messages;
}

}  // namespace

absl::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      status.error_message());
}

absl::Status Validate(const ConnectionOptions& o) {
  if (o.servers.empty())
    return absl::InvalidArgumentError(
        "servers: empty; give host:port or a comma list");
  if (o.deadline_ms < 0)
    return absl::InvalidArgumentError("deadline_ms: must be >= 0");
  if (o.max_attempts < 1 || o.max_attempts > 5)
    return absl::InvalidArgumentError("max_attempts: must be in 1..5");
  if (!(o.initial_backoff_s > 0.0))
    return absl::InvalidArgumentError("initial_backoff_s: must be > 0");
  if (!(o.max_backoff_s >= o.initial_backoff_s)) {
    return absl::InvalidArgumentError(
        "max_backoff_s: must be >= initial_backoff_s");
  }
  if (o.tls_cert_file.empty() != o.tls_key_file.empty()) {
    return absl::InvalidArgumentError(
        "tls_cert_file/tls_key_file: give both for mutual TLS, or neither");
  }
  if (!o.tls_cert_file.empty() && o.tls_ca_file.empty()) {
    return absl::InvalidArgumentError(
        "tls_ca_file: required with a client certificate");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ChannelTarget(const std::string& servers) {
  std::vector<std::string> entries =
      absl::StrSplit(servers, ',', absl::SkipWhitespace());
  for (std::string& e : entries) e = std::string(absl::StripAsciiWhitespace(e));
  if (entries.empty())
    return absl::InvalidArgumentError(
        "servers: empty; give host:port or a comma list");
  if (entries.size() == 1) return entries[0];
  std::vector<std::string> addresses;
  int family = 0;
  for (const std::string& e : entries) {
    if (absl::StrContains(e, "://") || absl::StartsWith(e, "unix:") ||
        absl::StartsWith(e, "ipv4:") || absl::StartsWith(e, "ipv6:") ||
        absl::StartsWith(e, "dns:")) {
      return absl::InvalidArgumentError(absl::StrCat(
          "servers: \"", e, "\": a full target cannot be part of a list"));
    }
    absl::StatusOr<HostPort> hp = SplitHostPort(e);
    if (!hp.ok()) return hp.status();
    absl::StatusOr<std::pair<int, std::string>> address = Resolve(*hp);
    if (!address.ok()) return address.status();
    if (family != 0 && family != address->first) {
      return absl::InvalidArgumentError(
          "servers: IPv4 and IPv6 addresses cannot be mixed in one list");
    }
    family = address->first;
    addresses.push_back(address->second);
  }
  return absl::StrCat(family == AF_INET ? "ipv4:" : "ipv6:",
                      absl::StrJoin(addresses, ","));
}

std::string ServiceConfigJson(const ConnectionOptions& o) {
  return absl::StrFormat(
      R"({"loadBalancingConfig": [{"round_robin": {}}],
 "methodConfig": [{"name": [{"service": "discern.v1.Discern"}, {"service": "grpc.health.v1.Health"}],
   "retryPolicy": {"maxAttempts": %d, "initialBackoff": "%.3fs", "maxBackoff": "%.3fs",
                   "backoffMultiplier": 2, "retryableStatusCodes": ["UNAVAILABLE"]}}]})",
      std::max(2, o.max_attempts), o.initial_backoff_s, o.max_backoff_s);
}

absl::StatusOr<std::unique_ptr<DiscernClient>> DiscernClient::Create(
    const ConnectionOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  absl::StatusOr<std::string> target = ChannelTarget(options.servers);
  if (!target.ok()) return target.status();
  std::shared_ptr<grpc::ChannelCredentials> credentials =
      grpc::InsecureChannelCredentials();
  if (!options.tls_ca_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    for (auto [path, out] :
         {std::pair{&options.tls_ca_file, &ssl.pem_root_certs},
          std::pair{&options.tls_cert_file, &ssl.pem_cert_chain},
          std::pair{&options.tls_key_file, &ssl.pem_private_key}}) {
      if (path->empty()) continue;
      absl::StatusOr<std::string> bytes = io::ReadFileBytes(*path);
      if (!bytes.ok())
        return absl::InvalidArgumentError(
            absl::StrCat("tls: ", bytes.status().message()));
      *out = *std::move(bytes);
    }
    credentials = grpc::SslCredentials(ssl);
  }
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(ServiceConfigJson(options));
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 1);
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  // Keep subchannels apart per client so that separate clients in one process
  // balance independently.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  if (!options.tls_server_name.empty())
    args.SetSslTargetNameOverride(options.tls_server_name);
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateCustomChannel(*target, credentials, args);
  const int replicas =
      absl::StartsWith(*target, "ipv4:") || absl::StartsWith(*target, "ipv6:")
          ? static_cast<int>(std::count(target->begin(), target->end(), ',')) +
                1
          : 1;
  return std::unique_ptr<DiscernClient>(
      new DiscernClient(options, std::move(channel), replicas));
}

DiscernClient::DiscernClient(ConnectionOptions options,
                             std::shared_ptr<grpc::Channel> channel,
                             int replica_count)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(v1::Discern::NewStub(channel_)),
      replica_count_(replica_count) {}

bool DiscernClient::WaitForConnected(std::chrono::milliseconds timeout) {
  return channel_->WaitForConnected(std::chrono::system_clock::now() + timeout);
}

int DiscernClient::WaitForReplicas(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  std::set<std::string> peers;
  while (static_cast<int>(peers.size()) < replica_count_ &&
         std::chrono::steady_clock::now() < end) {
    grpc::ClientContext context;
    Prepare(&context);
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(2));
    v1::GetServerInfoResponse response;
    const grpc::Status status = stub_->GetServerInfo(&context, {}, &response);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE &&
        status.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED &&
        !context.peer().empty()) {
      peers.insert(context.peer());
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  return static_cast<int>(peers.size());
}

void DiscernClient::Prepare(grpc::ClientContext* context) const {
  if (options_.deadline_ms > 0) {
    context->set_deadline(std::chrono::system_clock::now() +
                          std::chrono::milliseconds(options_.deadline_ms));
  }
  if (!options_.token.empty())
    context->AddMetadata("authorization",
                         absl::StrCat("Bearer ", options_.token));
}

template <typename F>
grpc::Status DiscernClient::WithRetry(F&& call) {
  double backoff_s = options_.initial_backoff_s;
  grpc::Status status;
  for (int attempt = 1;; ++attempt) {
    grpc::ClientContext context;
    Prepare(&context);
    status = call(&context);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE ||
        attempt >= options_.max_attempts)
      return status;
    std::this_thread::sleep_for(std::chrono::duration<double>(backoff_s));
    backoff_s = std::min(options_.max_backoff_s, 2.0 * backoff_s);
  }
}

absl::StatusOr<v1::AnalyzeResponse> DiscernClient::Analyze(
    const v1::AnalyzeRequest& request) {
  v1::AnalyzeResponse response;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    return stub_->Analyze(c, request, &response);
  });
  if (!s.ok()) return FromGrpc(s);
  return response;
}

absl::StatusOr<v1::GetServerInfoResponse> DiscernClient::GetServerInfo() {
  v1::GetServerInfoResponse response;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    return stub_->GetServerInfo(c, {}, &response);
  });
  if (!s.ok()) return FromGrpc(s);
  return response;
}

absl::StatusOr<v1::RegisterObjectResponse> DiscernClient::RegisterObject(
    const v1::RegisterObjectRequest& request) {
  v1::RegisterObjectResponse response;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    return stub_->RegisterObject(c, request, &response);
  });
  if (!s.ok()) return FromGrpc(s);
  return response;
}

absl::StatusOr<v1::ListObjectsResponse> DiscernClient::ListObjects(
    const v1::ListObjectsRequest& request) {
  v1::ListObjectsResponse response;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    return stub_->ListObjects(c, request, &response);
  });
  if (!s.ok()) return FromGrpc(s);
  return response;
}

absl::StatusOr<v1::GetObjectResponse> DiscernClient::GetObject(
    int64_t model_id) {
  v1::GetObjectRequest request;
  request.set_model_id(model_id);
  v1::GetObjectResponse response;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    return stub_->GetObject(c, request, &response);
  });
  if (!s.ok()) return FromGrpc(s);
  return response;
}

absl::Status DiscernClient::DeleteObject(int64_t model_id) {
  v1::DeleteObjectRequest request;
  request.set_model_id(model_id);
  v1::DeleteObjectResponse response;
  return FromGrpc(WithRetry([&](grpc::ClientContext* c) {
    return stub_->DeleteObject(c, request, &response);
  }));
}

absl::StatusOr<std::string> DiscernClient::HealthCheck(
    const std::string& service) {
  const HealthMessages& health = Health();
  if (health.request == nullptr || health.response == nullptr) {
    return absl::InternalError(
        "health: the grpc.health.v1 message descriptors did not build");
  }
  std::unique_ptr<google::protobuf::Message> request(
      health.factory.GetPrototype(health.request)->New());
  request->GetReflection()->SetString(
      request.get(), health.request->FindFieldByName("service"), service);
  const std::string request_bytes = request->SerializeAsString();
  grpc::GenericStub generic(channel_);
  std::string response_bytes;
  grpc::Status s = WithRetry([&](grpc::ClientContext* c) {
    grpc::Slice slice(request_bytes);
    grpc::ByteBuffer in(&slice, 1), out;
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    grpc::Status result;
    generic.UnaryCall(c, "/grpc.health.v1.Health/Check", grpc::StubOptions(),
                      &in, &out, [&](grpc::Status st) {
                        std::lock_guard<std::mutex> lock(mu);
                        result = std::move(st);
                        done = true;
                        cv.notify_one();
                      });
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done; });
    if (result.ok()) {
      std::vector<grpc::Slice> slices;
      response_bytes.clear();
      if (out.Dump(&slices).ok()) {
        for (const grpc::Slice& piece : slices)
          response_bytes.append(reinterpret_cast<const char*>(piece.begin()),
                                piece.size());
      }
    }
    return result;
  });
  if (!s.ok()) return FromGrpc(s);
  std::unique_ptr<google::protobuf::Message> response(
      health.factory.GetPrototype(health.response)->New());
  if (!response->ParseFromString(response_bytes))
    return absl::InternalError("health: unparsable HealthCheckResponse");
  const google::protobuf::EnumValueDescriptor* status =
      response->GetReflection()->GetEnum(
          *response, health.response->FindFieldByName("status"));
  return status == nullptr ? "UNKNOWN" : status->name();
}

std::unique_ptr<DiscernClient::Stream> DiscernClient::StartStream() {
  auto stream = std::unique_ptr<Stream>(new Stream);
  Prepare(&stream->context_);
  stream->stream_ = stub_->StreamAnalyze(&stream->context_);
  return stream;
}

absl::Status DiscernClient::Stream::Finish() {
  return FromGrpc(stream_->Finish());
}

}  // namespace discern::client
