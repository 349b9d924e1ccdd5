// Tests for robot recordings (core/io/recording.h, ros_messages.h and the
// kMcap / kRosbag2Sqlite layouts of sequence.h) on recordings written by other
// implementations: tests/node/write_recordings.js writes MCAP with @mcap/core,
// CDR with @foxglove/rosmsg2-serialization and @foxglove/cdr, and .db3 with
// SQLite, from frames this test knows pixel for pixel (a generated pattern, and
// the shared rgbd-sequence and TUM frames). Streaming the recording must give
// back the same frames as the files: same pixels, depth, intrinsics, stamps.

#include "core/io/recording.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/io/image_io.h"
#include "core/io/ros_messages.h"
#include "core/io/sequence.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/testing/node_recordings.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

constexpr int64_t kFirstStamp = 1700000000123456789;

// A colour pattern and a sloped depth plane with holes, `width` x `height`.
RgbdFrame PatternFrame(int width, int height, int index) {
  cv::Mat rgb(height, width, CV_8UC3), depth(height, width, CV_32FC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      rgb.at<cv::Vec3b>(y, x) = {
          static_cast<uint8_t>(x * 4 + index), static_cast<uint8_t>(y * 5),
          static_cast<uint8_t>((x * y + 7 * index) % 256)};
      depth.at<float>(y, x) =
          (x + y) % 17 == 0 ? 0.0f
                            : 0.8f + 0.001f * (3 * x + 2 * y) + 0.01f * index;
    }
  }
  CameraIntrinsics k{.width = width,
                     .height = height,
                     .fx = 58.5,
                     .fy = 59.25,
                     .cx = 31.5,
                     .cy = 23.75};
  RgbdFrame f = MakeRegisteredFrame(rgb, depth, k);
  f.timestamp_ns = kFirstStamp + index * 33333333;
  return f;
}

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    node_ = testing::FindNode();
    if (node_.empty())
      GTEST_SKIP() << "node not found (scripts/install_deps.sh installs it)";
    dir_ = fs::temp_directory_path() /
           absl::StrCat(
               "discern_recording_",
               ::testing::UnitTest::GetInstance()->current_test_info()->name(),
               "_", getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  // Writes `frames` and asks the node writer for `outputs` (path -> variant).
  void WriteRecordings(
      const std::vector<RgbdFrame>& frames,
      const std::vector<std::pair<std::string, std::string>>& outputs) {
    const std::string error =
        testing::WriteNodeRecordings(node_, dir_, frames, outputs);
    ASSERT_TRUE(error.empty()) << error;
  }

  std::string node_;
  fs::path dir_;
};

void ExpectSameIntrinsics(const CameraIntrinsics& a,
                          const CameraIntrinsics& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
}

// Largest |a - b| over the pixels of two CV_32FC1 images.
double MaxDepthDifference(const cv::Mat& a, const cv::Mat& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.type(), CV_32FC1);
  EXPECT_EQ(b.type(), CV_32FC1);
  if (a.size() != b.size()) return 1e9;
  return cv::norm(a, b, cv::NORM_INF);
}

bool SamePixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         cv::norm(a, b, cv::NORM_INF) == 0;
}

// Every frame of `path` equals `expected` (colour bit for bit, depth within
// `depth_tolerance_m`, intrinsics exactly, stamps to the nanosecond).
void ExpectFrames(const std::string& path,
                  const std::vector<RgbdFrame>& expected,
                  double depth_tolerance_m,
                  const SequenceReaderOptions& options = {}) {
  SCOPED_TRACE(path);
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<SequenceReader> seq,
                       SequenceReader::Create(path, options));
  EXPECT_THAT(seq->warnings(), ::testing::IsEmpty());
  ASSERT_EQ(seq->size(), expected.size()) << absl::StrJoin(seq->notes(), "\n");
  for (size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE(absl::StrCat("frame ", i));
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_EQ(f.timestamp_ns, expected[i].timestamp_ns);
    EXPECT_TRUE(SamePixels(ColorAsRgb(f), ColorAsRgb(expected[i])));
    ASSERT_EQ(f.range_kind, RangeKind::kDepthImage);
    EXPECT_LE(MaxDepthDifference(f.depth, expected[i].depth),
              depth_tolerance_m);
    ExpectSameIntrinsics(f.color_intrinsics, expected[i].color_intrinsics);
    ExpectSameIntrinsics(f.range_intrinsics, expected[i].range_intrinsics);
    EXPECT_TRUE(f.range_to_color.isApprox(Eigen::Isometry3d::Identity()));
  }
}

