#include "core/geometry/range_projection.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::geometry {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// A depth image of a slanted plane z = 1.2 + 0.3 x seen by `k`.
cv::Mat SlantedPlaneDepth(const CameraIntrinsics& k) {
  cv::Mat depth(k.height, k.width, CV_32FC1);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const double rx = (u - k.cx) / k.fx;
      depth.at<float>(v, u) = static_cast<float>(1.2 / (1.0 - 0.3 * rx));
    }
  }
  return depth;
}

// Back-projecting range pixels and projecting them again lands on the same pixel, and through range_to_color
// on the pixel the colour camera sees, in each of the papers' set-ups.
TEST(RangeProjectionTest, RoundTripInAllThreeSetUps) {
  struct SetUp {
    const char* name;
    CameraIntrinsics colour, range;
    Eigen::Isometry3d range_to_color;
  };
  const Eigen::Isometry3d tof_pose =
      Eigen::Translation3d(0.055, -0.01, 0.002) * Eigen::AngleAxisd(0.015, Eigen::Vector3d(0.2, 1, 0).normalized());
  const SetUp setups[] = {
      {"kinect", KinectIntrinsics(), KinectIntrinsics(), Eigen::Isometry3d::Identity()},
      {"third", KinectIntrinsics(), KinectIntrinsics().Scaled(1.0 / 3.0), Eigen::Isometry3d::Identity()},
      {"tof", Gc1350Intrinsics(), Sr3000Intrinsics(), tof_pose},
  };
  for (const SetUp& s : setups) {
    SCOPED_TRACE(s.name);
    RgbdFrame frame;
    frame.color_intrinsics = s.colour;
    frame.color = cv::Mat(s.colour.height, s.colour.width, CV_8UC3, cv::Scalar::all(0));
    frame.range_kind = RangeKind::kDepthImage;
    frame.range_intrinsics = s.range;
    frame.depth = SlantedPlaneDepth(s.range);
    frame.range_to_color = s.range_to_color;
    ASSERT_OK(Validate(frame));

    ASSERT_OK_AND_ASSIGN(PointCloud sensor, RangeInSensorFrame(frame));
    ASSERT_TRUE(sensor.IsOrganized());
    const std::vector<Eigen::Vector2f> back = ProjectPoints(sensor, s.range);
    for (int v = 0; v < s.range.height; v += 7) {
      for (int u = 0; u < s.range.width; u += 5) {
        const Eigen::Vector2f& uv = back[v * s.range.width + u];
        EXPECT_NEAR(uv.x(), u, 2e-3);
        EXPECT_NEAR(uv.y(), v, 2e-3);
      }
    }

    ASSERT_OK_AND_ASSIGN(PointCloud colour_frame, RangeInColorFrame(frame));
    const std::vector<Eigen::Vector2f> uv = ProjectPoints(colour_frame, s.colour);
    for (size_t i = 0; i < sensor.size(); i += 97) {
      const Eigen::Vector3d expected = s.range_to_color * sensor.points[i].cast<double>();
      const Eigen::Vector2d expected_uv = s.colour.Project(expected);
      EXPECT_NEAR(uv[i].x(), expected_uv.x(), 1e-2);
      EXPECT_NEAR(uv[i].y(), expected_uv.y(), 1e-2);
      // And back along the colour camera's ray at that depth.
      const Eigen::Vector3d again = s.colour.BackProject(uv[i].cast<double>(), colour_frame.points[i].z());
      EXPECT_NEAR((again - colour_frame.points[i].cast<double>()).norm(), 0.0, 1e-4);
    }
  }
}

TEST(RangeProjectionTest, MissingDepthStaysInvalid) {
  const CameraIntrinsics k = KinectIntrinsics();
  cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(1.0f));
  depth.at<float>(10, 20) = 0.0f;
  depth.at<float>(11, 20) = std::numeric_limits<float>::quiet_NaN();
  ASSERT_OK_AND_ASSIGN(PointCloud cloud, BackProjectDepth(depth, k));
  EXPECT_FALSE(IsValidPoint(cloud.at(20, 10)));
  EXPECT_FALSE(IsValidPoint(cloud.at(20, 11)));
  EXPECT_EQ(cloud.CountValid(), static_cast<size_t>(k.width * k.height - 2));
  const std::vector<Eigen::Vector2f> uv = ProjectPoints(cloud, k);
  EXPECT_TRUE(std::isnan(uv[10 * k.width + 20].x()));
}

TEST(RangeProjectionTest, ErrorsNameTheProblem) {
  EXPECT_THAT(BackProjectDepth(cv::Mat(480, 640, CV_16UC1), KinectIntrinsics()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("CV_32FC1")));
  EXPECT_THAT(BackProjectDepth(cv::Mat(240, 320, CV_32FC1), KinectIntrinsics()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("320x240")));
  RgbdFrame colour_only;
  EXPECT_THAT(RangeInColorFrame(colour_only),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no range data")));
}

}  // namespace
}  // namespace discern::geometry
