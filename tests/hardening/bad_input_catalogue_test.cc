// The bad-input catalogue (issue 9): every kind of bad request a client can
// send, through a real DiscernServer on a loopback channel. Each case must be
// answered with the precise gRPC code and a message naming the field, and
// afterwards the server must still be healthy: the health check says SERVING
// and a good frame is analysed. Streams: garbage after good frames gets
// per-frame error results while the stream goes on; a client process killed
// mid-stream (SIGKILL, no goodbye) leaves no open stream behind.

#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"
#include "protos/grpc/health/v1/health.grpc.pb.h"
#include "tests/client/subprocess.h"
#include "tests/server/server_test_util.h"

namespace discern::server {
namespace {

using testing::Connect;
using ::testing::HasSubstr;
using testing::LoopbackConfig;
using testing::SyntheticFrames;
using testing::TabletopOptions;

// 160x120 synthetic frames: raw RGB8 colour, raw FLOAT32 depth (metres), Kinect
// intrinsics scaled.
const std::vector<v1::Frame>& GoodFrames() {
  static const auto* frames =
      new std::vector<v1::Frame>(SyntheticFrames(4, 0.25, 21));
  return *frames;
}

// The first frame's colour as PNG or JPEG file bytes (OpenCV's encoders, as a
// client would make them).
std::string ColorAs(const std::string& ext) {
  const v1::RawImage& raw = GoodFrames()[0].color().raw();
  const cv::Mat rgb(static_cast<int>(raw.height()),
                    static_cast<int>(raw.width()), CV_8UC3,
                    const_cast<char*>(raw.data().data()));
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(ext, rgb, bytes));
  return std::string(bytes.begin(), bytes.end());
}

void SetFloatDepth(v1::Frame* f, int x, int y, float value) {
  v1::RawDepth* d = f->mutable_range()->mutable_raw_depth();
  const size_t stride =
      d->stride_bytes() == 0 ? d->width() * 4 : d->stride_bytes();
  std::memcpy(d->mutable_data()->data() + stride * y + 4 * x, &value,
              sizeof(value));
}

struct BadCase {
  std::string name;
  std::function<void(v1::AnalyzeRequest*)> spoil;
  grpc::StatusCode code;
  std::string field;  // the message must contain it
};

std::vector<BadCase> Catalogue() {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<BadCase> c;
  c.push_back({"no frame", [](v1::AnalyzeRequest* r) { r->clear_frame(); },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color"});
  c.push_back({"empty colour image",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->Clear();
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color"});
  c.push_back({"zero width",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_width(
                     0);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw"});
  c.push_back({"zero height",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_height(
                     0);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw"});
  c.push_back({"huge size",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_width(
                     4000000000u);
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_height(
                     4000000000u);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw"});
  c.push_back({"colour data shorter than its size",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()
                     ->mutable_color()
                     ->mutable_raw()
                     ->mutable_data()
                     ->resize(100);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw.data"});
  c.push_back({"colour data longer than its size",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()
                     ->mutable_color()
                     ->mutable_raw()
                     ->mutable_data()
                     ->append(7, 'x');
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw.data"});
  c.push_back(
      {"stride below the row length",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_color()->mutable_raw()->set_stride_bytes(
             5);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw.stride_bytes"});
  c.push_back({"depth data shorter than its size",
               [](v1::AnalyzeRequest* r) {
                 std::string* d = r->mutable_frame()
                                      ->mutable_range()
                                      ->mutable_raw_depth()
                                      ->mutable_data();
                 d->resize(d->size() - 4);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range.raw_depth.data"});
  c.push_back({"depth size disagreeing with the range intrinsics",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_range_intrinsics()->set_width(161);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.range_intrinsics"});
  c.push_back({"colour size disagreeing with the colour intrinsics",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color_intrinsics()->set_height(
                     119);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color_intrinsics"});
  c.push_back({"+Inf depth",
               [inf](v1::AnalyzeRequest* r) {
                 SetFloatDepth(r->mutable_frame(), 3, 2, inf);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range.raw_depth.data"});
  c.push_back({"-Inf depth",
               [inf](v1::AnalyzeRequest* r) {
                 SetFloatDepth(r->mutable_frame(), 0, 0, -inf);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range.raw_depth.data"});
  c.push_back({"negative depth",
               [](v1::AnalyzeRequest* r) {
                 SetFloatDepth(r->mutable_frame(), 5, 5, -1.0f);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range.raw_depth.data"});
  c.push_back({"NaN depth units",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()
                     ->mutable_range()
                     ->mutable_raw_depth()
                     ->set_units_per_metre(std::nan(""));
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range.raw_depth.units_per_metre"});
  c.push_back({"zero focal length",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color_intrinsics()->set_fx(0);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.color_intrinsics.fx"});
  c.push_back({"negative focal length",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_range_intrinsics()->set_fy(-525);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.range_intrinsics.fy"});
  c.push_back(
      {"NaN focal length",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_color_intrinsics()->set_fy(std::nan(""));
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.color_intrinsics.fy"});
  c.push_back(
      {"singular transform",
       [](v1::AnalyzeRequest* r) {
         v1::Matrix4x4* m =
             r->mutable_frame()->mutable_range_to_color()->mutable_matrix();
         m->clear_values();
         for (int i = 0; i < 16; ++i) m->add_values(i == 15 ? 1.0 : 0.0);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.range_to_color.matrix"});
  c.push_back(
      {"non-rigid transform (scale 2)",
       [](v1::AnalyzeRequest* r) {
         v1::Matrix4x4* m =
             r->mutable_frame()->mutable_range_to_color()->mutable_matrix();
         m->clear_values();
         for (int i = 0; i < 16; ++i)
           m->add_values(i == 15 ? 1.0 : (i % 5 == 0 ? 2.0 : 0.0));
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.range_to_color.matrix"});
  c.push_back(
      {"transform with 15 values",
       [](v1::AnalyzeRequest* r) {
         v1::Matrix4x4* m =
             r->mutable_frame()->mutable_range_to_color()->mutable_matrix();
         m->clear_values();
         for (int i = 0; i < 15; ++i) m->add_values(0.0);
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.range_to_color.matrix.values"});
  c.push_back({"truncated PNG",
               [](v1::AnalyzeRequest* r) {
                 std::string png = ColorAs(".png");
                 png.resize(png.size() / 2);
                 v1::EncodedImage* e =
                     r->mutable_frame()->mutable_color()->mutable_encoded();
                 e->set_encoding(v1::IMAGE_ENCODING_PNG);
                 e->set_data(png);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.encoded.data"});
  c.push_back(
      {"PNG with a corrupt header",
       [](v1::AnalyzeRequest* r) {
         std::string png = ColorAs(".png");
         for (size_t i = 16; i < 24 && i < png.size(); ++i)
           png[i] = '\xff';  // IHDR width and height
         r->mutable_frame()->mutable_color()->mutable_encoded()->set_data(png);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.color.encoded.data"});
  c.push_back(
      {"truncated JPEG",
       [](v1::AnalyzeRequest* r) {
         const std::string jpeg = ColorAs(".jpg");
         r->mutable_frame()->mutable_color()->mutable_encoded()->set_data(
             jpeg.substr(0, jpeg.size() / 3));
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.color.encoded.data"});
  c.push_back({"JPEG signature followed by garbage",
               [](v1::AnalyzeRequest* r) {
                 std::string jpeg("\xff\xd8\xff\xe0", 4);
                 jpeg.append(200, '\x5a');
                 v1::EncodedImage* e =
                     r->mutable_frame()->mutable_color()->mutable_encoded();
                 e->set_encoding(v1::IMAGE_ENCODING_JPEG);
                 e->set_data(jpeg);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.encoded.data"});
  c.push_back(
      {"empty encoded image",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_color()->mutable_encoded()->clear_data();
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.color.encoded.data"});
  c.push_back({"unspecified pixel format",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_format(
                     v1::PIXEL_FORMAT_UNSPECIFIED);
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw.format"});
  c.push_back({"unknown pixel format value",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->mutable_color()->mutable_raw()->set_format(
                     static_cast<v1::PixelFormat>(42));
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.color.raw.format"});
  c.push_back(
      {"unspecified depth format",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_range()->mutable_raw_depth()->set_format(
             v1::DEPTH_FORMAT_UNSPECIFIED);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.range.raw_depth.format"});
  c.push_back(
      {"8-bit colour PNG sent as depth",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_range()->mutable_depth_png()->set_png(
             ColorAs(".png"));
       },
       grpc::StatusCode::INVALID_ARGUMENT, "frame.range.depth_png.png"});
  c.push_back({"point set of the wrong byte length",
               [](v1::AnalyzeRequest* r) {
                 v1::PointSet* p =
                     r->mutable_frame()->mutable_range()->mutable_points();
                 p->set_width(160);
                 p->set_height(120);
                 p->set_xyz(std::string(1001, '\0'));
               },
               grpc::StatusCode::INVALID_ARGUMENT, "frame.range.points"});
  c.push_back({"unknown parameter name",
               [](v1::AnalyzeRequest* r) {
                 (*r->mutable_options()
                       ->mutable_parameters())["tabletop.no_such_knob"] = 1;
               },
               grpc::StatusCode::INVALID_ARGUMENT, "tabletop.no_such_knob"});
  c.push_back(
      {"parameter out of range",
       [](v1::AnalyzeRequest* r) {
         (*r->mutable_options()
               ->mutable_parameters())["tabletop.min_cluster_points"] = -5;
       },
       grpc::StatusCode::INVALID_ARGUMENT, "tabletop.min_cluster_points"});
  c.push_back({"NaN parameter value",
               [](v1::AnalyzeRequest* r) {
                 (*r->mutable_options()
                       ->mutable_parameters())["tabletop.min_cluster_points"] =
                     std::nan("");
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "tabletop.min_cluster_points"});
  c.push_back({"unknown pipeline value",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_options()->add_pipelines(
                     static_cast<v1::Pipeline>(99));
               },
               grpc::StatusCode::INVALID_ARGUMENT, "pipelines"});
  return c;
}

class BadInputCatalogueTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(GoodFrames().size(), 4u);
    ServerConfig config = LoopbackConfig();
    config.max_receive_message_bytes =
        1 << 20;  // a 1 MiB limit keeps the oversized case cheap
    absl::StatusOr<std::unique_ptr<DiscernServer>> s =
        DiscernServer::Start(config);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = *std::move(s);
    stub_ = Connect(*server_);
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown(absl::Seconds(5));
  }

  v1::AnalyzeRequest GoodRequest() const {
    v1::AnalyzeRequest r;
    *r.mutable_frame() = GoodFrames()[0];
    *r.mutable_options() = TabletopOptions();
    return r;
  }

  // SERVING, and a good frame gets a result without error.
  void ExpectHealthy(const std::string& after) {
    auto channel = grpc::CreateChannel(server_->address(),
                                       grpc::InsecureChannelCredentials());
    auto health = grpc::health::v1::Health::NewStub(channel);
    grpc::health::v1::HealthCheckResponse hr;
    grpc::ClientContext hc;
    hc.set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(30));
    const grpc::Status hs = health->Check(&hc, {}, &hr);
    ASSERT_TRUE(hs.ok()) << after << ": " << hs.error_message();
    EXPECT_EQ(hr.status(), grpc::health::v1::HealthCheckResponse::SERVING)
        << after;
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(120));
    v1::AnalyzeResponse response;
    const grpc::Status status =
        stub_->Analyze(&context, GoodRequest(), &response);
    ASSERT_TRUE(status.ok()) << after << ": " << status.error_message();
    EXPECT_EQ(response.result().frame_id(), GoodFrames()[0].frame_id())
        << after;
    EXPECT_FALSE(response.result().has_error()) << after;
    EXPECT_GT(response.result().timings_size(), 0) << after;
  }

  std::unique_ptr<DiscernServer> server_;
  std::unique_ptr<v1::Discern::Stub> stub_;
};

TEST_F(BadInputCatalogueTest,
       EachBadRequestGetsItsCodeAndFieldAndTheServerStaysHealthy) {
  for (const BadCase& c : Catalogue()) {
    SCOPED_TRACE(c.name);
    v1::AnalyzeRequest request = GoodRequest();
    c.spoil(&request);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(60));
    v1::AnalyzeResponse response;
    const grpc::Status status = stub_->Analyze(&context, request, &response);
    EXPECT_EQ(status.error_code(), c.code) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(c.field));
  }
  ExpectHealthy("the catalogue");
}

// NaN depth is documented as "no reading" (frame.proto): it is accepted and
// analysed, never an error.
TEST_F(BadInputCatalogueTest, NanDepthIsNoReadingNotAnError) {
  v1::AnalyzeRequest request = GoodRequest();
  for (int x = 0; x < 40; ++x)
    SetFloatDepth(request.mutable_frame(), x, 10, std::nanf(""));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(120));
  v1::AnalyzeResponse response;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_FALSE(response.result().has_error());
  ExpectHealthy("NaN depth");
}

TEST_F(BadInputCatalogueTest,
       OversizedMessageIsResourceExhaustedNamingTheLimit) {
  v1::AnalyzeRequest request = GoodRequest();
  request.mutable_frame()->set_frame_id(
      std::string(2 << 20, 'x'));  // 2 MiB over a 1 MiB limit
  grpc::ClientContext context;
  v1::AnalyzeResponse response;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(status.error_message(), HasSubstr("larger than max"));
  ExpectHealthy("an oversized message");
}

TEST_F(BadInputCatalogueTest,
       StreamWithGarbageAfterGoodFramesGoesOnWithErrorResults) {
  std::vector<v1::StreamAnalyzeRequest> requests;
  for (int i = 0; i < 6; ++i) {
    v1::StreamAnalyzeRequest r;
    *r.mutable_frame() = GoodFrames()[i % 4];
    r.mutable_frame()->set_frame_id(absl::StrCat("f", i));
    if (i == 0) *r.mutable_options() = TabletopOptions();
    requests.push_back(std::move(r));
  }
  // Frames 2..4 are garbage: no colour, a truncated PNG, Inf depth; frame 5 is
  // good again.
  requests[2].mutable_frame()->clear_color();
  requests[3].mutable_frame()->mutable_color()->mutable_encoded()->set_data(
      ColorAs(".png").substr(0, 50));
  SetFloatDepth(requests[4].mutable_frame(), 1, 1,
                std::numeric_limits<float>::infinity());
  const std::vector<std::string> fields = {"",
                                           "",
                                           "frame.color",
                                           "frame.color.encoded.data",
                                           "frame.range.raw_depth.data",
                                           ""};

  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(120));
  auto stream = stub_->StreamAnalyze(&context);
  std::vector<v1::AnalyzeResult> results;
  std::thread reader([&] {
    v1::StreamAnalyzeResponse response;
    while (stream->Read(&response)) results.push_back(response.result());
  });
  for (const v1::StreamAnalyzeRequest& r : requests)
    ASSERT_TRUE(stream->Write(r));
  stream->WritesDone();
  reader.join();
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(results.size(), requests.size());
  for (size_t i = 0; i < results.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(results[i].frame_id(), absl::StrCat("f", i));
    if (fields[i].empty()) {
      EXPECT_FALSE(results[i].has_error()) << results[i].error().message();
      EXPECT_GT(results[i].timings_size(), 0);
    } else {
      ASSERT_TRUE(results[i].has_error());
      EXPECT_EQ(results[i].error().code(),
                static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
      EXPECT_THAT(results[i].error().message(), HasSubstr(fields[i]));
      EXPECT_EQ(results[i].structures_size(), 0);
    }
  }
  ExpectHealthy("a stream with garbage");
}

// A client process streaming at full speed is SIGKILLed (no WritesDone, no
// cancel): the server notices the dead connection, closes the stream and keeps
// serving. The client kills itself after its third result (a fixed 4 s was too
// short for a TSan build on a loaded machine: no result yet); the 120 s is
// only the backstop of a client that never gets that far.
TEST_F(BadInputCatalogueTest, ClientKilledMidStreamLeavesNoOpenStream) {
  const client::testing::RunResult run = client::testing::RunProcess(
      {DISCERN_VANISHING_CLIENT, server_->address(), "3"}, 120);
  EXPECT_EQ(run.exit_code, 128 + 9) << run.err;
  EXPECT_THAT(run.out, HasSubstr("result"))
      << "the client never got a result before it was killed: " << run.err;
  for (int i = 0; i < 3000 && server_->service().OpenStreams() > 0; ++i)
    absl::SleepFor(absl::Milliseconds(10));
  EXPECT_EQ(server_->service().OpenStreams(), 0);
  ExpectHealthy("a client killed mid-stream");
}

}  // namespace
}  // namespace discern::server
