// Helpers of the server tests: an in-process DiscernServer on a loopback port,
// stubs, and synthetic frames in wire form (from core/synth).

#ifndef DISCERN_TESTS_SERVER_SERVER_TEST_UTIL_H_
#define DISCERN_TESTS_SERVER_SERVER_TEST_UTIL_H_

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/synth/scene_generator.h"
#include "core/synth/sequence_generator.h"
#include "discern/v1/discern_service.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "server/proto_conversions.h"
#include "server/server.h"

namespace discern::server::testing {

// A fresh directory under the test's temporary folder.
inline std::string TempDir(const std::string& name) {
  const char* base = std::getenv("TEST_TMPDIR");
  std::filesystem::path dir =
      std::filesystem::path(
          base != nullptr ? base
                          : std::filesystem::temp_directory_path().string()) /
      absl::StrCat("discern_server_test_", name, "_", ::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline ServerConfig LoopbackConfig() {
  ServerConfig c;
  c.host = "127.0.0.1";
  c.port = 0;
  c.model_store = ":memory:";
  c.worker_threads = 2;
  c.log_level = "warning";
  return c;
}

inline std::unique_ptr<v1::Discern::Stub> Connect(const DiscernServer& server) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  return v1::Discern::NewStub(grpc::CreateCustomChannel(
      server.address(), grpc::InsecureChannelCredentials(), args));
}

// Synthetic frames at a reduced resolution (cheap for streaming tests) or at
// 640x480.
inline std::vector<v1::Frame> SyntheticFrames(int count, double scale,
                                              uint64_t seed) {
  synth::SequenceOptions o;
  o.frame_count = count;
  o.scene.seed = seed;
  o.scene.sensors.color = KinectIntrinsics().Scaled(scale);
  o.scene.sensors.range = KinectIntrinsics().Scaled(scale);
  std::vector<v1::Frame> frames;
  absl::StatusOr<synth::SyntheticSequence> seq = synth::GenerateSequence(o);
  EXPECT_TRUE(seq.ok()) << seq.status();
  if (!seq.ok()) return frames;
  for (const synth::SyntheticScene& s : seq->frames) {
    v1::Frame f;
    EXPECT_TRUE(FrameToProto(s.frame, &f).ok());
    frames.push_back(std::move(f));
  }
  return frames;
}

// The tabletop pipeline with cluster-size limits scaled for the small frames.
inline v1::AnalyzeOptions TabletopOptions() {
  v1::AnalyzeOptions o;
  o.add_pipelines(v1::PIPELINE_TABLETOP);
  (*o.mutable_parameters())["tabletop.min_cluster_pixels"] = 20;
  (*o.mutable_parameters())["tabletop.min_cluster_points"] = 5;
  return o;
}

// Structure discovery with 100 thresholds a modality: within the budgets, and
// about 2.3 s on a 640x480 frame, for the tests of deadlines and shutdown.
inline v1::AnalyzeOptions SlowStructureOptions() {
  v1::AnalyzeOptions o;
  auto& params = *o.mutable_parameters();
  params["structure.image_k_min"] = 20;
  params["structure.image_k_max"] = 1000;
  params["structure.image_k_step"] = 10;
  params["structure.range_k_min"] = 0.1;
  params["structure.range_k_max"] = 10;
  params["structure.range_k_step"] = 0.1;
  return o;
}

}  // namespace discern::server::testing

#endif  // DISCERN_TESTS_SERVER_SERVER_TEST_UTIL_H_
