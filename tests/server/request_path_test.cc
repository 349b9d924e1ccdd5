// The server's request path (server/request_path.h) as functions, and the
// pipeline prerequisites through a real in-process server: a frame without
// range data is refused naming frame.range and the pipeline before its colour
// image is decoded, in Analyze and in a stream.

#include "server/request_path.h"

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpcpp/support/byte_buffer.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/image_bombs.h"
#include "tests/testing/status_matchers.h"

namespace discern::server {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::AllOf;
using testing::Connect;
using ::testing::HasSubstr;
using testing::LoopbackConfig;
using testing::SyntheticFrames;

const v1::Frame& SmallFrame() {
  static const auto* frame = new v1::Frame(SyntheticFrames(1, 0.25, 3).at(0));
  return *frame;
}

// A colour-only frame whose colour image is a valid 4096 x 4096 grey PNG (a
// few KB that decode to 50 MB as BGR), with intrinsics of its size.
v1::Frame ColourOnlyBigPng() {
  v1::Frame f = SmallFrame();
  f.clear_range();
  f.clear_range_intrinsics();
  f.mutable_color()->mutable_encoded()->set_data(
      discern::testing::PngBomb(4096, 4096));
  f.mutable_color_intrinsics()->set_width(4096);
  f.mutable_color_intrinsics()->set_height(4096);
  return f;
}

grpc::ByteBuffer Bytes(const google::protobuf::Message& m) {
  const std::string s = m.SerializeAsString();
  grpc::Slice slice(s);
  return grpc::ByteBuffer(&slice, 1);
}

pipeline::PipelineOptions Only(pipeline::PipelineKind kind) {
  pipeline::PipelineOptions o;
  o.pipelines = {kind};
  return o;
}

TEST(CheckPrerequisites, RangePipelinesNeedRangeDataAndAreNamed) {
  v1::Frame colour_only = SmallFrame();
  colour_only.clear_range();
  for (pipeline::PipelineKind kind :
       {pipeline::PipelineKind::kTabletop,
        pipeline::PipelineKind::kHoughMeanShift}) {
    EXPECT_THAT(
        CheckPrerequisites(Only(kind), colour_only),
        StatusIs(absl::StatusCode::kFailedPrecondition,
                 AllOf(HasSubstr("frame.range: "),
                       HasSubstr(pipeline::PipelineName(kind)),
                       HasSubstr("needs range data (a depth image or a point "
                                 "cloud); the frame has none"))));
    EXPECT_THAT(CheckPrerequisites(Only(kind), SmallFrame()), IsOk());
  }
  // Structure discovery runs image-only on it, unless its image
  // segmentations are off.
  EXPECT_THAT(CheckPrerequisites({}, colour_only), IsOk());
  pipeline::PipelineOptions range_only;
  range_only.parameters = {{"structure.use_image", 0}};
  EXPECT_THAT(CheckPrerequisites(range_only, colour_only),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("frame.range: structure_discovery with "
                                 "structure.use_image = 0 needs range data")));
  // An empty RangeData (no member of its oneof set) is no range data either.
  v1::Frame empty_range = SmallFrame();
  empty_range.mutable_range()->Clear();
  EXPECT_THAT(
      CheckPrerequisites(Only(pipeline::PipelineKind::kTabletop), empty_range),
      StatusIs(absl::StatusCode::kFailedPrecondition,
               HasSubstr("tabletop needs range data")));
  // The first pipeline that needs it is named; the field prefix is the
  // caller's.
  pipeline::PipelineOptions two;
  two.pipelines = {pipeline::PipelineKind::kStructureDiscovery,
                   pipeline::PipelineKind::kTabletop};
  EXPECT_THAT(
      CheckPrerequisites(two, colour_only, "from_structure.frame"),
      StatusIs(absl::StatusCode::kFailedPrecondition,
               HasSubstr("from_structure.frame.range: tabletop needs range")));
}

