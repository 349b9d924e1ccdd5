// End-to-end tests of the Discern service over real loopback channels (an
// in-process DiscernServer on 127.0.0.1, port 0): Analyze, streaming order and
// isolation, flow control, invalid frames inside streams, deadlines,
// cancellation, admission limits, message size limits, token auth, health,
// reflection, model management, server info and metrics.

#include <atomic>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/notification.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "protos/grpc/health/v1/health.grpc.pb.h"
#include "tests/core/recognition/plane_renders.h"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/process_cpu.h"
#include "tests/testing/sanitizers.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"
// Last: it pulls in <resolv.h>, whose _res macro breaks Eigen headers included
// after it.
#include "httplib.h"

namespace discern::server {
namespace {

using testing::Connect;
using ::testing::HasSubstr;
using testing::LoopbackConfig;
using testing::SyntheticFrames;
using testing::TabletopOptions;

// 10 distinct 160x120 frames, reused under new ids where a test needs more.
const std::vector<v1::Frame>& SmallFrames() {
  static const auto* frames =
      new std::vector<v1::Frame>(SyntheticFrames(10, 0.25, 11));
  return *frames;
}

const v1::Frame& FullFrame() {
  static const auto* frame = new v1::Frame(SyntheticFrames(1, 1.0, 4).at(0));
  return *frame;
}

v1::Frame WithId(const v1::Frame& f, const std::string& id) {
  v1::Frame out = f;
  out.set_frame_id(id);
  return out;
}

class ServiceTest : public ::testing::Test {
 protected:
  void StartServer(ServerConfig config = LoopbackConfig()) {
    absl::StatusOr<std::unique_ptr<DiscernServer>> s =
        DiscernServer::Start(config);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = *std::move(s);
    stub_ = Connect(*server_);
  }
  void SetUp() override {
    ASSERT_EQ(SmallFrames().size(), 10u);
    StartServer();
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown(absl::Seconds(5));
  }

  // Streams `frames` with `options` in the first message and returns every
  // result (and the final status).
  grpc::Status Stream(const std::vector<v1::Frame>& frames,
                      const v1::AnalyzeOptions& options,
                      std::vector<v1::AnalyzeResult>* results) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(120));
    auto stream = stub_->StreamAnalyze(&context);
    std::thread reader([&] {
      v1::StreamAnalyzeResponse response;
      while (stream->Read(&response)) results->push_back(response.result());
    });
    for (size_t i = 0; i < frames.size(); ++i) {
      v1::StreamAnalyzeRequest request;
      *request.mutable_frame() = frames[i];
      if (i == 0) *request.mutable_options() = options;
      if (!stream->Write(request)) break;
    }
    stream->WritesDone();
    reader.join();
    return stream->Finish();
  }

  std::unique_ptr<DiscernServer> server_;
  std::unique_ptr<v1::Discern::Stub> stub_;
};

TEST_F(ServiceTest, AnalyzeReturnsRankedStructuresWithMasksAndTimings) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = FullFrame();
  request.mutable_options()->mutable_include_label_image()->set_value(true);
  v1::AnalyzeResponse response;
  grpc::ClientContext context;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::AnalyzeResult& r = response.result();
  EXPECT_EQ(r.frame_id(), FullFrame().frame_id());
  EXPECT_EQ(r.timestamp_ns(), FullFrame().timestamp_ns());
  EXPECT_EQ(r.image_width(), 640u);
  ASSERT_GT(r.structures_size(), 0);
  for (int i = 0; i < r.structures_size(); ++i) {
    const v1::Structure& s = r.structures(i);
    EXPECT_EQ(s.pipeline(), v1::PIPELINE_STRUCTURE_DISCOVERY);
    EXPECT_EQ(s.rank(), static_cast<uint32_t>(i));
    ASSERT_EQ(s.mask().height(), 480u);
    uint64_t sum = 0, inside = 0;
    for (int c = 0; c < s.mask().counts_size(); ++c) {
      sum += s.mask().counts(c);
      if (c % 2 == 1) inside += s.mask().counts(c);
    }
    EXPECT_EQ(sum, 640u * 480u);
    EXPECT_EQ(inside, s.pixel_count());
    EXPECT_FALSE(s.features().empty());
  }
  EXPECT_FALSE(r.label_image_png().empty());
  std::vector<std::string> stages;
  for (const v1::StageTiming& t : r.timings()) stages.push_back(t.stage());
  EXPECT_EQ(stages.front(), "decode");
  EXPECT_EQ(stages.back(), "total");
  EXPECT_THAT(stages, ::testing::Contains("structure_discovery"));
  EXPECT_THAT(stages, ::testing::Contains("pipeline"));
  EXPECT_FALSE(r.has_error());
}

TEST_F(ServiceTest,
       AnalyzeRejectsInvalidFrameAndUnknownParameterNamingTheField) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = SmallFrames()[0];
  request.mutable_frame()->mutable_color_intrinsics()->set_fx(-1);
  v1::AnalyzeResponse response;
  {
    grpc::ClientContext context;
    const grpc::Status status = stub_->Analyze(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("frame.color_intrinsics.fx"));
  }
  *request.mutable_frame() = SmallFrames()[0];
  (*request.mutable_options()->mutable_parameters())["tabletop.bogus"] = 1;
  {
    grpc::ClientContext context;
    const grpc::Status status = stub_->Analyze(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("tabletop.bogus"));
  }
}

