#include "core/recognition/object_model.h"

#include <cmath>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/status_matchers.h"

namespace discern::recognition {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::SizeIs;

cv::Mat Tex(int w = 240, int h = 180, uint64_t seed = 3) {
  return testing::Texture({w, h}, seed, 40);
}

TEST(BuildModel, WholeImageViewHasImageCornersAndOneDescriptorPerKeypoint) {
  ASSERT_OK_AND_ASSIGN(ObjectModel m,
                       BuildModel("tex", {TrainingImage{.image = Tex()}}));
  EXPECT_EQ(m.label, "tex");
  EXPECT_EQ(m.id, 0);
  ASSERT_THAT(m.views, SizeIs(1));
  const TrainingView& v = m.views[0];
  EXPECT_EQ(v.image_size, cv::Size(240, 180));
  ASSERT_THAT(v.outline, SizeIs(4));
  EXPECT_EQ(v.outline[0], Eigen::Vector2f(0, 0));
  EXPECT_EQ(v.outline[2], Eigen::Vector2f(239, 179));
  EXPECT_GT(v.keypoints.size(), 100u);
  EXPECT_EQ(v.descriptors.rows, static_cast<int>(v.keypoints.size()));
  EXPECT_EQ(v.descriptors.cols, 128);
  EXPECT_EQ(v.descriptors.type(), CV_32F);
  EXPECT_TRUE(v.points_3d.empty());
  EXPECT_EQ(m.KeypointCount(), static_cast<int>(v.keypoints.size()));
  EXPECT_OK(Validate(m));
}

TEST(BuildModel, BoxRestrictsKeypointsAndGivesTheOutline) {
  const PixelBox box{60, 40, 179, 139};
  ASSERT_OK_AND_ASSIGN(
      ObjectModel m,
      BuildModel("tex", {TrainingImage{.image = Tex(), .box = box}}));
  const TrainingView& v = m.views[0];
  ASSERT_THAT(v.outline, SizeIs(4));
  EXPECT_EQ(v.outline[0], Eigen::Vector2f(60, 40));
  EXPECT_EQ(v.outline[2], Eigen::Vector2f(179, 139));
  ASSERT_GT(v.keypoints.size(), 20u);
  for (const cv::KeyPoint& k : v.keypoints) {
    EXPECT_GE(k.pt.x, 59.0f);
    EXPECT_LE(k.pt.x, 180.0f);
    EXPECT_GE(k.pt.y, 39.0f);
    EXPECT_LE(k.pt.y, 140.0f);
  }
}

TEST(BuildModel, MaskGivesItsContourAsOutline) {
  cv::Mat mask = cv::Mat::zeros(180, 240, CV_8UC1);
  cv::circle(mask, {120, 90}, 70, cv::Scalar(255), cv::FILLED);
  ASSERT_OK_AND_ASSIGN(
      ObjectModel m,
      BuildModel("disc", {TrainingImage{.image = Tex(), .mask = mask}}));
  const TrainingView& v = m.views[0];
  ASSERT_GE(v.outline.size(), 8u);
  std::vector<cv::Point2f> poly;
  for (const auto& p : v.outline) poly.emplace_back(p.x(), p.y());
  EXPECT_NEAR(cv::contourArea(poly), CV_PI * 70 * 70, 0.05 * CV_PI * 70 * 70);
  for (const cv::KeyPoint& k : v.keypoints)
    EXPECT_LE(std::hypot(k.pt.x - 120, k.pt.y - 90), 71.0);
}

TEST(BuildModel, DepthGivesBackProjectedKeypoints) {
  const cv::Mat depth(180, 240, CV_32FC1, cv::Scalar(0.8f));
  const CameraIntrinsics k{.width = 240,
                           .height = 180,
                           .fx = 300,
                           .fy = 300,
                           .cx = 119.5,
                           .cy = 89.5};
  ASSERT_OK_AND_ASSIGN(
      ObjectModel m,
      BuildModel(
          "tex",
          {TrainingImage{.image = Tex(), .depth_m = depth, .intrinsics = k}}));
  const TrainingView& v = m.views[0];
  ASSERT_EQ(v.points_3d.size(), v.keypoints.size());
  for (size_t i = 0; i < v.keypoints.size(); ++i) {
    EXPECT_NEAR(v.points_3d[i].z(), 0.8f, 1e-5f);
    EXPECT_NEAR(v.points_3d[i].x(),
                (v.keypoints[i].pt.x - 119.5f) * 0.8f / 300.0f, 1e-4f);
    EXPECT_NEAR(v.points_3d[i].y(),
                (v.keypoints[i].pt.y - 89.5f) * 0.8f / 300.0f, 1e-4f);
  }
}

TEST(BuildModel, RejectsBadInputNamingTheField) {
  const cv::Mat tex = Tex();
  EXPECT_THAT(BuildModel("", {TrainingImage{.image = tex}}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label")));
  EXPECT_THAT(BuildModel("x", {}), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("images is empty")));
  EXPECT_THAT(
      BuildModel("x", {TrainingImage{
                          .image = cv::Mat(10, 10, CV_16UC1, cv::Scalar(0))}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("images[0]")));
  EXPECT_THAT(
      BuildModel("x", {TrainingImage{.image = tex,
                                     .mask = cv::Mat::ones(10, 10, CV_8UC1)}}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("images[0].mask")));
  EXPECT_THAT(
      BuildModel("x",
                 {TrainingImage{.image = tex,
                                .mask = cv::Mat::zeros(180, 240, CV_8UC1)}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("mask is empty")));
  EXPECT_THAT(
      BuildModel("x",
                 {TrainingImage{.image = tex, .box = PixelBox{0, 0, 300, 10}}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("images[0].box")));
  EXPECT_THAT(
      BuildModel("x",
                 {TrainingImage{.image = tex,
                                .depth_m = cv::Mat(180, 240, CV_32FC1, 1.0f)}}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("images[0].intrinsics")));
  EXPECT_THAT(
      BuildModel("x", {TrainingImage{.image = tex},
                       TrainingImage{.image = cv::Mat(100, 100, CV_8UC1,
                                                      cv::Scalar(128))}}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("images[1] has only 0 SIFT keypoints")));
  EXPECT_THAT(BuildModel("x", {TrainingImage{.image = tex}},
                         {.min_keypoints_per_view = 0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("min_keypoints_per_view")));
  EXPECT_THAT(BuildModel("x", {TrainingImage{.image = tex}},
                         {.sift = {.octave_layers = 0}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("sift.octave_layers")));
}

TEST(BuildModel, MaxKeypointsKeepsTheStrongest) {
  ASSERT_OK_AND_ASSIGN(ObjectModel all,
                       BuildModel("t", {TrainingImage{.image = Tex()}},
                                  {.max_keypoints_per_view = 0}));
  ASSERT_OK_AND_ASSIGN(ObjectModel few,
                       BuildModel("t", {TrainingImage{.image = Tex()}},
                                  {.max_keypoints_per_view = 50}));
  ASSERT_GT(all.views[0].keypoints.size(), 50u);
  ASSERT_EQ(few.views[0].keypoints.size(), 50u);
  std::vector<float> responses;
  for (const auto& k : all.views[0].keypoints) responses.push_back(k.response);
  std::sort(responses.rbegin(), responses.rend());
  for (const auto& k : few.views[0].keypoints)
    EXPECT_GE(k.response, responses[49]);
}

TEST(ValidateModel, RejectsInconsistentViews) {
  ASSERT_OK_AND_ASSIGN(ObjectModel m,
                       BuildModel("tex", {TrainingImage{.image = Tex()}}));
  ObjectModel bad = m;
  bad.views[0].descriptors = bad.views[0].descriptors.rowRange(0, 5).clone();
  EXPECT_THAT(Validate(bad), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("views[0].descriptors")));
  bad = m;
  bad.views[0].outline.resize(2);
  EXPECT_THAT(Validate(bad), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("views[0].outline")));
  bad = m;
  bad.views[0].points_3d.resize(3);
  EXPECT_THAT(Validate(bad), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("views[0].points_3d")));
  bad = m;
  bad.views.clear();
  EXPECT_THAT(Validate(bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("views")));
}

TEST(BuildModelFromStructure, CropsTheStructureAndTakesItsDepth) {
  cv::Mat rgb = testing::Texture({640, 480}, 5, 60);
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(1.25f));
  RgbdFrame frame = MakeRegisteredFrame(rgb, depth, KinectIntrinsics());
  frame.range_kind = RangeKind::kDepthImage;
  Structure s;
  s.box = {200, 100, 399, 299};
  s.mask = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(s.mask, {100, 100}, 90, cv::Scalar(255), cv::FILLED);
  ASSERT_OK_AND_ASSIGN(ObjectModel m,
                       BuildModelFromStructure("thing", frame, s));
  ASSERT_THAT(m.views, SizeIs(1));
  const TrainingView& v = m.views[0];
  EXPECT_EQ(v.image_size, cv::Size(200, 200));
  ASSERT_EQ(v.points_3d.size(), v.keypoints.size());
  ASSERT_GT(v.keypoints.size(), 20u);
  for (size_t i = 0; i < v.keypoints.size(); ++i) {
    // Points are in the frame camera's coordinates: pixel (x + 200, y + 100) of
    // the frame at 1.25 m.
    EXPECT_NEAR(v.points_3d[i].z(), 1.25f, 1e-3f);
    EXPECT_NEAR(v.points_3d[i].x(),
                (v.keypoints[i].pt.x + 200 - 319.5f) * 1.25f / 525.0f, 2e-3f);
  }
  Structure outside = s;
  outside.box = {500, 100, 699, 299};
  EXPECT_THAT(
      BuildModelFromStructure("thing", frame, outside),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("structure.box")));
  Structure bad_mask = s;
  bad_mask.mask = cv::Mat::zeros(10, 10, CV_8UC1);
  EXPECT_THAT(BuildModelFromStructure("thing", frame, bad_mask),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("structure.mask")));
}

}  // namespace
}  // namespace discern::recognition