TEST(DecodeFrame, RangePrerequisiteIsCheckedBeforeTheColourIsDecoded) {
  // Decoding would succeed (the PNG is valid and within the pixel limit), so
  // an error naming frame.range shows that nothing was decoded.
  const v1::Frame f = ColourOnlyBigPng();
  const absl::Time start = absl::Now();
  const pipeline::PipelineOptions tabletop =
      Only(pipeline::PipelineKind::kTabletop);
  EXPECT_THAT(DecodeFrame(f, tabletop),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("frame.range: tabletop needs range data")));
  std::printf("a %zu-byte PNG of 4096 x 4096 refused in %.3f ms\n",
              f.color().encoded().data().size(),
              absl::ToDoubleMilliseconds(absl::Now() - start));
  // With range data the same frame is decoded: what the check spares.
  v1::Frame decodable = f;
  const float point[3] = {0.0f, 0.0f, 1.0f};
  decodable.mutable_range()->mutable_points()->set_xyz(
      std::string(reinterpret_cast<const char*>(point), sizeof(point)));
  const absl::Time decode_start = absl::Now();
  ASSERT_OK_AND_ASSIGN(RgbdFrame big, DecodeFrame(decodable, tabletop));
  EXPECT_EQ(big.color.cols, 4096);
  std::printf("with range data it is decoded in %.1f ms\n",
              absl::ToDoubleMilliseconds(absl::Now() - decode_start));
  // Structure discovery takes the colour-only frame as it is.
  ASSERT_OK_AND_ASSIGN(RgbdFrame colour_only, DecodeFrame(f, {}));
  EXPECT_EQ(colour_only.range_kind, RangeKind::kNone);
  // The frame_id cap comes first, and a frame without colour keeps its
  // "frame.color: missing" whatever the options.
  v1::Frame long_id = f;
  long_id.set_frame_id(std::string(300, 'x'));
  EXPECT_THAT(DecodeFrame(long_id, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.frame_id: must have at most 256")));
  EXPECT_THAT(DecodeFrame(v1::Frame(), {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.color: missing")));
  ASSERT_OK_AND_ASSIGN(RgbdFrame decoded, DecodeFrame(SmallFrame(), {}));
  EXPECT_EQ(decoded.range_kind, RangeKind::kDepthImage);
  EXPECT_EQ(decoded.color.cols, 160);
}

TEST(ReceiveStreamMessage, OverlongIdsAreCutAndOptionsAreTakenOrRefused) {
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = SmallFrame();
  request.mutable_frame()->set_frame_id(std::string(100000, 'i'));
  request.mutable_frame()->set_timestamp_ns(77);
  request.mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
  request.mutable_options()->set_stream_mode(v1::STREAM_MODE_REAL_TIME);
  StreamMessage m = ReceiveStreamMessage(&request);
  EXPECT_THAT(m.error, StatusIs(absl::StatusCode::kInvalidArgument,
                                HasSubstr("frame.frame_id: must have at most "
                                          "256 bytes, got 100000")));
  EXPECT_EQ(m.frame.frame_id(), std::string(256, 'i'));
  EXPECT_EQ(m.frame.timestamp_ns(), 77);
  EXPECT_FALSE(m.frame.has_color());  // the image is freed on receipt
  // The options are still read (and left in the request for the stream mode).
  ASSERT_TRUE(m.options.has_value());
  EXPECT_EQ(m.options->pipelines, std::vector<pipeline::PipelineKind>{
                                      pipeline::PipelineKind::kTabletop});
  EXPECT_EQ(request.options().stream_mode(), v1::STREAM_MODE_REAL_TIME);

  v1::StreamAnalyzeRequest bad_options;
  *bad_options.mutable_frame() = SmallFrame();
  (*bad_options.mutable_options()->mutable_parameters())["tabletop.nope"] = 1;
  m = ReceiveStreamMessage(&bad_options);
  EXPECT_THAT(m.error, StatusIs(absl::StatusCode::kInvalidArgument,
                                HasSubstr("tabletop.nope")));
  EXPECT_FALSE(m.options.has_value());
  EXPECT_TRUE(m.frame.has_color());
}

TEST(RequestPath, WholeAnalyzeAndStreamPathsOfBytes) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = SmallFrame();
  request.mutable_options()->add_pipelines(v1::PIPELINE_HOUGH_MEAN_SHIFT);
  ASSERT_OK_AND_ASSIGN(DecodedRequest decoded,
                       AnalyzeRequestPath(Bytes(request)));
  EXPECT_EQ(decoded.options.pipelines,
            std::vector<pipeline::PipelineKind>{
                pipeline::PipelineKind::kHoughMeanShift});
  EXPECT_EQ(decoded.frame.frame_id, SmallFrame().frame_id());

  request.mutable_frame()->clear_range();
  EXPECT_THAT(AnalyzeRequestPath(Bytes(request)),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("frame.range: hough_mean_shift needs")));
  grpc::Slice junk(std::string("\xff\xff\xff\xff garbage"));
  EXPECT_THAT(AnalyzeRequestPath(grpc::ByteBuffer(&junk, 1)),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("cannot parse request")));

  // A stream: the first message's options hold for the next frames.
  pipeline::PipelineOptions stream_options;
  v1::StreamAnalyzeRequest first;
  *first.mutable_frame() = SmallFrame();
  first.mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
  EXPECT_THAT(StreamRequestPath(Bytes(first), &stream_options), IsOk());
  EXPECT_EQ(stream_options.pipelines, std::vector<pipeline::PipelineKind>{
                                          pipeline::PipelineKind::kTabletop});
  v1::StreamAnalyzeRequest second;
  *second.mutable_frame() = SmallFrame();
  second.mutable_frame()->clear_range();
  EXPECT_THAT(StreamRequestPath(Bytes(second), &stream_options),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("frame.range: tabletop needs range data")));
}