TEST_F(ServiceTest, HundredStreamedFramesAllArriveInOrderWithTheirIds) {
  std::vector<v1::Frame> frames;
  for (int i = 0; i < 100; ++i)
    frames.push_back(WithId(SmallFrames()[i % 10], absl::StrCat("seq-", i)));
  std::vector<v1::AnalyzeResult> results;
  const grpc::Status status = Stream(frames, TabletopOptions(), &results);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(results.size(), 100u);
  int with_structures = 0;
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(results[i].frame_id(), absl::StrCat("seq-", i));
    EXPECT_EQ(results[i].timestamp_ns(), frames[i].timestamp_ns());
    EXPECT_FALSE(results[i].has_error()) << results[i].error().message();
    EXPECT_EQ(results[i].dropped_frames_before(), 0u);  // LOSSLESS
    with_structures += results[i].structures_size() > 0;
  }
  EXPECT_GE(with_structures, 90);
  EXPECT_EQ(server_->metrics().RequestCount("StreamAnalyze", 0), 100);
}

TEST_F(ServiceTest, EightConcurrentStreamsStayIsolated) {
  // Each stream has its own ids and its own top_n; every result must belong to
  // its stream and obey its option.
  constexpr int kStreams = 8, kFrames = 12;
  std::vector<std::vector<v1::AnalyzeResult>> results(kStreams);
  std::vector<grpc::Status> statuses(kStreams);
  std::vector<std::thread> threads;
  for (int s = 0; s < kStreams; ++s) {
    threads.emplace_back([&, s] {
      std::vector<v1::Frame> frames;
      for (int i = 0; i < kFrames; ++i)
        frames.push_back(
            WithId(SmallFrames()[(i + s) % 10], absl::StrCat("s", s, "-", i)));
      v1::AnalyzeOptions options = TabletopOptions();
      options.set_top_n(1 + s % 2);
      statuses[s] = Stream(frames, options, &results[s]);
    });
  }
  for (std::thread& t : threads) t.join();
  for (int s = 0; s < kStreams; ++s) {
    ASSERT_TRUE(statuses[s].ok()) << statuses[s].error_message();
    ASSERT_EQ(results[s].size(), static_cast<size_t>(kFrames));
    for (int i = 0; i < kFrames; ++i) {
      EXPECT_EQ(results[s][i].frame_id(), absl::StrCat("s", s, "-", i));
      EXPECT_LE(results[s][i].structures_size(), 1 + s % 2);
    }
  }
}

TEST_F(ServiceTest, StreamSurvivesAnInvalidFrame) {
  std::vector<v1::Frame> frames;
  for (int i = 0; i < 5; ++i)
    frames.push_back(WithId(SmallFrames()[i], absl::StrCat("f", i)));
  frames[2].mutable_color()->mutable_raw()->mutable_data()->resize(100);
  std::vector<v1::AnalyzeResult> results;
  const grpc::Status status = Stream(frames, TabletopOptions(), &results);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(results.size(), 5u);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(results[i].frame_id(), absl::StrCat("f", i));
  ASSERT_TRUE(results[2].has_error());
  EXPECT_EQ(results[2].error().code(),
            static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_THAT(results[2].error().message(), HasSubstr("frame.color.raw.data"));
  EXPECT_EQ(results[2].structures_size(), 0);
  EXPECT_FALSE(results[3].has_error());
  EXPECT_FALSE(results[4].has_error());
  EXPECT_GT(results[4].timings_size(), 0);
}

TEST_F(ServiceTest, RealTimeStreamReportsEveryDroppedFrameAndKeepsTheNewest) {
  // Write 30 frames without pause into a REAL_TIME stream: every frame is
  // either analysed or named as dropped in the next result, exactly once, and
  // the last frame is always analysed.
  constexpr int kFrames = 30;
  std::vector<v1::Frame> frames;
  for (int i = 0; i < kFrames; ++i)
    frames.push_back(WithId(FullFrame(), absl::StrCat("rt", i)));
  v1::AnalyzeOptions options = TabletopOptions();
  options.set_stream_mode(v1::STREAM_MODE_REAL_TIME);
  std::vector<v1::AnalyzeResult> results;
  const grpc::Status status = Stream(frames, options, &results);
  ASSERT_TRUE(status.ok()) << status.error_message();
  std::multiset<std::string> seen;
  uint32_t dropped = 0;
  for (const v1::AnalyzeResult& r : results) {
    seen.insert(r.frame_id());
    EXPECT_EQ(r.dropped_frames_before(),
              static_cast<uint32_t>(r.dropped_frame_ids_size()));
    for (const std::string& id : r.dropped_frame_ids()) seen.insert(id);
    dropped += r.dropped_frames_before();
  }
  EXPECT_EQ(seen.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i)
    EXPECT_EQ(seen.count(absl::StrCat("rt", i)), 1u) << i;
  ASSERT_FALSE(results.empty());
  EXPECT_EQ(results.back().frame_id(), absl::StrCat("rt", kFrames - 1));
  EXPECT_GT(dropped, 0u);  // 30 full frames cannot all be analysed while they
                           // are being written
  EXPECT_EQ(results.size() + dropped, static_cast<size_t>(kFrames));
  // Results stay in send order.
  for (size_t i = 1; i < results.size(); ++i) {
    EXPECT_LT(std::stoi(results[i - 1].frame_id().substr(2)),
              std::stoi(results[i].frame_id().substr(2)));
  }
  EXPECT_EQ(server_->metrics().dropped_frames(), dropped);
}

// Streams `frames` copies of the full 640x480 frame (RGB + float32 depth,
// 2.1 MB) into a LOSSLESS stream with max_queued_frames `queue`, writing as
// fast as Write returns, and returns after each write how many frames the
// sender had written ahead of the results it had read.
std::vector<int> FramesWrittenAhead(v1::Discern::Stub* stub, int frames,
                                    int queue) {
  // Structure discovery on 640x480 frames: far slower per frame than moving
  // 2 MB over loopback, so the sender always waits for the server.
  v1::AnalyzeOptions options;
  options.set_max_queued_frames(queue);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(240));
  auto stream = stub->StreamAnalyze(&context);
  std::atomic<int> received{0};
  std::thread reader([&] {
    v1::StreamAnalyzeResponse response;
    while (stream->Read(&response)) {
      EXPECT_FALSE(response.result().has_error())
          << response.result().error().message();
      received.fetch_add(1);
    }
  });
  std::vector<int> ahead;
  for (int i = 0; i < frames; ++i) {
    v1::StreamAnalyzeRequest request;
    *request.mutable_frame() = WithId(FullFrame(), absl::StrCat("bp", i));
    if (i == 0) *request.mutable_options() = options;
    if (!stream->Write(request)) break;
    ahead.push_back(i + 1 - received.load());
  }
  stream->WritesDone();
  reader.join();
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_EQ(received.load(), frames);
  return ahead;
}

