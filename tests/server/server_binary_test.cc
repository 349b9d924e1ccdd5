// Tests of the discern-server binary as a process: --port 0 prints a parseable
// listening line, SIGTERM shuts down gracefully (exit 0) within the grace
// period plus a second whatever is running, and a shutdown during
// streaming loses no acknowledged model registration (the registrations are
// checked after restarting on the same store file).

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/io/image_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/sanitizers.h"
#include "tests/testing/server_process.h"

#ifndef DISCERN_SERVER_BINARY
#error "DISCERN_SERVER_BINARY must name the discern-server executable"
#endif

namespace discern::server {
namespace {

constexpr double kSlowdown = ::discern::testing::kSanitizerSlowdown;

// A discern-server child process with its stdout on a pipe.
class ServerProcess : public ::discern::testing::ServerProcess {
 public:
  explicit ServerProcess(
      const std::vector<std::string>& args,
      const std::vector<std::pair<std::string, std::string>>& env = {})
      : ::discern::testing::ServerProcess(DISCERN_SERVER_BINARY, args, env) {}
};

std::unique_ptr<v1::Discern::Stub> Connect(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  return v1::Discern::NewStub(grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args));
}

// Writes `text` to the file `path`.
void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

// GetServerInfo of the server at `address`; fails the test when the call does.
v1::GetServerInfoResponse ServerInfo(const std::string& address) {
  v1::GetServerInfoResponse info;
  grpc::ClientContext context;
  const grpc::Status status =
      Connect(address)->GetServerInfo(&context, {}, &info);
  EXPECT_TRUE(status.ok()) << status.error_message();
  return info;
}

TEST(ServerBinary, PortZeroPrintsAParseableLineAndSigtermExitsCleanly) {
  const std::string dir = testing::TempDir("port0");
  ServerProcess server({"--port=0",
                        absl::StrCat("--model_store=", dir, "/models.db"),
                        "--log_level=warning"});
  const std::string address = server.WaitForAddress();
  ASSERT_FALSE(address.empty());
  EXPECT_EQ(ServerInfo(address).model_count(), 0u);
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(absl::Seconds(20)), 0);
}

TEST(ServerBinary, HelpListsTheServersFlags) {
  const std::string command =
      absl::StrCat(DISCERN_SERVER_BINARY, " --help 2>&1");
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[4096];
  for (size_t n; (n = fread(buffer, 1, sizeof(buffer), pipe)) > 0;)
    out.append(buffer, n);
  pclose(pipe);
  EXPECT_THAT(out, ::testing::Not(::testing::HasSubstr("No flags matched")));
  for (const char* flag : {"--port", "--model_store", "--shutdown_grace_s",
                           "--max_streams_per_peer"})
    EXPECT_THAT(out, ::testing::HasSubstr(flag));
  EXPECT_THAT(out, ::testing::HasSubstr("Flags from server/main.cc"));
}

TEST(ServerBinary, ConfigFileIsReadAndFlagsOverrideIt) {
  const std::string dir = testing::TempDir("config");
  const std::string config = dir + "/server.yaml";
  WriteFile(config, absl::StrCat("port: 1\nmax_streams: 3\nmodel_store: ", dir,
                                 "/models.db\nlog_level: warning\n",
                                 "retain_freed_memory_mb: 64\n"));
  ServerProcess server(
      {"--config=" + config, "--port=0"});  // the flag wins over port: 1
  const std::string address = server.WaitForAddress();
  ASSERT_FALSE(address.empty());
  EXPECT_EQ(ServerInfo(address).limits().max_streams(), 3u);  // from the file
  server.Signal(SIGINT);
  EXPECT_EQ(server.Wait(absl::Seconds(20)), 0);
}

// In a container the image and the Deployment configure the server through
// FLAGS_<name> variables (--tryfromenv); they must win over a mounted config
// file, as the command line does, and a variable the entry point does not
// list must not.
TEST(ServerBinary, EnvironmentFlagsOverrideTheConfigFile) {
  const std::string dir = testing::TempDir("envconfig");
  const std::string config = dir + "/server.yaml";
  WriteFile(config, absl::StrCat("max_streams: 3\nmax_queued_frames: 9\n",
                                 "model_store: ", dir, "/models.db\n"));
  ServerProcess server(
      {"--config=" + config, "--port=0", "--tryfromenv=max_streams"},
      {{"FLAGS_max_streams", "5"}, {"FLAGS_max_queued_frames", "11"}});
  const std::string address = server.WaitForAddress();
  ASSERT_FALSE(address.empty());
  const v1::GetServerInfoResponse info = ServerInfo(address);
  EXPECT_EQ(info.limits().max_streams(), 5u);  // the listed variable wins
  // Not in --tryfromenv: abseil does not read it, the file's value stays.
  EXPECT_EQ(info.limits().max_queued_frames_per_stream(), 9u);
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(absl::Seconds(20)), 0);
}

TEST(ServerBinary, BadConfigFailsToStartNamingTheKey) {
  const std::string dir = testing::TempDir("badconfig");
  const std::string config = dir + "/server.yaml";
  WriteFile(config, "prot: 5\n");
  ServerProcess server({"--config=" + config});
  EXPECT_EQ(server.WaitForAddress(), "");
  EXPECT_EQ(server.Wait(absl::Seconds(20)), 2);
  // A known key out of range: the config is refused before anything starts.
  ServerProcess out_of_range(
      {"--port=0", "--model_store=:memory:", "--retain_freed_memory_mb=-5"});
  EXPECT_EQ(out_of_range.WaitForAddress(), "");
  EXPECT_EQ(out_of_range.Wait(absl::Seconds(20)), 1);
}