// Through the service: a tabletop Analyze answers FAILED_PRECONDITION naming
// frame.range, and a stream gets an error result for that frame and goes on.
TEST(RequestPathService, ColourOnlyFrameIsRefusedInAnalyzeAndInAStream) {
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<DiscernServer> server,
                       DiscernServer::Start(LoopbackConfig()));
  auto stub = Connect(*server);
  {
    v1::AnalyzeRequest request;
    *request.mutable_frame() = ColourOnlyBigPng();
    request.mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
    v1::AnalyzeResponse response;
    grpc::ClientContext context;
    const grpc::Status status = stub->Analyze(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(status.error_message(),
                HasSubstr("frame.range: tabletop needs range data (a depth "
                          "image or a point cloud); the frame has none"));
  }
  {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(60));
    auto stream = stub->StreamAnalyze(&context);
    const std::vector<v1::Frame> frames = {SmallFrame(), ColourOnlyBigPng(),
                                           SmallFrame()};
    for (size_t i = 0; i < frames.size(); ++i) {
      v1::StreamAnalyzeRequest request;
      *request.mutable_frame() = frames[i];
      request.mutable_frame()->set_frame_id(absl::StrCat("f", i));
      if (i == 0) *request.mutable_options() = testing::TabletopOptions();
      ASSERT_TRUE(stream->Write(request));
    }
    stream->WritesDone();
    std::vector<v1::AnalyzeResult> results;
    v1::StreamAnalyzeResponse response;
    while (stream->Read(&response)) results.push_back(response.result());
    EXPECT_TRUE(stream->Finish().ok());
    ASSERT_EQ(results.size(), 3u);
    EXPECT_FALSE(results[0].has_error());
    EXPECT_EQ(results[1].frame_id(), "f1");
    EXPECT_EQ(results[1].error().code(),
              static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
    EXPECT_THAT(results[1].error().message(),
                HasSubstr("frame.range: tabletop needs range data"));
    EXPECT_FALSE(results[2].has_error());
  }
  server->Shutdown(absl::Seconds(5));
}

}  // namespace
}  // namespace discern::server
