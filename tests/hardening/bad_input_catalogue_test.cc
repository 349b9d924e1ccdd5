// The bad-input catalogue: every kind of bad request a client can
// send, through a real DiscernServer on a loopback channel. Each case must be
// answered with the precise gRPC code and a message naming the field, and
// afterwards the server must still be healthy: the health check says SERVING
// and a good frame is analysed. Streams: garbage after good frames gets
// per-frame error results while the stream goes on; a client process killed
// mid-stream (SIGKILL, no goodbye) leaves no open stream behind.

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"
#include "protos/grpc/health/v1/health.grpc.pb.h"
#include "server/logging.h"
#include "server/status_conversions.h"
#include "tests/client/subprocess.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/image_bombs.h"
#include "tests/testing/sanitizers.h"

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

// A 32x24 frame with depth: cheap to send and to analyse.
const v1::Frame& TinyFrame() {
  static const auto* frame = new v1::Frame(SyntheticFrames(1, 0.05, 21).at(0));
  return *frame;
}

// Resident memory of this process (the server and its test client), bytes.
int64_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  int64_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * ::sysconf(_SC_PAGESIZE);
}

// Samples ResidentBytes every 5 ms until destroyed; Peak() is the largest
// sample.
class ResidentPeak {
 public:
  ResidentPeak() : peak_(ResidentBytes()), thread_([this] { Run(); }) {}
  ~ResidentPeak() {
    stop_ = true;
    thread_.join();
  }
  int64_t Peak() const { return peak_.load(); }

