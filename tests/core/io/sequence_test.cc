// Tests for core/io/sequence.h on the shared recordings (PCL grabber in PCD and
// TIFF form, rgbd-sequence, TUM frames arranged into a TUM folder) and a
// write/read round trip of the TUM layout.

#include "core/io/sequence.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/io/image_io.h"
#include "core/io/intrinsics_io.h"
#include "core/io/pcd_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"
#include "tests/testing/unorganized_scene.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class SequenceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           absl::StrCat(
               "discern_io_seq_",
               ::testing::UnitTest::GetInstance()->current_test_info()->name(),
               "_", getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const std::string& name, const std::string& text) {
    fs::create_directories((dir_ / name).parent_path());
    std::ofstream(dir_ / name) << text;
  }
  fs::path dir_;
};

TEST_F(SequenceTest, PclGrabberPcdAndTiffAgreeOnDepth) {
  DISCERN_REQUIRE_DATA(dir, "pcl/grabber_sequences");
  ASSERT_OK_AND_ASSIGN(auto pcd, SequenceReader::Create(dir.string()));
  EXPECT_EQ(pcd->layout(), SequenceLayout::kPclGrabberPcd);
  ASSERT_OK_AND_ASSIGN(
      auto tiff,
      SequenceReader::Create(dir.string(),
                             {.layout = SequenceLayout::kPclGrabberTiff}));
  ASSERT_EQ(pcd->size(), 3u);
  ASSERT_EQ(tiff->size(), 3u);
  // 2012-12-14 14:22:55.814212 UTC, and frames about a quarter second apart.
  EXPECT_EQ(pcd->timestamp_ns(0), 1355494975814212000);
  EXPECT_EQ(tiff->timestamp_ns(0), pcd->timestamp_ns(0));
  EXPECT_NEAR((pcd->timestamp_ns(2) - pcd->timestamp_ns(0)) * 1e-9, 0.518,
              0.001);
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame a, pcd->Read(i));
    ASSERT_OK_AND_ASSIGN(RgbdFrame b, tiff->Read(i));
    EXPECT_EQ(a.frame_id, b.frame_id);
    ASSERT_EQ(a.range_kind, RangeKind::kPoints);
    ASSERT_EQ(b.range_kind, RangeKind::kDepthImage);
    EXPECT_DOUBLE_EQ(a.range_intrinsics.fx, 525.0);
    EXPECT_DOUBLE_EQ(b.range_intrinsics.cx, 320.0);
    ASSERT_EQ(b.depth.size(), cv::Size(a.points.width, a.points.height));
    int both = 0, close = 0;
    double worst = 0.0, sum_z = 0.0;
    for (int y = 0; y < b.depth.rows; ++y) {
      for (int x = 0; x < b.depth.cols; ++x) {
        const Eigen::Vector3f& p = a.points.at(x, y);
        const float z = b.depth.at<float>(y, x);
        if (!IsValidPoint(p) || z <= 0.0f) continue;
        ++both;
        sum_z += z;
        const double d = std::abs(p.z() - z);
        worst = std::max(worst, d);
        close += d < 0.003;
      }
    }
    std::cout << "frame " << i << ": " << both
              << " pixels valid in both, max |z_pcd - z_tiff| = "
              << worst * 1000 << " mm\n";
    EXPECT_GT(both, 200000) << i;
    EXPECT_EQ(close, both) << "frame " << i
                           << ": worst |z_pcd - z_tiff| = " << worst << " m";
    // A laptop and a box on the floor: the mean depth is a few metres.
    EXPECT_GT(sum_z / both, 0.5);
    EXPECT_LT(sum_z / both, 5.0);
    // Colour agrees where it was stored in both forms.
    EXPECT_LT(cv::norm(a.color, b.color, cv::NORM_L1) / (a.color.total() * 3.0),
              1.0)
        << i;
  }
}

TEST_F(SequenceTest, PclGrabberTiffFolderDirectly) {
  DISCERN_REQUIRE_DATA(dir, "pcl/grabber_sequences/tiff");
  ASSERT_OK_AND_ASSIGN(auto seq, SequenceReader::Create(dir.string()));
  EXPECT_EQ(seq->layout(), SequenceLayout::kPclGrabberTiff);
  EXPECT_EQ(seq->size(), 3u);
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(1));
  EXPECT_DOUBLE_EQ(f.color_intrinsics.cy, 240.0);  // the XML one folder up
}