std::vector<RgbdFrame> PatternFrames(int n) {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < n; ++i) frames.push_back(PatternFrame(64, 48, i));
  return frames;
}

// The depth the recording stores in millimetres: round(z * 1000) / 1000.
std::vector<RgbdFrame> InMillimetres(std::vector<RgbdFrame> frames) {
  for (RgbdFrame& f : frames) {
    f.depth = f.depth.clone();
    f.depth.forEach<float>([](float& z, const int*) {
      z = static_cast<float>(std::lround(double{z} * 1000)) * 0.001f;
    });
  }
  return frames;
}

TEST_F(RecordingTest, ZstdChunkedIndexedMcapGivesTheFramesBack) {
  const std::vector<RgbdFrame> frames = PatternFrames(4);
  WriteRecordings(frames, {{"zstd.mcap", "zstd_raw"}});
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<Recording> rec,
                       OpenMcapFile((dir_ / "zstd.mcap").string()));
  EXPECT_THAT(rec->warnings(), ::testing::IsEmpty());
  // 2 camera_info + 4 colour + 4 depth messages on 4 topics.
  EXPECT_EQ(rec->messages().size(), 10u);
  EXPECT_EQ(rec->topics().size(), 4u);
  ExpectFrames((dir_ / "zstd.mcap").string(), frames, 0.0);
}

TEST_F(RecordingTest, ChoosesTopicsByTheStatedRuleAndReadsBigEndianLz4) {
  const std::vector<RgbdFrame> frames = PatternFrames(3);
  WriteRecordings(frames, {{"lz4.mcap", "lz4_bgr_mm_be"}});
  const std::string path = (dir_ / "lz4.mcap").string();
  ExpectFrames(path, InMillimetres(frames), 1e-6);
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<SequenceReader> seq,
                       SequenceReader::Create(path));
  EXPECT_EQ(seq->layout(), SequenceLayout::kMcap);
  const std::string notes = absl::StrJoin(seq->notes(), "\n");
  // The aligned depth wins over the unaligned one, colour over infrared.
  EXPECT_THAT(
      notes,
      HasSubstr(
          "colour: /cam/color/image_raw (sensor_msgs/Image, 3 messages)"));
  EXPECT_THAT(notes, HasSubstr("depth: /cam/aligned_depth_to_color/image_raw"));
  EXPECT_THAT(notes, HasSubstr("colour intrinsics: /cam/color/camera_info "
                               "(64x48, fx 58.50 fy 59.25"));

  // A named topic that is not there: the error lists what is.
  EXPECT_THAT(
      SequenceReader::Create(path, {.topics = {.color_topic = "/camera/rgb"}})
          .status(),
      StatusIs(
          absl::StatusCode::kInvalidArgument,
          ::testing::AllOf(
              HasSubstr("colour topic /camera/rgb is not in the recording"),
              HasSubstr("/cam/infra1/image_rect_raw (sensor_msgs/Image, cdr, 3 "
                        "messages)"),
              HasSubstr("/diagnostics_json ((no schema), json, 1 messages)"))));
  // A named depth topic of mono8 images opens, and its frames say why they
  // fail.
  ASSERT_OK_AND_ASSIGN(
      seq,
      SequenceReader::Create(
          path, {.topics = {.depth_topic = "/cam/infra1/image_rect_raw"}}));
  EXPECT_THAT(seq->Read(0).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("/cam/infra1/image_rect_raw at "
                                 "1700000000.123456789 s: sensor_msgs/Image: "
                                 "depth encoding \"mono8\" is not supported")));
  // The unaligned (all zero) depth, by name.
  ASSERT_OK_AND_ASSIGN(
      seq, SequenceReader::Create(
               path, {.topics = {.depth_topic = "/cam/depth/image_rect_raw"}}));
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(1));
  EXPECT_EQ(cv::countNonZero(f.depth), 0);
}

