// The server's maximum connection age (ServerConfig::max_connection_age_s and
// max_connection_age_grace_s, flags --max_connection_age_s and
// --max_connection_age_grace_s): under Kubernetes it is what makes clients
// re-resolve the headless Service and spread onto pods the autoscaler added
// (docs/deploy.md). These tests run an in-process server on loopback and watch
// a real channel: the server closes it after the age, the next call reconnects
// by itself, an open stream survives the age unless a grace is set, and without
// the setting the connection stays open.

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/server.h"
#include "server/server_config.h"
#include "tests/server/server_test_util.h"

namespace discern::server {
namespace {

using testing::LoopbackConfig;

std::unique_ptr<DiscernServer> StartServer(double age_s, double grace_s) {
  ServerConfig config = LoopbackConfig();
  config.max_connection_age_s = age_s;
  config.max_connection_age_grace_s = grace_s;
  absl::StatusOr<std::unique_ptr<DiscernServer>> server =
      DiscernServer::Start(config);
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

std::shared_ptr<grpc::Channel> Channel(const DiscernServer& server) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  return grpc::CreateCustomChannel(server.address(),
                                   grpc::InsecureChannelCredentials(), args);
}

grpc::Status GetInfo(v1::Discern::Stub& stub) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(30));
  v1::GetServerInfoRequest request;
  v1::GetServerInfoResponse response;
  return stub.GetServerInfo(&context, request, &response);
}

TEST(ConnectionAge, DefaultsSuitKubernetes) {
  // Five minutes: clients re-resolve a few times per autoscaler cycle; streams
  // are never cut by default.
  const ServerConfig config;
  EXPECT_EQ(config.max_connection_age_s, 300.0);
  EXPECT_EQ(config.max_connection_age_grace_s, -1.0);
  EXPECT_TRUE(Validate(config).ok());
}

// Clients and operators read the ageing in effect from GetServerInfo's
// limits; an age of 0 reports no ageing, and then no grace either.
TEST(ConnectionAge, GetServerInfoReportsTheAgeInEffect) {
  struct Case {
    double age_s, grace_s, reported_age_s, reported_grace_s;
  };
  for (const Case& c :
       {Case{120.0, 5.0, 120.0, 5.0}, Case{120.0, -1.0, 120.0, -1.0},
        Case{0.0, 5.0, 0.0, -1.0}}) {
    std::unique_ptr<DiscernServer> server = StartServer(c.age_s, c.grace_s);
    ASSERT_NE(server, nullptr);
    auto stub = v1::Discern::NewStub(Channel(*server));
    grpc::ClientContext context;
    v1::GetServerInfoResponse info;
    ASSERT_TRUE(stub->GetServerInfo(&context, {}, &info).ok());
    EXPECT_EQ(info.limits().max_connection_age_s(), c.reported_age_s)
        << "age " << c.age_s;
    EXPECT_EQ(info.limits().max_connection_age_grace_s(), c.reported_grace_s)
        << "age " << c.age_s << ", grace " << c.grace_s;
  }
}

TEST(ConnectionAge,
     ServerClosesTheConnectionAfterTheAgeAndTheClientReconnects) {
  std::unique_ptr<DiscernServer> server = StartServer(0.5, -1.0);
  ASSERT_NE(server, nullptr);
  std::shared_ptr<grpc::Channel> channel = Channel(*server);
  auto stub = v1::Discern::NewStub(channel);
  ASSERT_TRUE(GetInfo(*stub).ok());
  ASSERT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
  const auto ready_at = std::chrono::steady_clock::now();

  // The server's GOAWAY takes the channel out of READY (to IDLE) after the age
  // (0.5 s, gRPC's jitter makes it 0.45 to 0.55 s).
  ASSERT_TRUE(channel->WaitForStateChange(
      GRPC_CHANNEL_READY,
      std::chrono::system_clock::now() + std::chrono::seconds(20)))
      << "the connection outlived its maximum age by 20 s";
  const double closed_after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - ready_at)
          .count();
  EXPECT_GE(closed_after_s, 0.4);
  EXPECT_NE(channel->GetState(false), GRPC_CHANNEL_READY);

  // The next call opens a new connection by itself.
  const grpc::Status again = GetInfo(*stub);
  EXPECT_TRUE(again.ok()) << again.error_message();
  EXPECT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
}

