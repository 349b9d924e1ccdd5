#include "core/common/rgbd_frame.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

RgbdFrame KinectFrame() {
  const CameraIntrinsics k = KinectIntrinsics();
  return MakeRegisteredFrame(cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30)),
                             cv::Mat(480, 640, CV_32FC1, cv::Scalar(1.5f)), k);
}

TEST(RgbdFrameTest, RepresentsThePapersThreeSetUps) {
  EXPECT_THAT(Validate(KinectFrame()), IsOk());

  RgbdFrame third = KinectFrame();
  third.range_intrinsics = KinectIntrinsics().Scaled(1.0 / 3.0);
  third.depth = cv::Mat(third.range_intrinsics.height, third.range_intrinsics.width, CV_32FC1, cv::Scalar(2.0f));
  EXPECT_THAT(Validate(third), IsOk());

  RgbdFrame tof;
  tof.color_intrinsics = Gc1350Intrinsics();
  tof.color = cv::Mat(1024, 1360, CV_8UC1, cv::Scalar(128));
  tof.color_format = ColorFormat::kMono8;
  tof.range_kind = RangeKind::kPoints;
  tof.range_intrinsics = Sr3000Intrinsics();
  tof.points = PointCloud::Organized(176, 144);
  tof.range_to_color = Eigen::Translation3d(0.06, 0.0, 0.0) * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY());
  EXPECT_THAT(Validate(tof), IsOk());
}

TEST(RgbdFrameTest, ValidateNamesWhatIsWrong) {
  RgbdFrame f = KinectFrame();
  f.color = cv::Mat();
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("color: image is empty")));

  f = KinectFrame();
  f.color_format = ColorFormat::kMono8;
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("MONO8")));

  f = KinectFrame();
  f.color_intrinsics.width = 320;
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("640x480")));

  f = KinectFrame();
  f.range_intrinsics.fx = -1.0;
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("range_intrinsics: focal")));

  f = KinectFrame();
  f.depth.at<float>(7, 9) = std::numeric_limits<float>::infinity();
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("(9, 7)")));

  f = KinectFrame();
  f.depth.at<float>(0, 0) = -0.5f;
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("negative")));

  f = KinectFrame();
  f.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000));
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("CV_32FC1")));

  f = KinectFrame();
  f.range_to_color.matrix()(0, 0) = 2.0;  // a scale, not a rotation
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rotation")));

  f = KinectFrame();
  f.range_to_color.matrix().topLeftCorner<3, 3>().setZero();  // singular
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("det R = 0")));

  f = KinectFrame();
  f.range_kind = RangeKind::kPoints;
  f.range_intrinsics = {};
  f.points = PointCloud::Unorganized({{0.f, 0.f, 1.f}, {std::numeric_limits<float>::infinity(), 0.f, 1.f}});
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("point 1")));

  f.points = PointCloud::Unorganized({{0.f, 0.f, 1.f}});
  f.points.width = 5;
  EXPECT_THAT(Validate(f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("does not match")));
}

TEST(RgbdFrameTest, ColourConversions) {
  RgbdFrame f = KinectFrame();
  f.color_format = ColorFormat::kBgr8;
  const cv::Mat rgb = ColorAsRgb(f);
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(ColorAsGray(f).type(), CV_8UC1);
}

}  // namespace
}  // namespace discern