TEST_F(RecordingTest, UnindexedMcapOfCompressedImagesGivesTheFramesBack) {
  const std::vector<RgbdFrame> frames = PatternFrames(3);
  WriteRecordings(frames, {{"plain.mcap", "plain_unindexed_compressed"}});
  ExpectFrames((dir_ / "plain.mcap").string(), InMillimetres(frames), 1e-6,
               {.intrinsics = frames[0].color_intrinsics});
}

TEST_F(RecordingTest, CutMcapPlaysUpToTheCutWithAWarning) {
  // Frames of 307 KB colour + 409 KB depth: about one chunk each, so the cut
  // at 60% of the file keeps some of the frames.
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(PatternFrame(320, 320, i));
  WriteRecordings(frames, {{"cut.mcap", "cut"}});
  const std::string path = (dir_ / "cut.mcap").string();
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<SequenceReader> seq,
                       SequenceReader::Create(path));
  ASSERT_FALSE(seq->warnings().empty());
  EXPECT_THAT(seq->warnings()[0], HasSubstr("no footer at the end"));
  EXPECT_THAT(absl::StrJoin(seq->warnings(), "\n"),
              HasSubstr("cut short at byte"));
  ASSERT_GE(seq->size(), 1u);
  ASSERT_LT(seq->size(), frames.size());
  for (size_t i = 0; i < seq->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_EQ(f.timestamp_ns, frames[i].timestamp_ns);
    EXPECT_TRUE(SamePixels(ColorAsRgb(f), ColorAsRgb(frames[i])));
    EXPECT_EQ(MaxDepthDifference(f.depth, frames[i].depth), 0.0);
  }
}

TEST_F(RecordingTest, OrganizedPointCloud2WithFieldsInAnyOrder) {
  const std::vector<RgbdFrame> frames = PatternFrames(2);
  WriteRecordings(frames, {{"cloud.mcap", "cloud_fields"}});
  ASSERT_OK_AND_ASSIGN(
      std::unique_ptr<SequenceReader> seq,
      SequenceReader::Create((dir_ / "cloud.mcap").string(),
                             {.intrinsics = frames[0].color_intrinsics}));
  ASSERT_EQ(seq->size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_TRUE(SamePixels(ColorAsRgb(f), ColorAsRgb(frames[i])));
    ASSERT_EQ(f.range_kind, RangeKind::kPoints);
    ASSERT_EQ(f.points.width, 64);
    ASSERT_EQ(f.points.height, 48);
    int checked = 0;
    for (int y = 0; y < 48; ++y) {
      for (int x = 0; x < 64; ++x) {
        const float z = frames[i].depth.at<float>(y, x);
        const Eigen::Vector3f& p = f.points.at(x, y);
        if (z == 0.0f) {
          EXPECT_FALSE(IsValidPoint(p));
          continue;
        }
        const Eigen::Vector3f want =
            frames[i]
                .range_intrinsics.BackProject(Eigen::Vector2d(x, y), z)
                .cast<float>();
        ASSERT_EQ(p, want) << x << "," << y;
        ++checked;
      }
    }
    EXPECT_GT(checked, 2800);
  }
}

