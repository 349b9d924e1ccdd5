#include "core/common/camera_intrinsics.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// Projection and back-projection are inverse for every sensor the papers use, with and without distortion.
TEST(CameraIntrinsicsTest, ProjectBackProjectRoundTrip) {
  CameraIntrinsics distorted = Gc1350Intrinsics();
  distorted.distortion = {-0.21, 0.09, 0.001, -0.0005, 0.0};
  for (const CameraIntrinsics& k : {KinectIntrinsics(), Sr3000Intrinsics(), Gc1350Intrinsics(), distorted}) {
    for (double u : {0.0, 13.5, 0.5 * k.width, k.width - 1.0}) {
      for (double v : {0.0, 0.3 * k.height, k.height - 1.0}) {
        for (double z : {0.4, 1.7, 6.0}) {
          const Eigen::Vector3d p = k.BackProject({u, v}, z);
          EXPECT_NEAR(p.z(), z, 1e-12);
          const Eigen::Vector2d uv = k.Project(p);
          EXPECT_NEAR(uv.x(), u, 1e-6) << k.width << "x" << k.height;
          EXPECT_NEAR(uv.y(), v, 1e-6);
        }
      }
    }
  }
}

TEST(CameraIntrinsicsTest, KinectProjectsOpticalAxisToPrincipalPoint) {
  const Eigen::Vector2d uv = KinectIntrinsics().Project({0.1, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(uv.x(), 319.5 + 52.5);
  EXPECT_DOUBLE_EQ(uv.y(), 239.5);
}

// A third of the Kinect resolution keeps the field of view: the image corners map to the same rays.
TEST(CameraIntrinsicsTest, ScaledKeepsFieldOfView) {
  const CameraIntrinsics k = KinectIntrinsics();
  const CameraIntrinsics s = k.Scaled(1.0 / 3.0);
  EXPECT_EQ(s.width, 213);
  EXPECT_EQ(s.height, 160);
  const Eigen::Vector3d ray_full = k.BackProject({-0.5, -0.5}, 1.0);
  const Eigen::Vector3d ray_small = s.BackProject({-0.5, -0.5}, 1.0);
  EXPECT_NEAR(ray_full.x(), ray_small.x(), 2e-3);
  EXPECT_NEAR(ray_full.y(), ray_small.y(), 1e-9);
}

TEST(CameraIntrinsicsTest, ToFAndColourFieldsOfViewMatchThePaper) {
  const CameraIntrinsics tof = Sr3000Intrinsics();
  EXPECT_NEAR(2.0 * std::atan(0.5 * tof.width / tof.fx) * 180.0 / M_PI, 47.5, 1e-9);
  EXPECT_NEAR(2.0 * std::atan(0.5 * tof.height / tof.fy) * 180.0 / M_PI, 39.6, 1e-9);
  const CameraIntrinsics colour = Gc1350Intrinsics();
  EXPECT_NEAR(2.0 * std::atan(0.5 * colour.width / colour.fx) * 180.0 / M_PI, 28.0, 1e-9);
}

TEST(CameraIntrinsicsTest, ValidateNamesTheBadField) {
  EXPECT_THAT(Validate(KinectIntrinsics()), IsOk());
  CameraIntrinsics k = KinectIntrinsics();
  k.fx = 0.0;
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("focal")));
  k = KinectIntrinsics();
  k.fy = -525.0;
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("focal")));
  k = KinectIntrinsics();
  k.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("focal")));
  k = KinectIntrinsics();
  k.width = 0;
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("size")));
  k = KinectIntrinsics();
  k.height = 100000;
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("size")));
  k = KinectIntrinsics();
  k.cy = std::numeric_limits<double>::infinity();
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("principal")));
  k = KinectIntrinsics();
  k.distortion[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(Validate(k), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("distortion")));
}

}  // namespace
}  // namespace discern