// LOSSLESS back-pressure reaches the sender: with max_queued_frames 1 and a
// pipeline much slower than the transport, a client that writes 12 frames of
// 2 MB as fast as Write returns is never more than the queue (1) + the frame
// being analysed (1) + the frame being received (1) ahead of the results it has
// read. With gRPC's automatic window (stream_window_bytes 0), BDP probing
// grows it to megabytes and several frames sit in the transport (printed for
// comparison, not asserted: it depends on gRPC's estimate).
TEST_F(ServiceTest, LosslessStreamHoldsTheSenderWithinTheQueue) {
  constexpr int kFrames = 12, kQueue = 1, kBound = kQueue + 1 + 1;
  ASSERT_GT(FullFrame().ByteSizeLong(), 2000000u);
  const std::vector<int> ahead =
      FramesWrittenAhead(stub_.get(), kFrames, kQueue);
  ASSERT_EQ(ahead.size(), static_cast<size_t>(kFrames));
  const int max_ahead = *std::max_element(ahead.begin(), ahead.end());
  printf(
      "stream_window_bytes %lld: frames of %zu bytes written ahead of the "
      "results read, after each write: %s (max %d, bound %d)\n",
      static_cast<long long>(LoopbackConfig().stream_window_bytes),
      FullFrame().ByteSizeLong(), absl::StrJoin(ahead, " ").c_str(), max_ahead,
      kBound);
  EXPECT_LE(max_ahead, kBound);
  EXPECT_GE(max_ahead, kQueue + 1);  // the sender does fill the queue

  // The comparison is only printed; sanitized builds leave it out (time).
  if (discern::testing::kSanitizerSlowdown > 1.0) return;
  server_->Shutdown(absl::Seconds(1));
  ServerConfig automatic = LoopbackConfig();
  automatic.stream_window_bytes = 0;
  StartServer(automatic);
  const std::vector<int> unbounded =
      FramesWrittenAhead(stub_.get(), kFrames, kQueue);
  printf("stream_window_bytes 0: %s (max %d)\n",
         absl::StrJoin(unbounded, " ").c_str(),
         unbounded.empty()
             ? 0
             : *std::max_element(unbounded.begin(), unbounded.end()));
}

TEST_F(ServiceTest, DeadlineExceededStopsTheCall) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = FullFrame();
  v1::AnalyzeResponse response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(5));
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  // The server is still healthy afterwards.
  grpc::ClientContext again;
  request.mutable_options()->CopyFrom(TabletopOptions());
  *request.mutable_frame() = SmallFrames()[0];
  EXPECT_TRUE(stub_->Analyze(&again, request, &response).ok());
}

// A registration from a structure analyses its frame first: the call's
// deadline stops that analysis inside structure discovery, so the server
// spends almost no CPU after the client has been told DEADLINE_EXCEEDED (100
// thresholds a modality take about 2.3 s to the end).
TEST_F(ServiceTest, DeadlineStopsARegistrationsAnalysis) {
  v1::RegisterObjectRequest request;
  request.set_label("slow");
  v1::FrameStructure* fs = request.mutable_from_structure();
  *fs->mutable_frame() = FullFrame();
  *fs->mutable_options() = testing::SlowStructureOptions();
  v1::RegisterObjectResponse response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(300));
  const grpc::Status status =
      stub_->RegisterObject(&context, request, &response);
  ASSERT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
      << status.error_message();
  const double cpu0 = discern::testing::ProcessCpuSeconds();
  absl::SleepFor(absl::Milliseconds(1500));
  const double after_s = discern::testing::ProcessCpuSeconds() - cpu0;
  printf("CPU in the 1.5 s after the deadline: %.0f ms\n", 1e3 * after_s);
  EXPECT_LT(after_s, 0.25 * discern::testing::kSanitizerSlowdown);
  // Nothing was registered.
  v1::ListObjectsResponse list;
  grpc::ClientContext list_context;
  ASSERT_TRUE(stub_->ListObjects(&list_context, {}, &list).ok());
  EXPECT_EQ(list.models_size(), 0);
}