// An unorganized cloud alone (a merged or LiDAR cloud) plays as a PCD file of
// it reads: a coloured one seen through the given camera, where every point
// lands back on its own pixel, or through the virtual camera without one; one
// without colours as a range-only frame.
TEST_F(RecordingTest, UnorganizedPointCloud2PlaysLikeAnUnorganizedPcd) {
  const std::vector<RgbdFrame> frames = PatternFrames(2);
  WriteRecordings(frames, {{"unorganized.mcap", "cloud_unorganized"},
                           {"xyz.mcap", "cloud_xyz"}});
  int valid = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) valid += frames[0].depth.at<float>(y, x) > 0;
  ASSERT_GT(valid, 2800);
  {
    ASSERT_OK_AND_ASSIGN(
        std::unique_ptr<SequenceReader> seq,
        SequenceReader::Create((dir_ / "unorganized.mcap").string(),
                               {.intrinsics = frames[0].color_intrinsics}));
    ASSERT_EQ(seq->size(), 2u);
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(0));
    ASSERT_TRUE(f.has_color);
    ASSERT_EQ(f.color.cols, 64);
    ASSERT_EQ(f.color.rows, 48);
    const cv::Mat want = ColorAsRgb(frames[0]), got = ColorAsRgb(f);
    int same = 0, points = 0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x) {
        if (!(frames[0].depth.at<float>(y, x) > 0)) continue;
        same += got.at<cv::Vec3b>(y, x) == want.at<cv::Vec3b>(y, x);
        points += IsValidPoint(f.points.at(x, y));
      }
    EXPECT_EQ(same, valid);
    EXPECT_EQ(points, valid);
  }
  {
    ASSERT_OK_AND_ASSIGN(
        std::unique_ptr<SequenceReader> seq,
        SequenceReader::Create((dir_ / "unorganized.mcap").string(), {}));
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(1));
    ASSERT_TRUE(f.has_color);
    EXPECT_EQ(f.color.cols, 640);
    EXPECT_EQ(f.color.rows, 480);
  }
  {
    ASSERT_OK_AND_ASSIGN(
        std::unique_ptr<SequenceReader> seq,
        SequenceReader::Create((dir_ / "xyz.mcap").string(), {}));
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(0));
    EXPECT_FALSE(f.has_color);
    ASSERT_EQ(f.range_kind, RangeKind::kPoints);
    EXPECT_EQ(static_cast<int>(f.points.size()), valid);
    EXPECT_OK(Validate(f));
  }
}

TEST_F(RecordingTest, TfStaticGivesTheDepthToColourTransform) {
  const std::vector<RgbdFrame> frames = PatternFrames(2);
  WriteRecordings(frames, {{"tf.mcap", "tf_depth"}});
  ASSERT_OK_AND_ASSIGN(
      std::unique_ptr<SequenceReader> seq,
      SequenceReader::Create((dir_ / "tf.mcap").string(),
                             {.intrinsics = frames[0].color_intrinsics}));
  EXPECT_THAT(seq->warnings(), ::testing::IsEmpty());
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(0));
  // camera_link_from_depth = T(0.015, 0, 0); camera_link_from_color =
  // T(0, 0.025, 0) Rz(90 deg); color_from_depth = inverse(link_from_color) *
  // link_from_depth.
  Eigen::Isometry3d link_from_depth = Eigen::Isometry3d::Identity(),
                    link_from_color = Eigen::Isometry3d::Identity();
  link_from_depth.translation() = Eigen::Vector3d(0.015, 0, 0);
  link_from_color.translation() = Eigen::Vector3d(0, 0.025, 0);
  link_from_color.linear() =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Isometry3d want = link_from_color.inverse() * link_from_depth;
  EXPECT_TRUE(f.range_to_color.isApprox(want, 1e-12))
      << f.range_to_color.matrix();
  EXPECT_NEAR(f.range_to_color.translation().x(), -0.025, 1e-12);
  EXPECT_NEAR(f.range_to_color.translation().y(), -0.015, 1e-12);
}

TEST_F(RecordingTest, Rosbag2SqliteFileAndFolderGiveTheFramesBack) {
  const std::vector<RgbdFrame> frames = PatternFrames(3);
  WriteRecordings(frames, {{"run.db3", "db3"}, {"run_folder", "db3"}});
  ExpectFrames((dir_ / "run.db3").string(), frames, 0.0);
  ExpectFrames((dir_ / "run_folder").string(), frames, 0.0);
  ASSERT_OK_AND_ASSIGN(auto seq,
                       SequenceReader::Create((dir_ / "run_folder").string()));
  EXPECT_EQ(seq->layout(), SequenceLayout::kRosbag2Sqlite);
}