TEST_F(SequenceTest, RgbdSequenceWithPoses) {
  DISCERN_REQUIRE_DATA(dir, "rgbd-sequence");
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 518;
  k.fy = 519;
  k.cx = 325.5;
  k.cy = 253.5;
  ASSERT_OK_AND_ASSIGN(auto seq,
                       SequenceReader::Create(dir.string(), {.intrinsics = k}));
  EXPECT_EQ(seq->layout(), SequenceLayout::kColorDepthPose);
  ASSERT_EQ(seq->size(), 5u);
  EXPECT_TRUE(seq->has_poses());
  EXPECT_EQ(seq->frame_id(0), "1");
  EXPECT_EQ(seq->frame_id(4), "5");
  EXPECT_EQ(seq->timestamp_ns(3), 100000000);  // 3 / 30 Hz
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d pose0, seq->Pose(0));
  // First line of pose.txt: -0.228993 0.00645704 0.0287837 -0.0004327 -0.113131
  // -0.0326832 0.993042.
  EXPECT_NEAR(pose0.translation().x(), -0.228993, 1e-6);
  EXPECT_NEAR(pose0.translation().z(), 0.0287837, 1e-6);
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d pose4, seq->Pose(4));
  EXPECT_GT((pose4.translation() - pose0.translation()).norm(),
            0.3);  // the camera moves
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(0));
  EXPECT_DOUBLE_EQ(f.color_intrinsics.fx, 518.0);
  const cv::Mat raw =
      cv::imread((dir / "depth" / "1.pgm").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_FLOAT_EQ(f.depth.at<float>(240, 320),
                  raw.at<uint16_t>(240, 320) / 1000.0f);
  EXPECT_THAT(seq->Read(5), StatusIs(absl::StatusCode::kOutOfRange,
                                     HasSubstr("frame 5 of a sequence of 5")));
}

// The shared TUM frames arranged as a TUM folder: colour and depth stamps
// differ by a few ms, an extra depth map has no colour partner, and the
// intrinsics file sits in the folder.
TEST_F(SequenceTest, TumFolderAssociatesByNearestTimestamp) {
  DISCERN_REQUIRE_DATA(tum, "tum");
  fs::create_directories(dir_ / "rgb");
  fs::create_directories(dir_ / "depth");
  for (const char* name : {"1.png", "2.png"})
    fs::copy_file(tum / name, dir_ / "rgb" / name);
  for (const char* name : {"1_depth.png", "2_depth.png"})
    fs::copy_file(tum / name, dir_ / "depth" / name);
  Write("rgb.txt",
        "# color images\n# timestamp filename\n1311868164.363181 "
        "rgb/1.png\n1311868164.399026 rgb/2.png\n");
  Write("depth.txt",
        "# depth maps\n1311868164.338541 depth/2_depth.png\n1311868164.373557 "
        "depth/1_depth.png\n"
        "1311868164.407784 depth/2_depth.png\n");
  CameraIntrinsics fr2;
  fr2.width = 640;
  fr2.height = 480;
  fr2.fx = 520.9;
  fr2.fy = 521.0;
  fr2.cx = 325.1;
  fr2.cy = 249.7;
  ASSERT_OK(WriteIntrinsicsJson((dir_ / "intrinsics.json").string(), fr2));
  Write(
      "groundtruth.txt",
      "# timestamp tx ty tz qx qy qz qw\n1311868164.3600 1.0 2.0 3.0 0 0 0 1\n"
      "1311868164.3700 1.5 2.0 3.0 0 0 0.7071068 0.7071068\n");

  ASSERT_OK_AND_ASSIGN(auto seq, SequenceReader::Create(dir_.string()));
  EXPECT_EQ(seq->layout(), SequenceLayout::kTum);
  ASSERT_EQ(seq->size(), 2u);
  EXPECT_EQ(seq->timestamp_ns(0), 1311868164363181000);
  EXPECT_EQ(seq->timestamp_ns(1), 1311868164399026000);
  // Poses by nearest timestamp: colour 0 (.3632) is nearest .3600; colour 1
  // (.3990) is 29 ms from .3700, outside the 20 ms window.
  EXPECT_TRUE(seq->has_poses());
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d pose0, seq->Pose(0));
  EXPECT_TRUE(pose0.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_THAT(seq->Pose(1), StatusIs(absl::StatusCode::kNotFound,
                                     HasSubstr("frame 1 has no pose")));
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, seq->Read(i));
    EXPECT_DOUBLE_EQ(f.color_intrinsics.fx, 520.9);
    const std::string depth_name = absl::StrCat(i + 1, "_depth.png");
    const cv::Mat raw =
        cv::imread((tum / depth_name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(raw.type(), CV_16UC1);
    int checked = 0;
    for (int y = 0; y < 480; y += 7) {
      for (int x = 0; x < 640; x += 7) {
        ASSERT_FLOAT_EQ(f.depth.at<float>(y, x),
                        raw.at<uint16_t>(y, x) / 5000.0f);
        checked += raw.at<uint16_t>(y, x) > 0;
      }
    }
    EXPECT_GT(checked, 1000);
    double min_z, max_z;
    cv::Mat valid = f.depth > 0;
    cv::minMaxLoc(f.depth, &min_z, &max_z, nullptr, nullptr, valid);
    EXPECT_GT(min_z, 0.4);
    EXPECT_LT(max_z, 12.0);
  }
  // A window of 5 ms leaves frame 1 (9 ms from its depth) unpaired... and 2 ms
  // pairs nothing at all.
  ASSERT_OK_AND_ASSIGN(
      auto tight,
      SequenceReader::Create(dir_.string(), {.max_time_difference_s = 0.0105}));
  EXPECT_EQ(tight->size(), 2u);
  ASSERT_OK_AND_ASSIGN(
      auto tighter,
      SequenceReader::Create(dir_.string(), {.max_time_difference_s = 0.009}));
  EXPECT_EQ(tighter->size(), 1u);
  EXPECT_EQ(tighter->frame_id(0), "2");
}