 private:
  void Run() {
    while (!stop_) {
      const int64_t now = ResidentBytes();
      if (now > peak_.load()) peak_ = now;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  std::atomic<int64_t> peak_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Everything written to stderr (fd 2) while it lives, from this process's
// threads (the in-process server's log lines included).
class CapturedStderr {
 public:
  CapturedStderr() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    std::FILE* f = std::tmpfile();
    fd_ = ::dup(::fileno(f));
    std::fclose(f);
    ::dup2(fd_, 2);
  }
  ~CapturedStderr() { Restore(); }
  std::string Restore() {
    if (saved_ < 0) return text_;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    saved_ = -1;
    ::lseek(fd_, 0, SEEK_SET);
    char buffer[4096];
    ssize_t n = 0;
    while ((n = ::read(fd_, buffer, sizeof(buffer))) > 0)
      text_.append(buffer, n);
    ::close(fd_);
    return text_;
  }

 private:
  int saved_ = -1;
  int fd_ = -1;
  std::string text_;
};

// A StreamAnalyze call that writes `messages` (any bytes) one after the other,
// half-closes and collects the results.
class RawStream
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  RawStream(grpc::GenericStub* stub, std::vector<std::string> messages)
      : messages_(std::move(messages)) {
    context_.set_deadline(std::chrono::system_clock::now() +
                          std::chrono::seconds(60));
    stub->PrepareBidiStreamingCall(&context_,
                                   "/discern.v1.Discern/StreamAnalyze",
                                   grpc::StubOptions(), this);
    StartRead(&read_);
    WriteNext();
    StartCall();
  }
  void OnWriteDone(bool ok) override {
    if (ok) WriteNext();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    v1::StreamAnalyzeResponse response;
    EXPECT_TRUE(
        grpc::SerializationTraits<v1::StreamAnalyzeResponse>::Deserialize(
            &read_, &response)
            .ok());
    results_.push_back(response.result());
    StartRead(&read_);
  }
  void OnDone(const grpc::Status& status) override {
    status_ = status;
    done_.Notify();
  }
  grpc::Status Await(std::vector<v1::AnalyzeResult>* results) {
    done_.WaitForNotification();
    *results = results_;
    return status_;
  }

 private:
  void WriteNext() {
    if (next_ == messages_.size()) {
      StartWritesDone();
      return;
    }
    grpc::Slice slice(messages_[next_++]);
    write_ = grpc::ByteBuffer(&slice, 1);
    StartWrite(&write_);
  }
  grpc::ClientContext context_;
  std::vector<std::string> messages_;
  size_t next_ = 0;
  grpc::ByteBuffer write_, read_;
  std::vector<v1::AnalyzeResult> results_;
  grpc::Status status_;
  absl::Notification done_;
};

// The frame index in an id "<prefix><index>_xxx...".
int IndexOf(const std::string& id, const std::string& prefix) {
  if (id.rfind(prefix, 0) != 0) return -1;
  return std::atoi(id.c_str() + prefix.size());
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
  c.push_back({"neither a colour image nor range data",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->clear_color();
                 r->mutable_frame()->clear_range();
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.color: missing, and the frame has no range data"});
  c.push_back({"recognition asked for on a range-only frame",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->clear_color();
                 r->mutable_options()->mutable_recognition()->set_value(true);
               },
               grpc::StatusCode::FAILED_PRECONDITION,
               "frame.color: recognition needs a colour image"});
  c.push_back({"range-only cloud behind its origin, no camera",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->clear_color();
                 r->mutable_frame()->clear_range_intrinsics();
                 v1::PointSet* p =
                     r->mutable_frame()->mutable_range()->mutable_points();
                 const float xyz[6] = {0, 0, 1, 0, 0, -1};
                 p->set_xyz(std::string(reinterpret_cast<const char*>(xyz),
                                        sizeof(xyz)));
                 p->set_width(2);
                 p->set_height(1);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "1 of 2 points are not in front of its origin"});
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
  c.push_back(
      {"pose option out of range",
       [](v1::AnalyzeRequest* r) {
         (*r->mutable_options()
               ->mutable_parameters())["recognition.pose.min_inliers"] = 3;
       },
       grpc::StatusCode::INVALID_ARGUMENT, "recognition.pose.min_inliers"});
  c.push_back({"NaN parameter value",
               [](v1::AnalyzeRequest* r) {
                 (*r->mutable_options()
                       ->mutable_parameters())["tabletop.min_cluster_points"] =
                     std::nan("");
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "tabletop.min_cluster_points"});
  // Decompression bombs (a 211 KB PNG of 16384 x 16384 pixels) and cut JPEGs:
  // refused from the header, before anything is decoded.
  c.push_back(
      {"PNG bomb with intrinsics of its size",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_color()->mutable_encoded()->set_data(
             discern::testing::PngBomb(16384, 16384));
         r->mutable_frame()->mutable_color_intrinsics()->set_width(16384);
         r->mutable_frame()->mutable_color_intrinsics()->set_height(16384);
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.color.encoded.data: PNG header says 16384x16384 = "
       "268435456 pixels, more than the 16777216"});
  c.push_back(
      {"PNG bomb with the frame's intrinsics",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_color()->mutable_encoded()->set_data(
             discern::testing::PngBomb(16384, 16384));
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.color_intrinsics: size 160x120 differs from the PNG "
       "header's 16384x16384 (refused before decoding)"});
  c.push_back(
      {"depth PNG bomb",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_range()->mutable_depth_png()->set_png(
             discern::testing::PngBomb(16384, 16384));
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.range_intrinsics: size 160x120 differs from the PNG "
       "header's 16384x16384"});
  c.push_back(
      {"8-bit depth PNG of the right size",
       [](v1::AnalyzeRequest* r) {
         r->mutable_frame()->mutable_range()->mutable_depth_png()->set_png(
             discern::testing::PngBomb(160, 120));
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.range.depth_png.png: depth image is 1-bit"});
  c.push_back(
      {"JPEG cut in half, end marker appended",
       [](v1::AnalyzeRequest* r) {
         const std::string jpeg = ColorAs(".jpg");
         r->mutable_frame()->mutable_color()->mutable_encoded()->set_data(
             jpeg.substr(0, jpeg.size() / 2) + std::string("\xff\xd9", 2));
       },
       grpc::StatusCode::INVALID_ARGUMENT,
       "frame.color.encoded.data: corrupt JPEG"});
  c.push_back({"frame_id over 256 bytes",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_frame()->set_frame_id(std::string(300, 'i'));
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "frame.frame_id: must have at most 256 bytes, got 300"});
  // Work budgets (docs/hardening.md): refused before any work, naming the
  // option and the limit.
  c.push_back({"Hough votes over the budget",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_options()->clear_pipelines();
                 r->mutable_options()->add_pipelines(
                     v1::PIPELINE_HOUGH_MEAN_SHIFT);
                 auto& p = *r->mutable_options()->mutable_parameters();
                 p["hough_mean_shift.hough.theta_step_deg"] = 0.25;
                 p["hough_mean_shift.hough.phi_step_deg"] = 0.25;
                 p["hough_mean_shift.hough.vote_points"] = 1e6;
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "hough.vote_points: 1000000 points voting into 518400 cells"});
  c.push_back({"mean-shift visits over the budget",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_options()->clear_pipelines();
                 r->mutable_options()->add_pipelines(
                     v1::PIPELINE_HOUGH_MEAN_SHIFT);
                 auto& p = *r->mutable_options()->mutable_parameters();
                 p["hough_mean_shift.mean_shift.sample_points"] = 1e6;
                 p["hough_mean_shift.mean_shift.max_iterations"] = 1000;
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "mean_shift.sample_points: 1000000 samples"});
  c.push_back({"999 graph thresholds",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_options()->clear_pipelines();
                 r->mutable_options()->add_pipelines(
                     v1::PIPELINE_STRUCTURE_DISCOVERY);
                 auto& p = *r->mutable_options()->mutable_parameters();
                 p["structure.image_k_min"] = 1;
                 p["structure.image_k_max"] = 999;
                 p["structure.image_k_step"] = 1;
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "image_k_step: 1..999 by 1 is more than 100 image thresholds"});
  c.push_back({"pipeline listed twice",
               [](v1::AnalyzeRequest* r) {
                 r->mutable_options()->clear_pipelines();
                 r->mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
                 r->mutable_options()->add_pipelines(v1::PIPELINE_TABLETOP);
               },
               grpc::StatusCode::INVALID_ARGUMENT,
               "options.pipelines[1]: tabletop is listed twice"});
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
  // Frames 2..4 are garbage: neither colour nor range data, a truncated PNG,
  // Inf depth; frame 5 is good again.
  requests[2].mutable_frame()->clear_color();
  requests[2].mutable_frame()->clear_range();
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

// Bombs cost nothing: the 211 KB PNG of 16384 x 16384 pixels (cv::imdecode:
// 0.8 s and 320 MB for it; a colour one of that size 805 MB) is refused from
// its header, in a round trip of milliseconds and without the process growing.
TEST_F(BadInputCatalogueTest, DecompressionBombIsRefusedBeforeDecoding) {
  v1::AnalyzeRequest request = GoodRequest();
  request.mutable_frame()->mutable_color()->mutable_encoded()->set_data(
      discern::testing::PngBomb(16384, 16384));
  request.mutable_frame()->mutable_color_intrinsics()->set_width(16384);
  request.mutable_frame()->mutable_color_intrinsics()->set_height(16384);
  const int64_t before = ResidentBytes();
  ResidentPeak peak;
  const absl::Time start = absl::Now();
  grpc::ClientContext context;
  v1::AnalyzeResponse response;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  const double ms = absl::ToDoubleMilliseconds(absl::Now() - start);
  const int64_t growth = peak.Peak() - before;
  std::printf("bomb refused in %.1f ms, peak resident growth %.1f MiB: %s\n",
              ms, growth / 1048576.0, status.error_message().c_str());
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("refused before decoding"));
  EXPECT_LT(ms, 2000.0);
  EXPECT_LT(growth, int64_t{32} << 20);  // the 268 MB image never exists
  ExpectHealthy("a decompression bomb");
}

// A 30-byte RLE mask claiming 16384 x 16384 pixels is compared with the
// training image before the mask is allocated.
TEST_F(BadInputCatalogueTest,
       RleMaskLargerThanItsImageIsRefusedBeforeAllocating) {
  v1::RegisterObjectRequest request;
  request.set_label("rle_bomb");
  v1::TrainingImage* image = request.add_images();
  *image->mutable_image() = GoodFrames()[0].color();
  v1::RunLengthMask* mask = image->mutable_region()->mutable_mask();
  mask->set_width(16384);
  mask->set_height(16384);
  mask->add_counts(0);
  mask->add_counts(16384u * 16384u);
  grpc::ClientContext context;
  v1::RegisterObjectResponse response;
  const grpc::Status status =
      stub_->RegisterObject(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(),
              HasSubstr("images[0].region.mask: size 16384x16384 differs from "
                        "the image's 160x120"));
  ExpectHealthy("an RLE bomb");
}

// Error messages that quote client input are cut to a few hundred bytes,
// keeping the field at the front and the reason at the end: a 100 KB parameter
// name used to come back whole (and past gRPC's metadata limit the client saw
// only "metadata size exceeds limit").
TEST_F(BadInputCatalogueTest, EchoedClientInputIsCutToAFewHundredBytes) {
  v1::AnalyzeRequest request = GoodRequest();
  (*request.mutable_options()->mutable_parameters())[absl::StrCat(
      "tabletop.", std::string(100000, 'k'))] = 1.0;
  grpc::ClientContext context;
  v1::AnalyzeResponse response;
  const grpc::Status status = stub_->Analyze(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LE(status.error_message().size(), kMaxErrorMessageBytes + 40);
  EXPECT_THAT(status.error_message(), HasSubstr("parameters[\"tabletop.kkk"));
  EXPECT_THAT(status.error_message(), HasSubstr("kkk...(100009 bytes)\"]"));
  EXPECT_THAT(status.error_message(), HasSubstr("unknown option 'kkk"));
  EXPECT_THAT(status.error_message(), HasSubstr("(100000 bytes)"));
  std::printf("%zu-byte message: %s\n", status.error_message().size(),
              status.error_message().c_str());

  // The same in a stream's error result.
  grpc::ClientContext stream_context;
  auto stream = stub_->StreamAnalyze(&stream_context);
  v1::StreamAnalyzeRequest r;
  *r.mutable_frame() = GoodFrames()[0];
  *r.mutable_options() = request.options();
  ASSERT_TRUE(stream->Write(r));
  stream->WritesDone();
  v1::StreamAnalyzeResponse result;
  ASSERT_TRUE(stream->Read(&result));
  EXPECT_LE(result.result().error().message().size(),
            kMaxErrorMessageBytes + 40);
  EXPECT_THAT(result.result().error().message(),
              HasSubstr("unknown option 'kkk"));
  EXPECT_TRUE(stream->Finish().ok());
  ExpectHealthy("an echoed 100 KB parameter name");
}

// Requests that are not valid protobuf for their method: random bytes, a
// truncated message, a string that is not UTF-8, unknown groups nested 200
// deep. Each gets INVALID_ARGUMENT "cannot parse request" naming the request
// type, the log stays one JSON object per line (protobuf's own complaints
// included), and a flood of them writes a bounded number of lines.
TEST_F(BadInputCatalogueTest,
       UnparsableRequestsAreInvalidArgumentAndLogOneJsonLine) {
  const std::string good = GoodRequest().SerializeAsString();
  std::string deep;
  for (int i = 0; i < 200; ++i) deep += '\x9b';  // field 99 start group...
  for (int i = 0; i < 200; ++i) deep += '\x9c';  // ... and its end group
  // An AnalyzeRequest whose frame.frame_id holds the bytes FF FE.
  const std::string bad_utf8("\x0a\x04\x0a\x02\xff\xfe", 6);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"random bytes", std::string("\xde\xad\xbe\xef\x01\x02\x03", 7)},
      {"truncated message", good.substr(0, good.size() / 2)},
      {"invalid UTF-8 in frame_id", bad_utf8},
      {"groups nested 200 deep", deep.substr(0, 2) + "\x08" + deep},
  };
  grpc::GenericStub generic(grpc::CreateChannel(
      server_->address(), grpc::InsecureChannelCredentials()));
  auto call = [&](const std::string& bytes) {
    grpc::Slice slice(bytes);
    grpc::ByteBuffer request(&slice, 1), response;
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::seconds(30));
    // std::mutex and std::condition_variable (pthread underneath), which
    // ThreadSanitizer sees, hand the callback's status to this thread.
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    grpc::Status status;
    generic.UnaryCall(&context, "/discern.v1.Discern/Analyze",
                      grpc::StubOptions(), &request, &response,
                      [&](grpc::Status s) {
                        std::lock_guard<std::mutex> lock(mu);
                        status = std::move(s);
                        done = true;
                        cv.notify_one();
                      });
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done; });
    return status;
  };
  CapturedStderr captured;
  for (const auto& [name, bytes] : cases) {
    SCOPED_TRACE(name);
    const grpc::Status status = call(bytes);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(),
                HasSubstr("cannot parse request: its "));
    EXPECT_THAT(status.error_message(),
                HasSubstr("bytes are not a valid discern.v1.AnalyzeRequest"));
  }
  // A flood: 60 more within a second or two.
  const absl::Time flood_start = absl::Now();
  for (int i = 0; i < 60; ++i) {
    EXPECT_EQ(call(bad_utf8).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  const double flood_s = absl::ToDoubleSeconds(absl::Now() - flood_start);
  const std::string log = captured.Restore();
  int unparsable = 0, protobuf = 0, lines = 0;
  size_t begin = 0;
  while (begin < log.size()) {
    size_t end = log.find('\n', begin);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(begin, end - begin);
    begin = end + 1;
    if (line.empty()) continue;
    ++lines;
    EXPECT_THAT(line, ::testing::Not(HasSubstr("[libprotobuf")));
    nlohmann::json json = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(json.is_discarded()) << "not JSON: " << line;
    if (json.value("event", "") == "unparsable_request") {
      ++unparsable;
      EXPECT_EQ(json.value("method", ""), "Analyze");
      EXPECT_EQ(json.value("type", ""), "discern.v1.AnalyzeRequest");
    }
    if (json.value("event", "") == "protobuf") ++protobuf;
  }
  std::printf(
      "64 unparsable requests (60 in %.2f s): %d log lines, %d "
      "unparsable_request, %d protobuf\n",
      flood_s, lines, unparsable, protobuf);
  EXPECT_GE(unparsable, 1);
  const int bound = kLogBurst + 1 + static_cast<int>(flood_s + 1.0);
  EXPECT_LE(unparsable, bound);
  EXPECT_LE(protobuf, bound);

  // In a stream an unparsable message gets an error result, and the stream
  // goes on.
  std::vector<std::string> messages;
  for (int i = 0; i < 3; ++i) {
    v1::StreamAnalyzeRequest r;
    *r.mutable_frame() = GoodFrames()[i];
    r.mutable_frame()->set_frame_id(absl::StrCat("p", i));
    if (i == 0) *r.mutable_options() = TabletopOptions();
    messages.push_back(i == 1 ? bad_utf8 : r.SerializeAsString());
  }
  RawStream stream(&generic, messages);
  std::vector<v1::AnalyzeResult> results;
  const grpc::Status status = stream.Await(&results);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].frame_id(), "p0");
  EXPECT_FALSE(results[0].has_error());
  EXPECT_EQ(results[1].frame_id(), "");
  ASSERT_TRUE(results[1].has_error());
  EXPECT_EQ(results[1].error().code(),
            static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_THAT(results[1].error().message(),
              HasSubstr("not a valid discern.v1.StreamAnalyzeRequest"));
  EXPECT_THAT(results[1].error().message(),
              HasSubstr("(message 2 of the stream)"));
  EXPECT_EQ(results[2].frame_id(), "p2");
  EXPECT_FALSE(results[2].has_error()) << results[2].error().message();
  ExpectHealthy("unparsable requests");
}

// The crash of a REAL_TIME stream: tiny frames with 512 KiB ids, written as
// fast as the server reads them, while the client reads no result until it has
// written them all. Every id is refused on receipt and only its first 256
// bytes are kept, so the dropped-frame report stays small, every frame is
// either answered (an error result naming frame_id) or counted as dropped, and
// the process's resident memory stays within a bound that holds whatever the
// number of frames (the ids sent add up to 150 MiB).
TEST_F(BadInputCatalogueTest,
       RealTimeStreamOfOverlongIdsAnswersOrCountsEveryFrameInBoundedMemory) {
  constexpr int kFrames = 300;
  constexpr size_t kIdBytes = 512 << 10;
  const int64_t before = ResidentBytes();
  ResidentPeak peak;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(240));
  auto stream = stub_->StreamAnalyze(&context);
  v1::StreamAnalyzeRequest request;
  *request.mutable_frame() = TinyFrame();
  *request.mutable_options() = TabletopOptions();
  request.mutable_options()->set_stream_mode(v1::STREAM_MODE_REAL_TIME);
  const absl::Time start = absl::Now();
  int written = 0;
  for (int i = 0; i < kFrames; ++i) {
    std::string id = absl::StrCat("big", i, "_");
    id.resize(kIdBytes, 'x');
    request.mutable_frame()->set_frame_id(std::move(id));
    if (!stream->Write(request)) break;
    ++written;
    request.clear_options();
  }
  stream->WritesDone();
  std::vector<v1::AnalyzeResult> results;
  v1::StreamAnalyzeResponse response;
  while (stream->Read(&response)) results.push_back(response.result());
  const grpc::Status status = stream->Finish();
  const double seconds = absl::ToDoubleSeconds(absl::Now() - start);
  const int64_t growth = peak.Peak() - before;
  uint64_t dropped = 0;
  for (const v1::AnalyzeResult& r : results)
    dropped += r.dropped_frames_before();
  std::printf(
      "%d frames with %zu-byte ids in %.2f s: %zu answered, %llu reported "
      "dropped, peak resident growth %.1f MiB, stream %s\n",
      kFrames, kIdBytes, seconds, results.size(),
      static_cast<unsigned long long>(dropped), growth / 1048576.0,
      GrpcCodeName(static_cast<int>(status.error_code())));
  ASSERT_EQ(written, kFrames);
  ASSERT_TRUE(status.ok()) << status.error_message();
  for (const v1::AnalyzeResult& r : results) {
    SCOPED_TRACE(r.frame_id().substr(0, 16));
    EXPECT_LE(r.frame_id().size(), 256u);
    EXPECT_GE(IndexOf(r.frame_id(), "big"), 0);
    ASSERT_TRUE(r.has_error());
    EXPECT_EQ(r.error().code(),
              static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
    EXPECT_THAT(r.error().message(),
                HasSubstr("frame.frame_id: must have at most 256 bytes, got "
                          "524288"));
    EXPECT_LE(r.dropped_frame_ids_size(), 64);
    for (const std::string& id : r.dropped_frame_ids())
      EXPECT_LE(id.size(), 256u);
  }
  EXPECT_EQ(results.size() + dropped, static_cast<uint64_t>(kFrames));
  ASSERT_FALSE(results.empty());
  EXPECT_EQ(IndexOf(results.back().frame_id(), "big"), kFrames - 1);
#ifndef DISCERN_TEST_SANITIZED
  EXPECT_LT(growth, int64_t{64} << 20);
#else
  // ASan and TSan bring their own allocator (as in core/common/memory.cc), so
  // the resident size of a sanitizer build says nothing about what the code
  // holds.
  // The 150 MiB of ids freed pass through the sanitizer's allocator: under
  // ASan its quarantine holds up to 256 MiB of them resident (measured: 320 MiB
  // of growth, 26 MiB with quarantine_size_mb=0; Release: 11 MiB). The bound is
  // checked by the normal build; here every frame's answer or count is.
  std::printf("resident bound not checked: a sanitizer's allocator\n");
#endif
  ExpectHealthy("a REAL_TIME stream of overlong ids");
}

// A REAL_TIME stream of a 320x240 frame (structure discovery) and 400 tiny
// frames with 256-byte ids (the longest allowed), written without pause: far
// more than 64 frames arrive before a result is made. The count of dropped
// frames is exact and each result names the newest 64 of its dropped frames.
TEST_F(BadInputCatalogueTest,
       RealTimeStreamReportsTheExactDropCountAndTheNewestIds) {
  constexpr int kTiny = 400;
  std::vector<v1::StreamAnalyzeRequest> requests;
  v1::StreamAnalyzeRequest first;
  *first.mutable_frame() = SyntheticFrames(1, 0.5, 5).at(0);
  first.mutable_frame()->set_frame_id("t0_slow");
  first.mutable_options()->set_stream_mode(v1::STREAM_MODE_REAL_TIME);
  requests.push_back(first);
  for (int i = 1; i <= kTiny; ++i) {
    v1::StreamAnalyzeRequest r;
    *r.mutable_frame() = TinyFrame();
    std::string id = absl::StrCat("t", i, "_");
    id.resize(256, 'y');
    r.mutable_frame()->set_frame_id(std::move(id));
    requests.push_back(std::move(r));
  }
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(240));
  auto stream = stub_->StreamAnalyze(&context);
  std::vector<v1::AnalyzeResult> results;
  std::thread reader([&] {
    v1::StreamAnalyzeResponse response;
    while (stream->Read(&response)) results.push_back(response.result());
  });
  size_t written = 0;
  while (written < requests.size() && stream->Write(requests[written]))
    ++written;
  stream->WritesDone();
  reader.join();
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(written, requests.size());

  // The frames not answered, in send order, are the dropped ones; result k
  // reports the next dropped_frames_before of them and names the last 64.
  std::vector<bool> answered(requests.size(), false);
  for (const v1::AnalyzeResult& r : results) {
    const int i = IndexOf(r.frame_id(), "t");
    ASSERT_GE(i, 0) << r.frame_id();
    answered[i] = true;
  }
  std::vector<int> dropped;
  for (size_t i = 0; i < answered.size(); ++i)
    if (!answered[i]) dropped.push_back(static_cast<int>(i));
  size_t next = 0;
  uint32_t largest = 0;
  for (const v1::AnalyzeResult& r : results) {
    const uint32_t d = r.dropped_frames_before();
    largest = std::max(largest, d);
    ASSERT_LE(next + d, dropped.size());
    ASSERT_EQ(r.dropped_frame_ids_size(),
              static_cast<int>(std::min<uint32_t>(d, 64)));
    for (int k = 0; k < r.dropped_frame_ids_size(); ++k) {
      EXPECT_EQ(IndexOf(r.dropped_frame_ids(k), "t"),
                dropped[next + d - r.dropped_frame_ids_size() + k]);
    }
    next += d;
  }
  EXPECT_EQ(next, dropped.size());
  EXPECT_EQ(results.size() + dropped.size(), requests.size());
  EXPECT_TRUE(answered.back());
  // 400 small writes take less than the first frame's analysis.
  EXPECT_GT(largest, 64u) << "no result had more than 64 drops";
  std::printf("%zu frames: %zu answered, %zu dropped, at most %u per result\n",
              requests.size(), results.size(), dropped.size(), largest);
}

// With a 4 KiB send limit a result no longer fits: it is cut, says so, and
// the call (unary and stream) still succeeds.
TEST_F(BadInputCatalogueTest, ResultOverTheSendLimitIsCutAndSaysSo) {
  ServerConfig config = LoopbackConfig();
  config.max_send_message_bytes = 4096;
  absl::StatusOr<std::unique_ptr<DiscernServer>> small =
      DiscernServer::Start(config);
  ASSERT_TRUE(small.ok()) << small.status();
  auto stub = Connect(**small);
  v1::AnalyzeRequest request = GoodRequest();
  request.mutable_options()->mutable_include_label_image()->set_value(true);

  v1::AnalyzeResponse full;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->Analyze(&context, request, &full).ok());
  }
  ASSERT_GT(full.result().ByteSizeLong(), 4096u);
  EXPECT_FALSE(full.result().truncated());

  grpc::ClientContext context;
  v1::AnalyzeResponse cut;
  const grpc::Status status = stub->Analyze(&context, request, &cut);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_LE(cut.ByteSizeLong(), 4096u);
  EXPECT_TRUE(cut.result().truncated());
  EXPECT_THAT(cut.result().truncated_reason(),
              HasSubstr("exceeds max_send_message_bytes 4096"));
  EXPECT_EQ(cut.result().frame_id(), request.frame().frame_id());
  // Masks and the label image go first; the structures themselves fit.
  EXPECT_EQ(cut.result().structures_size(), full.result().structures_size());

  grpc::ClientContext stream_context;
  auto stream = stub->StreamAnalyze(&stream_context);
  for (int i = 0; i < 3; ++i) {
    v1::StreamAnalyzeRequest r;
    *r.mutable_frame() = GoodFrames()[i];
    r.mutable_frame()->set_frame_id(absl::StrCat("cut", i));
    if (i == 0) *r.mutable_options() = request.options();
    ASSERT_TRUE(stream->Write(r));
  }
  stream->WritesDone();
  int n = 0;
  v1::StreamAnalyzeResponse response;
  while (stream->Read(&response)) {
    EXPECT_EQ(response.result().frame_id(), absl::StrCat("cut", n));
    EXPECT_TRUE(response.result().truncated());
    ++n;
  }
  const grpc::Status stream_status = stream->Finish();
  EXPECT_TRUE(stream_status.ok()) << stream_status.error_message();
  EXPECT_EQ(n, 3);
  (*small)->Shutdown(absl::Seconds(5));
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