TEST_F(RecordingTest, StartAndDurationSelectAWindowOfTheRecording) {
  const std::vector<RgbdFrame> frames = PatternFrames(4);  // 0, 33, 67, 100 ms
  WriteRecordings(frames, {{"zstd.mcap", "zstd_raw"}});
  const std::string path = (dir_ / "zstd.mcap").string();
  ASSERT_OK_AND_ASSIGN(
      auto seq,
      SequenceReader::Create(path, {.start_s = 0.030, .duration_s = 0.050}));
  ASSERT_EQ(seq->size(), 2u);
  EXPECT_EQ(seq->timestamp_ns(0), frames[1].timestamp_ns);
  EXPECT_EQ(seq->timestamp_ns(1), frames[2].timestamp_ns);
  EXPECT_THAT(SequenceReader::Create(path, {.start_s = 5.0}).status(),
              StatusIs(absl::StatusCode::kOutOfRange,
                       HasSubstr("no frames in [5.000 s, the end)")));
}

TEST_F(RecordingTest, RgbdSequenceAndTumFramesStreamLikeTheirFiles) {
  DISCERN_REQUIRE_DATA(seq_dir, "rgbd-sequence");
  DISCERN_REQUIRE_DATA(tum_dir, "tum");
  ASSERT_OK_AND_ASSIGN(
      auto files,
      SequenceReader::Create(seq_dir.string(),
                             {.intrinsics = CameraIntrinsics{.width = 640,
                                                             .height = 480,
                                                             .fx = 518,
                                                             .fy = 519,
                                                             .cx = 325.5,
                                                             .cy = 253.5}}));
  std::vector<RgbdFrame> frames;
  for (size_t i = 0; i < files->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, files->Read(i));
    f.timestamp_ns += kFirstStamp;
    frames.push_back(std::move(f));
  }
  ASSERT_EQ(frames.size(), 5u);
  WriteRecordings(
      frames, {{"seq.mcap", "zstd_raw"}, {"seq_lz4.mcap", "lz4_bgr_mm_be"}});
  ExpectFrames((dir_ / "seq.mcap").string(), frames, 0.0);
  // The sequence's depth is in millimetres already: 16UC1 keeps it exactly.
  ExpectFrames((dir_ / "seq_lz4.mcap").string(), frames, 1e-6);

  // The TUM freiburg2 pair, at its calibration.
  const CameraIntrinsics fr2{.width = 640,
                             .height = 480,
                             .fx = 520.9,
                             .fy = 521.0,
                             .cx = 325.1,
                             .cy = 249.7};
  std::vector<RgbdFrame> tum;
  for (int i = 1; i <= 2; ++i) {
    ASSERT_OK_AND_ASSIGN(
        cv::Mat rgb,
        ReadColorImage((tum_dir / absl::StrCat(i, ".png")).string()));
    ASSERT_OK_AND_ASSIGN(
        cv::Mat depth,
        ReadDepthImage((tum_dir / absl::StrCat(i, "_depth.png")).string(),
                       kTumDepthUnitsPerMetre));
    RgbdFrame f = MakeRegisteredFrame(rgb, depth, fr2);
    f.timestamp_ns = kFirstStamp + i * 50000000;
    tum.push_back(std::move(f));
  }
  WriteRecordings(
      tum, {{"tum.mcap", "plain_unindexed_compressed"}, {"tum.db3", "db3"}});
  ExpectFrames((dir_ / "tum.db3").string(), tum, 0.0);
  ExpectFrames((dir_ / "tum.mcap").string(), InMillimetres(tum), 1e-6,
               {.intrinsics = fr2});
}

// ---- ROS 1 bags written by Debian's python3-rosbag ----

class Ros1BagTest : public RecordingTest {
 protected:
  void SetUp() override {
    python_ = testing::FindRosbagPython();
    if (python_.empty())
      GTEST_SKIP()
          << "python3-rosbag not found (scripts/install_deps.sh installs it)";
    RecordingTest::SetUp();
  }
  void WriteBags(
      const std::vector<RgbdFrame>& frames,
      const std::vector<std::pair<std::string, std::string>>& outputs) {
    const std::string error =
        testing::WriteRos1Bags(python_, dir_, frames, outputs);
    ASSERT_TRUE(error.empty()) << error;
  }
  std::string python_;
};