TEST(ConnectionAge, WithoutAnAgeTheConnectionStaysOpen) {
  std::unique_ptr<DiscernServer> server = StartServer(0.0, -1.0);
  ASSERT_NE(server, nullptr);
  std::shared_ptr<grpc::Channel> channel = Channel(*server);
  auto stub = v1::Discern::NewStub(channel);
  ASSERT_TRUE(GetInfo(*stub).ok());
  // Four times the age of the test above: no state change at all.
  EXPECT_FALSE(channel->WaitForStateChange(
      GRPC_CHANNEL_READY,
      std::chrono::system_clock::now() + std::chrono::seconds(2)));
  EXPECT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
}

// Sends one frame on an open stream and waits for its result.
bool RoundTrip(grpc::ClientReaderWriter<v1::StreamAnalyzeRequest,
                                        v1::StreamAnalyzeResponse>& stream,
               const v1::Frame& frame, const v1::AnalyzeOptions* options) {
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = frame;
  if (options != nullptr) *request.mutable_options() = *options;
  if (!stream.Write(request)) return false;
  v1::StreamAnalyzeResponse response;
  return stream.Read(&response) &&
         response.result().frame_id() == frame.frame_id();
}

TEST(ConnectionAge, AnOpenStreamOutlivesTheAgeWhenTheGraceIsUnlimited) {
  std::unique_ptr<DiscernServer> server = StartServer(0.3, -1.0);
  ASSERT_NE(server, nullptr);
  auto stub = v1::Discern::NewStub(Channel(*server));
  const std::vector<v1::Frame> frames = testing::SyntheticFrames(2, 0.25, 7);
  ASSERT_EQ(frames.size(), 2u);
  const v1::AnalyzeOptions options = testing::TabletopOptions();

  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(120));
  auto stream = stub->StreamAnalyze(&context);
  ASSERT_TRUE(RoundTrip(*stream, frames[0], &options));
  // Five times the age: the connection has had its GOAWAY, the stream goes on.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_TRUE(RoundTrip(*stream, frames[1], nullptr));
  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
}

TEST(ConnectionAge, AFiniteGraceEndsAStreamThatOutlivesIt) {
  std::unique_ptr<DiscernServer> server = StartServer(0.3, 0.3);
  ASSERT_NE(server, nullptr);
  auto stub = v1::Discern::NewStub(Channel(*server));
  const std::vector<v1::Frame> frames = testing::SyntheticFrames(1, 0.25, 7);
  ASSERT_EQ(frames.size(), 1u);
  const v1::AnalyzeOptions options = testing::TabletopOptions();

  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(120));
  auto stream = stub->StreamAnalyze(&context);
  const auto opened_at = std::chrono::steady_clock::now();
  ASSERT_TRUE(RoundTrip(*stream, frames[0], &options));
  // The stream stays open from the client's side; the server cuts the
  // connection at age + grace (about 0.6 s), long before the deadline.
  v1::StreamAnalyzeResponse response;
  EXPECT_FALSE(stream->Read(&response));
  const grpc::Status status = stream->Finish();
  const double ended_after_s = std::chrono::duration<double>(
                                   std::chrono::steady_clock::now() - opened_at)
                                   .count();
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
      << "the grace was not applied: the stream ran to its deadline";
  EXPECT_LT(ended_after_s, 60.0);
}

TEST(ConnectionAge, ValidateNamesTheFieldOutOfRange) {
  ServerConfig config;
  config.max_connection_age_s = -1.0;
  absl::Status status = Validate(config);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("max_connection_age_s"), std::string::npos)
      << status;

  config = ServerConfig();
  config.max_connection_age_s = 8 * 24 * 3600.0;  // beyond gRPC's int of ms
  EXPECT_EQ(Validate(config).code(), absl::StatusCode::kInvalidArgument);

  config = ServerConfig();
  config.max_connection_age_grace_s = -0.5;
  status = Validate(config);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("max_connection_age_grace_s"),
            std::string::npos)
      << status;
  // Start refuses it too, before listening.
  config = LoopbackConfig();
  config.max_connection_age_grace_s = -0.5;
  EXPECT_EQ(DiscernServer::Start(config).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ConnectionAge, ConfigFileKeysSetBothFields) {
  const std::string dir = testing::TempDir("connection_age");
  const std::string path = dir + "/server.yaml";
  {
    std::ofstream out(path);
    out << "max_connection_age_s: 120\nmax_connection_age_grace_s: 30\n";
  }
  ServerConfig config;
  ASSERT_TRUE(LoadConfigFile(path, &config).ok());
  EXPECT_EQ(config.max_connection_age_s, 120.0);
  EXPECT_EQ(config.max_connection_age_grace_s, 30.0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace discern::server