TEST_F(SequenceTest, WriteTumSequenceRoundTrips) {
  DISCERN_REQUIRE_DATA(dir, "rgbd-sequence");
  CameraIntrinsics k = KinectIntrinsics();
  ASSERT_OK_AND_ASSIGN(auto source,
                       SequenceReader::Create(dir.string(), {.intrinsics = k}));
  std::vector<RgbdFrame> frames;
  for (size_t i = 0; i < source->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, source->Read(i));
    f.timestamp_ns = 1700000000123456789 + static_cast<int64_t>(i) * 33366667;
    frames.push_back(std::move(f));
  }
  frames[2].frame_id = "not a file/name";  // falls back to the timestamp
  const fs::path out = dir_ / "tum";
  ASSERT_OK(WriteTumSequence(out.string(), frames));
  EXPECT_TRUE(fs::exists(out / "associations.txt"));
  EXPECT_FALSE(fs::exists(out / "depth_intrinsics.json"));
  ASSERT_OK_AND_ASSIGN(auto back, SequenceReader::Create(out.string()));
  EXPECT_EQ(back->layout(), SequenceLayout::kTum);
  ASSERT_EQ(back->size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, back->Read(i));
    EXPECT_EQ(f.timestamp_ns, frames[i].timestamp_ns);
    EXPECT_EQ(f.frame_id, i == 2 ? "1700000000.190190123" : frames[i].frame_id);
    EXPECT_EQ(cv::norm(f.color, frames[i].color, cv::NORM_INF), 0.0) << i;
    EXPECT_LE(cv::norm(f.depth, frames[i].depth, cv::NORM_INF),
              0.5 / 5000 + 1e-6)
        << i;
    EXPECT_DOUBLE_EQ(f.color_intrinsics.fx, k.fx);
    EXPECT_DOUBLE_EQ(f.range_intrinsics.cy, k.cy);
  }
}