TEST_F(Ros1BagTest, Bz2BagGivesTheFramesBack) {
  const std::vector<RgbdFrame> frames = PatternFrames(3);
  WriteBags(frames, {{"run.bag", "ros1_bz2"}});
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<Recording> rec,
                       OpenRos1Bag((dir_ / "run.bag").string()));
  EXPECT_EQ(rec->format(), "ros1 bag");
  EXPECT_EQ(rec->messages().size(), 8u);  // 2 camera_info + 3 colour + 3 depth
  ExpectFrames((dir_ / "run.bag").string(), InMillimetres(frames), 1e-6);
  ASSERT_OK_AND_ASSIGN(auto seq,
                       SequenceReader::Create((dir_ / "run.bag").string()));
  EXPECT_EQ(seq->layout(), SequenceLayout::kRos1Bag);
}

TEST_F(Ros1BagTest, Lz4BagWithTfStaticGivesFramesAndTransform) {
  const std::vector<RgbdFrame> frames = PatternFrames(2);
  WriteBags(frames, {{"run.bag", "ros1_lz4"}});
  ASSERT_OK_AND_ASSIGN(auto seq,
                       SequenceReader::Create((dir_ / "run.bag").string()));
  EXPECT_THAT(seq->warnings(), ::testing::IsEmpty());
  ASSERT_EQ(seq->size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_EQ(f.timestamp_ns, frames[i].timestamp_ns);
    EXPECT_TRUE(SamePixels(ColorAsRgb(f), ColorAsRgb(frames[i])));
    EXPECT_EQ(MaxDepthDifference(f.depth, frames[i].depth), 0.0);
    ExpectSameIntrinsics(f.color_intrinsics, frames[i].color_intrinsics);
    // color_from_depth = inverse(T(0, 0.025, 0)) * T(0.015, 0, 0).
    EXPECT_TRUE(f.range_to_color.linear().isIdentity(1e-12));
    EXPECT_TRUE(f.range_to_color.translation().isApprox(
        Eigen::Vector3d(0.015, -0.025, 0), 1e-12))
        << f.range_to_color.translation().transpose();
  }
}

TEST_F(Ros1BagTest, CutBagPlaysUpToTheCutWithAWarning) {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < 5; ++i) frames.push_back(PatternFrame(320, 320, i));
  WriteBags(frames, {{"cut.bag", "ros1_cut"}});
  ASSERT_OK_AND_ASSIGN(auto seq,
                       SequenceReader::Create((dir_ / "cut.bag").string()));
  EXPECT_THAT(absl::StrJoin(seq->warnings(), "\n"),
              HasSubstr("cut short at byte"));
  ASSERT_GE(seq->size(), 1u);
  ASSERT_LT(seq->size(), frames.size());
  for (size_t i = 0; i < seq->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_TRUE(SamePixels(ColorAsRgb(f), ColorAsRgb(frames[i])));
  }
}

// ---- hand-made bytes: what the independent writers cannot produce ----

TEST(RecordingBytesTest, NotMcapAndBadChunksAreClearErrors) {
  EXPECT_THAT(
      OpenMcapBytes("PK\x03\x04 a zip file", "x.mcap").status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("x.mcap: byte 0: not an MCAP file (bad magic")));
  EXPECT_THAT(OpenMcapFile("/nonexistent/run.mcap").status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no such file")));
  // Magic, then a chunk record compressed with "bz2".
  std::string mcap("\x89MCAP0\r\n", 8);
  std::string chunk(8 * 3 + 4, '\0');
  chunk += std::string("\x03\0\0\0bz2", 7);
  chunk += std::string(8, '\0');
  mcap += '\x06';
  const uint64_t len = chunk.size();
  for (int k = 0; k < 8; ++k) mcap += static_cast<char>(len >> (8 * k));
  mcap += chunk;
  EXPECT_THAT(
      OpenMcapBytes(mcap, "bz.mcap").status(),
      StatusIs(
          absl::StatusCode::kInvalidArgument,
          HasSubstr(
              "chunk compression \"bz2\" is not supported (none, zstd, lz4)")));
}