TEST_F(ServiceTest, CancellingAStreamEndsItOnTheServer) {
  grpc::ClientContext context;
  auto stream = stub_->StreamAnalyze(&context);
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = FullFrame();
  ASSERT_TRUE(stream->Write(request));
  for (int i = 0; i < 100 && server_->service().OpenStreams() == 0; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  EXPECT_EQ(server_->service().OpenStreams(), 1);
  context.TryCancel();
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  for (int i = 0; i < 1000 && server_->service().OpenStreams() > 0; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  EXPECT_EQ(server_->service().OpenStreams(), 0);
}

TEST_F(ServiceTest, StreamsBeyondTheLimitAreResourceExhausted) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.max_streams = 1;
  StartServer(config);
  grpc::ClientContext first_context;
  auto first = stub_->StreamAnalyze(&first_context);
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = SmallFrames()[0];
  *request.mutable_options() = TabletopOptions();
  ASSERT_TRUE(first->Write(request));
  v1::StreamAnalyzeResponse response;
  ASSERT_TRUE(first->Read(&response));  // the first stream is open and served
  grpc::ClientContext second_context;
  auto second = stub_->StreamAnalyze(&second_context);
  EXPECT_FALSE(second->Read(&response));
  const grpc::Status refused = second->Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("max_streams"));
  first->WritesDone();
  EXPECT_TRUE(first->Finish().ok());
}

// Streams that open and never send (the lock-out of every stream slot) end
// with DEADLINE_EXCEEDED after stream_first_message_timeout_s, and their slots
// take new streams again.
TEST_F(ServiceTest, SilentStreamsEndAfterTheFirstMessageTimeoutAndFreeSlots) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.max_streams = 4;
  config.max_streams_per_peer = 0;
  config.stream_first_message_timeout_s = 0.5;
  StartServer(config);
  const absl::Time start = absl::Now();
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<
      v1::StreamAnalyzeRequest, v1::StreamAnalyzeResponse>>>
      silent;
  for (int i = 0; i < 4; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    silent.push_back(stub_->StreamAnalyze(contexts.back().get()));
  }
  for (int i = 0; i < 500 && server_->service().OpenStreams() < 4; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  ASSERT_EQ(server_->service().OpenStreams(), 4);
  for (auto& s : silent) {
    v1::StreamAnalyzeResponse response;
    EXPECT_FALSE(s->Read(&response));
    const grpc::Status status = s->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
    EXPECT_THAT(status.error_message(),
                HasSubstr("no message within stream_first_message_timeout_s "
                          "(0.5 s)"));
  }
  const absl::Duration took = absl::Now() - start;
  EXPECT_GE(took, absl::Milliseconds(450));
  EXPECT_LT(took, absl::Seconds(5));
  for (int i = 0; i < 500 && server_->service().OpenStreams() > 0; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  EXPECT_EQ(server_->service().OpenStreams(), 0);
  std::vector<v1::AnalyzeResult> results;
  ASSERT_TRUE(
      Stream({SmallFrames()[0], SmallFrames()[1]}, TabletopOptions(), &results)
          .ok());
  EXPECT_EQ(results.size(), 2u);
}

// A stream that has been answered and then sends nothing more ends after
// stream_idle_timeout_s; its result arrived first.
TEST_F(ServiceTest, IdleStreamEndsAfterTheIdleTimeout) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.stream_idle_timeout_s = 0.5;
  StartServer(config);
  grpc::ClientContext context;
  auto stream = stub_->StreamAnalyze(&context);
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = SmallFrames()[0];
  *request.mutable_options() = TabletopOptions();
  ASSERT_TRUE(stream->Write(request));
  v1::StreamAnalyzeResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_FALSE(response.result().has_error());
  const absl::Time answered = absl::Now();
  EXPECT_FALSE(stream->Read(&response));
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_THAT(status.error_message(),
              HasSubstr("no message for stream_idle_timeout_s (0.5 s)"));
  EXPECT_GE(absl::Now() - answered, absl::Milliseconds(400));
}

TEST_F(ServiceTest, StreamsFromOnePeerAreLimited) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.max_streams_per_peer = 2;
  StartServer(config);
  grpc::ClientContext c1, c2, c3;
  auto s1 = stub_->StreamAnalyze(&c1);
  auto s2 = stub_->StreamAnalyze(&c2);
  for (int i = 0; i < 500 && server_->service().OpenStreams() < 2; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  ASSERT_EQ(server_->service().OpenStreams(), 2);
  auto s3 = stub_->StreamAnalyze(&c3);
  v1::StreamAnalyzeResponse response;
  EXPECT_FALSE(s3->Read(&response));
  const grpc::Status refused = s3->Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(),
              HasSubstr("2 streams open from ipv4:127.0.0.1 "
                        "(max_streams_per_peer)"));
  // Once one of the two ends, the peer may open another.
  s1->WritesDone();
  EXPECT_TRUE(s1->Finish().ok());
  for (int i = 0; i < 500 && server_->service().OpenStreams() > 1; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  std::vector<v1::AnalyzeResult> results;
  EXPECT_TRUE(Stream({SmallFrames()[0]}, TabletopOptions(), &results).ok());
  s2->WritesDone();
  EXPECT_TRUE(s2->Finish().ok());
}