TEST_F(SequenceTest, WriteTumSequenceRejectsBadFrames) {
  cv::Mat rgb(3, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::Mat depth(3, 4, CV_32FC1, cv::Scalar(1.5));
  CameraIntrinsics k = KinectIntrinsics().Scaled(4.0 / 640);
  RgbdFrame a = MakeRegisteredFrame(rgb, depth, k);
  a.timestamp_ns = 100;
  RgbdFrame b = a;
  b.frame_id = "b";
  EXPECT_THAT(WriteTumSequence(dir_.string(), {a, b}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frames[1]: timestamp_ns: must increase")));
  b.timestamp_ns = 200;
  b.range_to_color.translation() = Eigen::Vector3d(0.05, 0, 0);
  EXPECT_THAT(WriteTumSequence(dir_.string(), {a, b}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frames[1]: range_to_color")));
  RgbdFrame c = a;
  c.range_kind = RangeKind::kNone;
  c.depth = cv::Mat();
  EXPECT_THAT(WriteTumSequence(dir_.string(), {c}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frames[0]: range: has no depth")));
  EXPECT_FALSE(fs::exists(dir_ / "rgb.txt"));  // nothing written on error
}

TEST_F(SequenceTest, PcdGlobAndFolder) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  ASSERT_OK_AND_ASSIGN(auto glob,
                       SequenceReader::Create((dir / "learn1*.pcd").string()));
  EXPECT_EQ(glob->layout(), SequenceLayout::kPcdFiles);
  ASSERT_EQ(glob->size(), 11u);  // learn1, learn10..learn19
  EXPECT_EQ(glob->frame_id(0), "learn1");
  EXPECT_EQ(glob->frame_id(1), "learn10");
  EXPECT_EQ(glob->frame_id(10), "learn19");
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, glob->Read(1));
  EXPECT_EQ(f.frame_id, "learn10");
  EXPECT_EQ(f.range_kind, RangeKind::kPoints);
  EXPECT_DOUBLE_EQ(f.range_intrinsics.cx, 319.5);
  ASSERT_OK_AND_ASSIGN(auto folder, SequenceReader::Create(dir.string()));
  EXPECT_EQ(folder->size(), 45u);
  EXPECT_EQ(folder->frame_id(44), "learn44");
}

// Two frames are the same frame: intrinsics, colour pixels and points.
void ExpectSameFrame(const RgbdFrame& a, const RgbdFrame& b) {
  EXPECT_EQ(a.frame_id, b.frame_id);
  EXPECT_EQ(a.color_intrinsics.width, b.color_intrinsics.width);
  EXPECT_EQ(a.color_intrinsics.height, b.color_intrinsics.height);
  EXPECT_DOUBLE_EQ(a.color_intrinsics.fx, b.color_intrinsics.fx);
  EXPECT_DOUBLE_EQ(a.color_intrinsics.cx, b.color_intrinsics.cx);
  EXPECT_DOUBLE_EQ(a.color_intrinsics.cy, b.color_intrinsics.cy);
  ASSERT_EQ(a.range_kind, RangeKind::kPoints);
  ASSERT_EQ(b.range_kind, RangeKind::kPoints);
  ASSERT_EQ(a.points.width, b.points.width);
  ASSERT_EQ(a.points.height, b.points.height);
  ASSERT_EQ(a.color.size(), b.color.size());
  EXPECT_EQ(cv::norm(a.color, b.color, cv::NORM_INF), 0.0);
  size_t differing = 0;
  for (size_t i = 0; i < a.points.size(); ++i) {
    const bool va = IsValidPoint(a.points.points[i]);
    if (va != IsValidPoint(b.points.points[i]) ||
        (va && a.points.points[i] != b.points.points[i]))
      ++differing;
  }
  EXPECT_EQ(differing, 0u);
}

// A folder of unorganized clouds (mOSD learn scenes without their grid and
// invalid points) mixed with an organized one streams as a sequence, each
// frame what ReadPcdFrame makes of its file under the same intrinsics rule:
// without intrinsics the unorganized clouds go through the virtual camera that
// sees all their points, with an intrinsics file through that camera (here the
// Kinect's, which gives back the organized scene's valid points in place).
TEST_F(SequenceTest, UnorganizedAndMixedPcdFoldersReadAsSingleFiles) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  ASSERT_OK_AND_ASSIGN(size_t points0,
                       ::discern::testing::WriteUnorganizedCopy(
                           (learn / "learn0.pcd").string(),
                           (dir_ / "learn0_flat.pcd").string()));
  ASSERT_OK(
      ::discern::testing::WriteUnorganizedCopy(
          (learn / "learn1.pcd").string(), (dir_ / "learn1_flat.pcd").string())
          .status());
  fs::copy_file(learn / "learn2.pcd", dir_ / "learn2.pcd");
  ASSERT_GT(points0, 100000u);

  ASSERT_OK_AND_ASSIGN(auto virtual_seq, SequenceReader::Create(dir_.string()));
  EXPECT_EQ(virtual_seq->layout(), SequenceLayout::kPcdFiles);
  ASSERT_EQ(virtual_seq->size(), 3u);
  for (size_t i = 0; i < virtual_seq->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, virtual_seq->Read(i));
    ASSERT_OK_AND_ASSIGN(
        RgbdFrame single,
        ReadPcdFrame((dir_ / (virtual_seq->frame_id(i) + ".pcd")).string()));
    SCOPED_TRACE(virtual_seq->frame_id(i));
    ExpectSameFrame(f, single);
    EXPECT_EQ(f.points.width, 640);
    EXPECT_EQ(f.points.height, 480);
  }
  // The virtual camera is not the Kinect's: it frames the whole cloud.
  ASSERT_OK_AND_ASSIGN(RgbdFrame flat0, virtual_seq->Read(0));
  EXPECT_NE(flat0.color_intrinsics.fx, KinectIntrinsics().fx);

  // With the Kinect's intrinsics in the folder: the camera the scenes were
  // taken with, so learn0's points land on their own pixels.
  ASSERT_OK(WriteIntrinsicsJson((dir_ / "intrinsics.json").string(),
                                KinectIntrinsics()));
  ASSERT_OK_AND_ASSIGN(auto kinect_seq, SequenceReader::Create(dir_.string()));
  ReadPcdFrameOptions in_kinect;
  in_kinect.unorganized_in_intrinsics = true;
  for (size_t i = 0; i < kinect_seq->size(); ++i) {
    ASSERT_OK_AND_ASSIGN(RgbdFrame f, kinect_seq->Read(i));
    ASSERT_OK_AND_ASSIGN(
        RgbdFrame single,
        ReadPcdFrame((dir_ / (kinect_seq->frame_id(i) + ".pcd")).string(),
                     in_kinect));
    SCOPED_TRACE(kinect_seq->frame_id(i));
    ExpectSameFrame(f, single);
    EXPECT_DOUBLE_EQ(f.color_intrinsics.fx, KinectIntrinsics().fx);
  }
  ASSERT_OK_AND_ASSIGN(RgbdFrame grid0,
                       ReadPcdFrame((learn / "learn0.pcd").string()));
  ASSERT_OK_AND_ASSIGN(RgbdFrame kinect0, kinect_seq->Read(0));
  size_t valid = 0, same = 0;
  for (size_t i = 0; i < grid0.points.size(); ++i) {
    if (!IsValidPoint(grid0.points.points[i])) continue;
    ++valid;
    same += kinect0.points.points[i] == grid0.points.points[i];
  }
  EXPECT_EQ(valid, points0);
  EXPECT_GT(same, valid * 99 / 100) << same << " of " << valid;

  // The same camera given as options instead of a file.
  fs::remove(dir_ / "intrinsics.json");
  ASSERT_OK_AND_ASSIGN(
      auto given, SequenceReader::Create(dir_.string(),
                                         {.intrinsics = KinectIntrinsics()}));
  ASSERT_OK_AND_ASSIGN(RgbdFrame given0, given->Read(0));
  ExpectSameFrame(given0, kinect0);
}

// A PCL grabber XML states no image size: an organized cloud lends it its
// grid, an unorganized one has none, and its frame is refused by name rather
// than put on a guessed grid.
TEST_F(SequenceTest, UnorganizedCloudWithSizelessIntrinsicsIsRefusedByName) {
  DISCERN_REQUIRE_DATA(learn, "mosd/learn");
  DISCERN_REQUIRE_DATA(grabber, "pcl/grabber_sequences");
  const fs::path xml =
      grabber / "camera_intrinsics_frame_20121214T142255.814212.xml";
  fs::copy_file(xml, dir_ / xml.filename());
  ASSERT_OK(
      ::discern::testing::WriteUnorganizedCopy(
          (learn / "learn0.pcd").string(), (dir_ / "learn0_flat.pcd").string())
          .status());
  fs::copy_file(learn / "learn1.pcd", dir_ / "learn1.pcd");
  ASSERT_OK_AND_ASSIGN(auto seq, SequenceReader::Create(dir_.string()));
  ASSERT_EQ(seq->size(), 2u);
  EXPECT_THAT(seq->Read(0), StatusIs(absl::StatusCode::kInvalidArgument,
                                     AllOf(HasSubstr("learn0_flat.pcd"),
                                           HasSubstr("state no image size"))));
  ASSERT_OK_AND_ASSIGN(RgbdFrame organized, seq->Read(1));
  EXPECT_EQ(organized.color_intrinsics.width, 640);
  EXPECT_DOUBLE_EQ(organized.color_intrinsics.cx, 320.0);  // the XML's
}

TEST_F(SequenceTest, BadSequencesGivePreciseErrors) {
  EXPECT_THAT(SequenceReader::Create((dir_ / "missing").string()),
              StatusIs(absl::StatusCode::kNotFound,
                       HasSubstr("no such file or folder")));
  EXPECT_THAT(SequenceReader::Create(dir_.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("no known sequence layout")));
  EXPECT_THAT(
      SequenceReader::Create(dir_.string(), {.layout = SequenceLayout::kTum}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("needs rgb.txt and depth.txt")));
  EXPECT_THAT(
      SequenceReader::Create(dir_.string(), {.max_time_difference_s = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("max_time_difference_s")));
  Write("rgb.txt", "1.0 rgb/1.png\nbroken-line\n");
  Write("depth.txt", "1.0 depth/1.png\n");
  EXPECT_THAT(SequenceReader::Create(dir_.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("rgb.txt:2: expected 'timestamp path'")));
  Write("rgb.txt", "1.0 rgb/1.png\n");
  // Ground-truth poses: the line and the value that is wrong.
  Write("groundtruth.txt",
        "# t tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n1.1 0 0\n");
  EXPECT_THAT(SequenceReader::Create(dir_.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("groundtruth.txt:3: expected 't tx ty tz qx "
                                 "qy qz qw', got 3 values")));
  Write("groundtruth.txt", "1.0 0 0 nan 0 0 0 1\n");
  EXPECT_THAT(SequenceReader::Create(dir_.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("groundtruth.txt:1: value 3 is not a finite "
                                 "number")));
  Write("groundtruth.txt", "1.0 0 0 0 0 0 0 0\n");
  EXPECT_THAT(
      SequenceReader::Create(dir_.string()),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("groundtruth.txt:1: quaternion has zero norm")));
  fs::remove(dir_ / "groundtruth.txt");
  ASSERT_OK_AND_ASSIGN(auto seq, SequenceReader::Create(dir_.string()));
  ASSERT_EQ(seq->size(), 1u);
  EXPECT_THAT(seq->Read(0), StatusIs(absl::StatusCode::kNotFound,
                                     HasSubstr("rgb/1.png: no such file")));

  // associations.txt instead of rgb.txt + depth.txt: the bad line is named.
  const fs::path assoc = dir_ / "assoc";
  fs::create_directories(assoc);
  std::ofstream(assoc / "associations.txt")
      << "# t_rgb rgb t_depth depth\n1.0 rgb/1.png 1.01 depth/1.png\n"
         "2.0 rgb/2.png x depth/2.png\n";
  EXPECT_THAT(
      SequenceReader::Create(assoc.string(), {.layout = SequenceLayout::kTum}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("associations.txt:3: expected 't_rgb rgb_path "
                         "t_depth depth_path'")));

  // color/ + depth/ with a pose file of the wrong length.
  const fs::path cdp = dir_ / "cdp";
  fs::create_directories(cdp / "color");
  fs::create_directories(cdp / "depth");
  ASSERT_OK(WritePng((cdp / "color" / "1.png").string(),
                     cv::Mat(2, 2, CV_8UC3, cv::Scalar(9, 9, 9))));
  ASSERT_OK(WritePng((cdp / "depth" / "1.png").string(),
                     cv::Mat(2, 2, CV_16UC1, cv::Scalar(900))));
  std::ofstream(cdp / "pose.txt") << "0 0 0 0 0 0 1\n0 0 0 0 0 0 1\n";
  EXPECT_THAT(SequenceReader::Create(cdp.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("pose.txt has 2 poses for 1 frames")));
  std::ofstream(cdp / "pose.txt") << "0 0 0 0 0 1\n";
  EXPECT_THAT(
      SequenceReader::Create(cdp.string()),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("pose.txt:1: expected 'tx ty tz qx qy qz qw'")));
  std::ofstream(cdp / "pose.txt") << "0 0 0 0 0 0 1\n";
  // The default Kinect intrinsics do not fit a 2x2 image: the frame says so.
  ASSERT_OK_AND_ASSIGN(auto tiny, SequenceReader::Create(cdp.string()));
  EXPECT_THAT(tiny->Read(0), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("frame 0 (1): color")));
  CameraIntrinsics k = KinectIntrinsics().Scaled(2.0 / 640);
  ASSERT_OK_AND_ASSIGN(auto fitted,
                       SequenceReader::Create(cdp.string(), {.intrinsics = k}));
  ASSERT_OK_AND_ASSIGN(RgbdFrame f, fitted->Read(0));
  EXPECT_FLOAT_EQ(f.depth.at<float>(1, 1), 0.9f);
}

}  // namespace
}  // namespace discern::io