TEST(RosMessagesTest, CdrAlignmentEndiannessAndStrings) {
  // sensor_msgs/Image, little endian: stamp, frame_id "cam" (4 with NUL),
  // height 1, width 2, encoding "16UC1" (6), is_bigendian, step 4, data.
  std::string le("\x00\x01\x00\x00", 4);
  auto u32 = [](std::string* s, uint32_t v, bool big) {
    for (int k = 0; k < 4; ++k)
      *s += static_cast<char>(big ? v >> (8 * (3 - k)) : v >> (8 * k));
  };
  auto image = [&](bool big) {
    std::string s(big ? std::string("\x00\x00\x00\x00", 4) : le);
    u32(&s, 12, big);
    u32(&s, 500, big);
    u32(&s, 4, big);
    s += std::string("cam\0", 4);
    u32(&s, 1, big);
    u32(&s, 2, big);
    u32(&s, 6, big);
    s += std::string("16UC1\0", 6);
    s += static_cast<char>(big ? 1 : 0);
    s += std::string(
        1,
        '\0');  // padding to the uint32 step (offset 34 -> 36 after the header)
    u32(&s, 4, big);
    u32(&s, 4, big);
    s += big ? std::string("\x03\xE8\x07\xD0", 4)
             : std::string("\xE8\x03\xD0\x07", 4);  // 1000, 2000 mm
    return s;
  };
  for (bool big : {false, true}) {
    SCOPED_TRACE(big ? "big endian" : "little endian");
    const std::string full = image(big);  // the decoded views point into it
    ASSERT_OK_AND_ASSIGN(RosImage m, DecodeImage(full, MessageEncoding::kCdr));
    EXPECT_EQ(m.header.stamp_ns, 12000000500);
    EXPECT_EQ(m.header.frame_id, "cam");
    EXPECT_EQ(m.encoding, "16UC1");
    EXPECT_EQ(m.step, 4u);
    ASSERT_OK_AND_ASSIGN(cv::Mat depth, DepthFromImage(m, 1000.0));
    EXPECT_FLOAT_EQ(depth.at<float>(0, 0), 1.0f);
    EXPECT_FLOAT_EQ(depth.at<float>(0, 1), 2.0f);
    // Every cut of the message is an error naming the field, never a read past
    // it.
    for (size_t n = 0; n < full.size(); ++n) {
      EXPECT_FALSE(DecodeImage(full.substr(0, n), MessageEncoding::kCdr).ok())
          << n;
    }
  }
  std::string no_nul = image(false);
  no_nul[4 + 8 + 4 + 3] = 'x';  // frame_id "camx"
  EXPECT_THAT(DecodeImage(no_nul, MessageEncoding::kCdr).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("sensor_msgs/Image: header.frame_id: string "
                                 "without its terminating NUL")));
  std::string pl = image(false);
  pl[1] = 0x03;  // PL_CDR_LE
  EXPECT_THAT(DecodeImage(pl, MessageEncoding::kCdr).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("CDR encapsulation 0x0003 is not supported")));
}

TEST(RosMessagesTest, CompressedDepthOf32FC1UsesTheInverseDepthQuantisation) {
  // compressed_depth_image_transport stores 32FC1 depth as v = A / z + B.
  const float a = 100.0f, b = 10.0f;
  cv::Mat inv(1, 3, CV_16UC1);
  inv.at<uint16_t>(0, 0) = 0;  // no reading
  inv.at<uint16_t>(0, 1) = static_cast<uint16_t>(a / 2.0f + b);
  inv.at<uint16_t>(0, 2) = static_cast<uint16_t>(a / 0.5f + b);
  ASSERT_OK_AND_ASSIGN(std::string png, EncodePng(inv));
  std::string data(12, '\0');
  std::memcpy(data.data() + 4, &a, 4);
  std::memcpy(data.data() + 8, &b, 4);
  data += png;
  RosCompressedImage m{
      .header = {}, .format = "32FC1; compressedDepth png", .data = data};
  ASSERT_OK_AND_ASSIGN(cv::Mat depth, DepthFromCompressedImage(m, 1000.0));
  EXPECT_EQ(depth.at<float>(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(depth.at<float>(0, 1), 2.0f);
  EXPECT_FLOAT_EQ(depth.at<float>(0, 2), 0.5f);
  m.format = "16UC1; compressedDepth rvl";
  EXPECT_THAT(
      DepthFromCompressedImage(m, 1000.0).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("compressedDepth codec \"rvl\" is not supported")));
}

}  // namespace
}  // namespace discern::io