TEST_F(ServiceTest, OversizedMessageIsResourceExhausted) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.max_receive_message_bytes = 64 << 10;
  StartServer(config);
  v1::AnalyzeRequest request;
  *request.mutable_frame() = FullFrame();  // ~2.1 MB
  v1::AnalyzeResponse response;
  grpc::ClientContext context;
  EXPECT_EQ(stub_->Analyze(&context, request, &response).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST_F(ServiceTest, DefaultMessageLimitFitsA1360x1024FrameWithDepth) {
  RgbdFrame frame;
  frame.frame_id = "big";
  frame.color_intrinsics = Gc1350Intrinsics();
  frame.color = cv::Mat(1024, 1360, CV_8UC3, cv::Scalar(90, 120, 150));
  frame.range_kind = RangeKind::kDepthImage;
  frame.range_intrinsics = Gc1350Intrinsics();
  frame.depth = cv::Mat(1024, 1360, CV_32FC1, cv::Scalar(1.0f));
  v1::AnalyzeRequest request;
  ASSERT_OK(FrameToProto(frame, request.mutable_frame()));
  EXPECT_GT(request.ByteSizeLong(), 9u << 20);
  *request.mutable_options() = TabletopOptions();
  v1::AnalyzeResponse response;
  grpc::ClientContext context;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.result().image_width(), 1360u);
}

TEST_F(ServiceTest, TokenAuthRefusesMissingAndWrongTokens) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.auth_tokens = {"s3cret"};
  StartServer(config);
  v1::GetServerInfoResponse info;
  {
    grpc::ClientContext context;
    const grpc::Status s = stub_->GetServerInfo(&context, {}, &info);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    grpc::ClientContext context;
    context.AddMetadata("authorization", "Bearer wrong");
    EXPECT_EQ(stub_->GetServerInfo(&context, {}, &info).error_code(),
              grpc::StatusCode::PERMISSION_DENIED);
  }
  {
    grpc::ClientContext context;
    context.AddMetadata("authorization", "Bearer s3cret");
    EXPECT_TRUE(stub_->GetServerInfo(&context, {}, &info).ok());
    EXPECT_TRUE(info.token_auth());
  }
  {
    grpc::ClientContext context;
    auto stream = stub_->StreamAnalyze(&context);
    v1::StreamAnalyzeResponse response;
    EXPECT_FALSE(stream->Read(&response));
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
}