TEST(ServerBinary, ShutdownDuringStreamingLosesNoAcknowledgedRegistration) {
  const std::string dir = testing::TempDir("durable");
  const std::string store = absl::StrCat("--model_store=", dir, "/models.db");
  const std::vector<v1::Frame> frames = testing::SyntheticFrames(3, 1.0, 21);
  ASSERT_EQ(frames.size(), 3u);
  // Training images: the colour image of each frame, so every registration has
  // plenty of keypoints.
  std::set<int64_t> acknowledged;
  {
    ServerProcess server(
        {"--port=0", store, "--log_level=warning", "--shutdown_grace_s=5"});
    const std::string address = server.WaitForAddress();
    ASSERT_FALSE(address.empty());
    auto stub = Connect(address);

    std::atomic<bool> stop{false};
    std::atomic<int> stream_results{0};
    std::thread streamer([&] {
      grpc::ClientContext context;
      auto stream = stub->StreamAnalyze(&context);
      std::thread reader([&] {
        v1::StreamAnalyzeResponse r;
        while (stream->Read(&r)) ++stream_results;
      });
      for (int i = 0; !stop.load(); ++i) {
        v1::StreamAnalyzeRequest request;
        *request.mutable_frame() = frames[i % 3];
        request.mutable_frame()->set_frame_id(absl::StrCat("s", i));
        if (i == 0) *request.mutable_options() = testing::TabletopOptions();
        if (!stream->Write(request)) break;
      }
      stream->WritesDone();
      reader.join();
      stream->Finish();
    });

    std::atomic<int> acked{0};
    std::mutex mu;
    std::thread registrar([&] {
      for (int i = 0; i < 1000; ++i) {
        v1::RegisterObjectRequest request;
        request.set_label(absl::StrCat("object-", i));
        *request.add_images()->mutable_image() = frames[i % 3].color();
        v1::RegisterObjectResponse response;
        grpc::ClientContext context;
        context.set_deadline(std::chrono::system_clock::now() +
                             std::chrono::seconds(30));
        const grpc::Status s =
            stub->RegisterObject(&context, request, &response);
        if (!s.ok()) break;  // the server is going away
        std::lock_guard<std::mutex> lock(mu);
        acknowledged.insert(response.model().model_id());
        ++acked;
      }
    });
    // Shut down while both the stream and the registrations are running.
    for (int i = 0; i < 3000 && (acked.load() < 3 || stream_results.load() < 2);
         ++i) {
      absl::SleepFor(absl::Milliseconds(10));
    }
    server.Signal(SIGTERM);
    registrar.join();
    stop = true;
    streamer.join();
    EXPECT_EQ(server.Wait(absl::Seconds(30)), 0);
    EXPECT_GE(acked.load(), 3);
    EXPECT_GE(stream_results.load(), 2);
  }
  // Restart on the same store: every acknowledged id is there.
  ServerProcess server({"--port=0", store, "--log_level=warning"});
  const std::string address = server.WaitForAddress();
  ASSERT_FALSE(address.empty());
  auto stub = Connect(address);
  v1::ListObjectsResponse list;
  grpc::ClientContext context;
  ASSERT_TRUE(stub->ListObjects(&context, {}, &list).ok());
  std::set<int64_t> stored;
  for (const v1::ObjectModel& m : list.models()) stored.insert(m.model_id());
  for (int64_t id : acknowledged)
    EXPECT_TRUE(stored.count(id)) << "acknowledged model " << id << " was lost";
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(absl::Seconds(20)), 0);
}

TEST(ServerBinary, SigtermEndsLongAnalysesWithinTheGracePeriodPlusASecond) {
  const std::string dir = testing::TempDir("sigterm_bound");
  ServerProcess server({"--port=0",
                        absl::StrCat("--model_store=", dir, "/models.db"),
                        "--log_level=warning", "--shutdown_grace_s=1"});
  const std::string address = server.WaitForAddress();
  ASSERT_FALSE(address.empty());
  auto stub = Connect(address);
  // Analyses of a few seconds each (100 thresholds a modality, within the
  // budgets) without a deadline: both workers busy, more queued.
  const std::vector<v1::Frame> frames = testing::SyntheticFrames(1, 1.0, 7);
  ASSERT_EQ(frames.size(), 1u);
  v1::AnalyzeRequest request;
  *request.mutable_frame() = frames[0];
  *request.mutable_options() = testing::SlowStructureOptions();
  std::vector<std::thread> clients;
  std::atomic<int> answered{0};
  for (int i = 0; i < 4; ++i) {
    clients.emplace_back([&] {
      grpc::ClientContext context;
      v1::AnalyzeResponse response;
      stub->Analyze(&context, request, &response);
      ++answered;
    });
  }
  absl::SleepFor(absl::Milliseconds(500));
  const absl::Time sent = absl::Now();
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(absl::Seconds(10)), 0);
  const double seconds = absl::ToDoubleSeconds(absl::Now() - sent);
  EXPECT_LE(seconds, 1.0 + 1.0 * kSlowdown) << "grace 1 s";
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(answered.load(), 4);  // every call got a status
  std::printf("SIGTERM with 4 long analyses: exited after %.2f s\n", seconds);
}

}  // namespace
}  // namespace discern::server