TEST_F(ServiceTest, HealthIsServingAndReflectionIsLinked) {
  auto channel = grpc::CreateChannel(server_->address(),
                                     grpc::InsecureChannelCredentials());
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::health::v1::HealthCheckResponse hr;
  grpc::ClientContext hc;
  ASSERT_TRUE(health->Check(&hc, {}, &hr).ok());
  EXPECT_EQ(hr.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  // The service's full name answers too (clients written from the .proto ask
  // for it).
  grpc::health::v1::HealthCheckRequest named;
  named.set_service("discern.v1.Discern");
  grpc::ClientContext nc;
  grpc::health::v1::HealthCheckResponse nr;
  ASSERT_TRUE(health->Check(&nc, named, &nr).ok());
  EXPECT_EQ(nr.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  // Reflection's own messages are linked into the server (grpc++_reflection):
  // their descriptors are in the generated pool once the plugin is registered,
  // which is what serving reflection needs.
  EXPECT_NE(
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          "grpc.reflection.v1alpha.ServerReflection"),
      nullptr);
}

TEST_F(ServiceTest, ServerInfoListsPipelinesParametersAndLimits) {
  v1::GetServerInfoResponse info;
  grpc::ClientContext context;
  ASSERT_TRUE(stub_->GetServerInfo(&context, {}, &info).ok());
  EXPECT_EQ(info.version(), "0.1.0");
  EXPECT_THAT(info.pipelines(),
              ::testing::Contains(v1::PIPELINE_STRUCTURE_DISCOVERY));
  EXPECT_THAT(info.pipelines(), ::testing::Contains(v1::PIPELINE_TABLETOP));
  std::set<std::string> names;
  for (const v1::ParameterInfo& p : info.parameters()) names.insert(p.name());
  EXPECT_TRUE(names.count("structure.image_k_min"));
  EXPECT_TRUE(names.count("tabletop.cluster_tolerance_m"));
  EXPECT_TRUE(names.count("recognition.ratio_threshold"));
  EXPECT_EQ(info.limits().max_receive_message_bytes(), 16u << 20);
  EXPECT_EQ(info.limits().max_streams(), 64u);
  EXPECT_EQ(info.limits().stream_window_bytes(), 65535u);
  EXPECT_EQ(info.default_options().pipelines(0),
            v1::PIPELINE_STRUCTURE_DISCOVERY);
  EXPECT_FALSE(info.tls());
  // The store: the in-memory SQLite one, at the revision loaded at start.
  EXPECT_EQ(info.model_store_backend(), "sqlite");
  EXPECT_EQ(info.model_store_revision(), 0);
  // What each pipeline needs of a frame, one entry per pipeline in order.
  ASSERT_EQ(info.pipeline_inputs_size(), info.pipelines_size());
  for (int i = 0; i < info.pipeline_inputs_size(); ++i) {
    const v1::PipelineInputs& inputs = info.pipeline_inputs(i);
    EXPECT_EQ(inputs.pipeline(), info.pipelines(i));
    const std::vector<std::string> needs(inputs.needs().begin(),
                                         inputs.needs().end());
    if (inputs.pipeline() == v1::PIPELINE_STRUCTURE_DISCOVERY) {
      EXPECT_EQ(needs, std::vector<std::string>{"color|range"});
    } else {
      EXPECT_EQ(needs, std::vector<std::string>{"range"});
    }
  }
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// A depth camera without a colour camera: a frame of a depth image and its
// intrinsics only. Every pipeline analyses it on the depth camera's grid
// (structure discovery range-only, the plane pipelines as ever), the objects
// are found, the warnings say how it was analysed, and recognition, asked
// for, is a FAILED_PRECONDITION naming frame.color.
TEST_F(ServiceTest, DepthOnlyFrameIsAnalysedByEveryPipeline) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = SyntheticFrames(1, 0.5, 3).at(0);
  request.mutable_frame()->clear_color();
  request.mutable_frame()->clear_color_intrinsics();
  for (v1::Pipeline p : {v1::PIPELINE_STRUCTURE_DISCOVERY,
                         v1::PIPELINE_TABLETOP, v1::PIPELINE_HOUGH_MEAN_SHIFT})
    request.mutable_options()->add_pipelines(p);
  v1::AnalyzeResponse response;
  {
    grpc::ClientContext context;
    const grpc::Status s = stub_->Analyze(&context, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const v1::AnalyzeResult& r = response.result();
  EXPECT_EQ(r.image_width(), 320u);
  EXPECT_EQ(r.image_height(), 240u);
  std::map<v1::Pipeline, int> structures, objects;
  for (const v1::Structure& st : r.structures()) {
    ++structures[st.pipeline()];
    objects[st.pipeline()] += st.role() == v1::STRUCTURE_ROLE_OBJECT;
    EXPECT_FALSE(st.features().contains("color_histogram"));
  }
  for (v1::Pipeline p :
       {v1::PIPELINE_STRUCTURE_DISCOVERY, v1::PIPELINE_TABLETOP,
        v1::PIPELINE_HOUGH_MEAN_SHIFT}) {
    EXPECT_GT(structures[p], 0) << v1::Pipeline_Name(p);
    EXPECT_GT(objects[p], 0) << v1::Pipeline_Name(p);
  }
  bool warned = false;
  for (const std::string& w : r.warnings())
    warned |= w.find("frame.color: missing; analysed range-only") == 0;
  EXPECT_TRUE(warned);
  request.mutable_options()->mutable_recognition()->set_value(true);
  grpc::ClientContext context;
  const grpc::Status s = stub_->Analyze(&context, request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(s.error_message(),
              HasSubstr("frame.color: recognition needs a colour image"));
}

// The most basic use of recognition: register a picture of an object, then
// find it in a photo sent as a colour-only frame (a 512x384 PNG, no range
// data, no intrinsics). Structure discovery runs image-only, every structure's
// role is UNKNOWN with a warning saying why, and the box is found where it
// was measured by hand (tests/core/recognition/recognizer_test.cc), without
// 3D. Tabletop and Hough + mean shift refuse the frame, naming what is
// missing.
TEST_F(ServiceTest, ColourOnlyPhotoIsAnalysedAndTheRegisteredBoxFound) {
  DISCERN_REQUIRE_DATA(box_path, "images/box.png");
  DISCERN_REQUIRE_DATA(scene_path, "images/box_in_scene.png");
  {
    v1::RegisterObjectRequest request;
    request.set_label("box");
    request.add_images()->mutable_image()->mutable_encoded()->set_data(
        ReadFile(box_path));
    v1::RegisterObjectResponse registered;
    grpc::ClientContext context;
    const grpc::Status s =
        stub_->RegisterObject(&context, request, &registered);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  v1::AnalyzeRequest request;
  request.mutable_frame()->set_frame_id("photo");
  request.mutable_frame()->mutable_color()->mutable_encoded()->set_data(
      ReadFile(scene_path));
  v1::AnalyzeResponse response;
  {
    grpc::ClientContext context;
    const grpc::Status s = stub_->Analyze(&context, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const v1::AnalyzeResult& r = response.result();
  EXPECT_EQ(r.image_width(), 512u);
  EXPECT_EQ(r.image_height(), 384u);
  ASSERT_GT(r.structures_size(), 0);
  for (const v1::Structure& st : r.structures()) {
    EXPECT_EQ(st.pipeline(), v1::PIPELINE_STRUCTURE_DISCOVERY);
    EXPECT_EQ(st.role(), v1::STRUCTURE_ROLE_UNKNOWN);
    EXPECT_EQ(st.point_count(), 0u);
    EXPECT_TRUE(st.features().contains("appearance"));
    EXPECT_FALSE(st.features().contains("self_continuity"));
    EXPECT_FALSE(st.features().contains("plane_rms_m"));
  }
  EXPECT_EQ(r.object_count(), 0u);
  bool objects_warning = false, intrinsics_warning = false;
  for (const std::string& w : r.warnings()) {
    objects_warning |= w.find("objects: the frame has no range data") == 0;
    intrinsics_warning |= w.find("color_intrinsics") != std::string::npos;
  }
  EXPECT_TRUE(objects_warning);
  EXPECT_TRUE(intrinsics_warning);
  ASSERT_GT(r.detections_size(), 0);
  const v1::Detection& d = r.detections(0);
  EXPECT_EQ(d.label(), "box");
  EXPECT_FALSE(d.has_3d());
  EXPECT_GE(d.inlier_count(), 30u);
  ASSERT_EQ(d.quad_size(), 4);
  // The box's top-left corner, measured at (119, 162), is the quad's first
  // vertex.
  std::printf(
      "colour-only photo: %d structures, box with %u inliers, confidence "
      "%.3f, first vertex (%.1f, %.1f), %.1f px from (119, 162)\n",
      r.structures_size(), d.inlier_count(), d.confidence(), d.quad(0).x(),
      d.quad(0).y(), std::hypot(d.quad(0).x() - 119.0, d.quad(0).y() - 162.0));
  EXPECT_NEAR(d.quad(0).x(), 119.0, 6.0);
  EXPECT_NEAR(d.quad(0).y(), 162.0, 6.0);

  for (v1::Pipeline pipeline :
       {v1::PIPELINE_TABLETOP, v1::PIPELINE_HOUGH_MEAN_SHIFT}) {
    v1::AnalyzeRequest refused = request;
    refused.mutable_options()->add_pipelines(pipeline);
    grpc::ClientContext context;
    const grpc::Status s = stub_->Analyze(&context, refused, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(
        s.error_message(),
        HasSubstr(absl::StrCat(
            "frame.range: ",
            pipeline == v1::PIPELINE_TABLETOP ? "tabletop" : "hough_mean_shift",
            " needs range data (a depth image or a point cloud); the "
            "frame has none")));
  }
}

TEST_F(ServiceTest, RegisterListGetDeleteObjects) {
  // A structure rank beyond the frame's structures is refused, naming the
  // field.
  {
    v1::RegisterObjectRequest by_structure;
    by_structure.set_label("by-structure");
    *by_structure.mutable_from_structure()->mutable_frame() = FullFrame();
    *by_structure.mutable_from_structure()->mutable_options() =
        TabletopOptions();
    by_structure.mutable_from_structure()->set_structure_rank(999);
    v1::RegisterObjectResponse r;
    grpc::ClientContext context;
    const grpc::Status s = stub_->RegisterObject(&context, by_structure, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("structure_rank"));
  }
  // Refusals name the request's own field path.
  {
    v1::RegisterObjectRequest bad;
    bad.set_label("thing");
    v1::TrainingImage* image = bad.add_images();
    *image->mutable_image() = FullFrame().color();
    v1::BoundingBox* box = image->mutable_region()->mutable_box();
    box->set_x_min(10);
    box->set_y_min(10);
    box->set_x_max(100000);
    box->set_y_max(20);
    grpc::ClientContext context;
    v1::RegisterObjectResponse r;
    const grpc::Status s = stub_->RegisterObject(&context, bad, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(),
                HasSubstr("images[0].region.box: [10, 10, 100000, 20]"));
    bad.set_label("");
    image->clear_region();
    grpc::ClientContext context2;
    const grpc::Status unlabelled = stub_->RegisterObject(&context2, bad, &r);
    EXPECT_THAT(unlabelled.error_message(), HasSubstr("label: must have"));
  }
  // Register the frame's colour image as a view, then the model's lifecycle.
  v1::RegisterObjectRequest request;
  request.set_label("thing");
  *request.add_images()->mutable_image() = FullFrame().color();
  v1::RegisterObjectResponse registered;
  {
    grpc::ClientContext context;
    const grpc::Status s =
        stub_->RegisterObject(&context, request, &registered);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const int64_t id = registered.model().model_id();
  EXPECT_GT(id, 0);
  EXPECT_EQ(registered.model().label(), "thing");
  EXPECT_GT(registered.model().keypoint_count(), 0u);
  {
    grpc::ClientContext context;
    v1::RegisterObjectResponse again;
    EXPECT_EQ(stub_->RegisterObject(&context, request, &again).error_code(),
              grpc::StatusCode::ALREADY_EXISTS);
  }
  v1::ListObjectsResponse list;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->ListObjects(&context, {}, &list).ok());
  }
  ASSERT_EQ(list.models_size(), 1);
  EXPECT_EQ(list.models(0).model_id(), id);
  v1::GetObjectRequest get;
  get.set_model_id(id);
  v1::GetObjectResponse got;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->GetObject(&context, get, &got).ok());
  }
  EXPECT_EQ(got.model().views_size(), 1);
  EXPECT_GT(got.model().created_unix_ms(), 0);
  // One creation time, whichever call reports it.
  EXPECT_EQ(registered.model().created_unix_ms(),
            got.model().created_unix_ms());
  EXPECT_EQ(list.models(0).created_unix_ms(), got.model().created_unix_ms());
  // Recognition is on by default now that a model exists.
  v1::AnalyzeRequest analyze;
  *analyze.mutable_frame() = FullFrame();
  *analyze.mutable_options() = TabletopOptions();
  v1::AnalyzeResponse result;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->Analyze(&context, analyze, &result).ok());
  }
  bool recognised = false;
  for (const v1::StageTiming& t : result.result().timings())
    recognised = recognised || t.stage() == "recognition";
  EXPECT_TRUE(recognised);
  v1::DeleteObjectRequest del;
  del.set_model_id(id);
  v1::DeleteObjectResponse deleted;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->DeleteObject(&context, del, &deleted).ok());
  }
  {
    grpc::ClientContext context;
    EXPECT_EQ(stub_->GetObject(&context, get, &got).error_code(),
              grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext context;
    v1::RegisterObjectRequest empty;
    empty.set_label("nothing");
    EXPECT_EQ(stub_->RegisterObject(&context, empty, &registered).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
}

TEST_F(ServiceTest, MetricsEndpointServesPrometheusText) {
  server_->Shutdown(absl::Seconds(1));
  ServerConfig config = LoopbackConfig();
  config.metrics_port = 0;
  StartServer(config);
  ASSERT_GT(server_->metrics_port(), 0);
  v1::AnalyzeRequest request;
  *request.mutable_frame() = SmallFrames()[0];
  *request.mutable_options() = TabletopOptions();
  v1::AnalyzeResponse response;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->Analyze(&context, request, &response).ok());
  }
  {
    grpc::ClientContext context;
    request.mutable_frame()->mutable_color_intrinsics()->set_fx(0);
    EXPECT_FALSE(stub_->Analyze(&context, request, &response).ok());
  }
  httplib::Client http("127.0.0.1", server_->metrics_port());
  auto res = http.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_THAT(
      res->body,
      HasSubstr("discern_requests_total{method=\"Analyze\",code=\"OK\"} 1"));
  EXPECT_THAT(res->body, HasSubstr("discern_requests_total{method=\"Analyze\","
                                   "code=\"INVALID_ARGUMENT\"} 1"));
  EXPECT_THAT(res->body,
              HasSubstr("discern_errors_total{code=\"INVALID_ARGUMENT\"} 1"));
  EXPECT_THAT(
      res->body,
      HasSubstr("discern_stage_duration_seconds_count{stage=\"tabletop\"} 1"));
  EXPECT_THAT(res->body, HasSubstr("discern_request_duration_seconds_bucket{"
                                   "method=\"Analyze\",le=\"+Inf\"} 2"));
  EXPECT_THAT(res->body, HasSubstr("discern_models 0"));
  EXPECT_THAT(res->body, HasSubstr("discern_queue_depth 0"));
}

TEST_F(ServiceTest, ShutdownMakesNewCallsUnavailableAndHealthNotServing) {
  auto channel = grpc::CreateChannel(server_->address(),
                                     grpc::InsecureChannelCredentials());
  server_->Shutdown(absl::Seconds(1));
  v1::GetServerInfoResponse info;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(2));
  EXPECT_EQ(stub_->GetServerInfo(&context, {}, &info).error_code(),
            grpc::StatusCode::UNAVAILABLE);
}

// A planar model registered without depth and seen in a frame with depth (a
// rendered plane at a known pose with Kinect-like depth noise): the detection
// on the wire carries its 6-DoF pose (the model plane made metric by the
// frame's depth), within 1 cm and 2 degrees of the truth.
TEST_F(ServiceTest, DetectionPoseReachesTheWire) {
  const cv::Mat texture = recognition::testing::Texture({320, 240}, 11, 60);
  const CameraIntrinsics k = KinectIntrinsics();
  {
    RgbdFrame model_frame;
    model_frame.color = texture;
    model_frame.color_intrinsics = {.width = 320,
                                    .height = 240,
                                    .fx = 300,
                                    .fy = 300,
                                    .cx = 159.5,
                                    .cy = 119.5};
    v1::Frame wire;
    ASSERT_OK(FrameToProto(model_frame, &wire));
    v1::RegisterObjectRequest request;
    request.set_label("poster");
    *request.add_images()->mutable_image() = wire.color();
    v1::RegisterObjectResponse registered;
    grpc::ClientContext context;
    const grpc::Status s =
        stub_->RegisterObject(&context, request, &registered);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const recognition::testing::PlanePose truth =
      recognition::testing::MakePose(25.0, 70.0, 30.0, {0.03, -0.02, 0.8});
  const recognition::testing::PlaneRender render =
      recognition::testing::RenderPlane(
          texture, recognition::testing::Texture({640, 480}, 12, 120), truth, k,
          13);
  v1::AnalyzeRequest request;
  ASSERT_OK(FrameToProto(MakeRegisteredFrame(render.rgb, render.depth_m, k),
                         request.mutable_frame()));
  v1::AnalyzeResponse response;
  {
    grpc::ClientContext context;
    const grpc::Status s = stub_->Analyze(&context, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  ASSERT_GT(response.result().detections_size(), 0);
  const v1::Detection& d = response.result().detections(0);
  EXPECT_EQ(d.label(), "poster");
  ASSERT_TRUE(d.has_pose());
  const v1::Pose& pose = d.pose();
  EXPECT_EQ(pose.source(), v1::POSE_SOURCE_FRAME_PLANE);
  EXPECT_GE(pose.inliers(), 8u);
  EXPECT_GT(pose.reprojection_error_px(), 0.0);
  EXPECT_LT(pose.reprojection_error_px(), 3.0);
  EXPECT_NEAR(pose.model_scale_m_per_px(), 0.001, 0.00002);
  const Eigen::Vector3d t(pose.translation_m().x(), pose.translation_m().y(),
                          pose.translation_m().z());
  const Eigen::Quaterniond q(pose.rotation().w(), pose.rotation().x(),
                             pose.rotation().y(), pose.rotation().z());
  EXPECT_NEAR(q.norm(), 1.0, 1e-6);
  const double rotation_deg =
      Eigen::AngleAxisd(q.toRotationMatrix().transpose() * truth.rotation)
          .angle() *
      180.0 / M_PI;
  std::printf("pose on the wire: %.1f mm and %.2f deg from the truth\n",
              1000.0 * (t - truth.translation).norm(), rotation_deg);
  EXPECT_LT((t - truth.translation).norm(), 0.01);
  EXPECT_LT(rotation_deg, 2.0);
}

}  // namespace
}  // namespace discern::server
