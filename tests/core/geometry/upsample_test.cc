#include "core/geometry/upsample.h"

#include "core/geometry/range_projection.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::geometry {
namespace {

// The second paper's set-up: a 176x144 ToF camera beside a 1360x1024 colour camera. A wall at 2 m with a box
// in front of it at 1.2 m is up-sampled into the colour camera; each colour pixel gets a point on the right
// surface, on the colour camera's own ray, and the box's edge stays sharp.
TEST(UpsampleTest, TimeOfFlightIntoHighResolutionColour) {
  RgbdFrame frame;
  frame.color_intrinsics = Gc1350Intrinsics();
  frame.color = cv::Mat(1024, 1360, CV_8UC3, cv::Scalar::all(90));
  frame.range_kind = RangeKind::kDepthImage;
  frame.range_intrinsics = Sr3000Intrinsics();
  frame.range_to_color = Eigen::Translation3d(-0.06, 0.0, 0.0) * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY());
  const CameraIntrinsics& r = frame.range_intrinsics;
  frame.depth = cv::Mat(r.height, r.width, CV_32FC1, cv::Scalar(2.0f));
  // The box covers range pixels 70..105 x 50..90.
  frame.depth(cv::Rect(70, 50, 36, 41)).setTo(1.2f);

  ASSERT_OK_AND_ASSIGN(PointCloud dense, UpsampleRangeToColor(frame));
  ASSERT_EQ(dense.width, 1360);
  ASSERT_EQ(dense.height, 1024);
  size_t valid = 0, on_wall = 0, on_box = 0;
  const Eigen::Isometry3d color_to_range = frame.range_to_color.inverse();
  for (int v = 0; v < dense.height; ++v) {
    for (int u = 0; u < dense.width; ++u) {
      const Eigen::Vector3f& p = dense.at(u, v);
      if (!IsValidPoint(p)) continue;
      ++valid;
      // On the colour camera's ray through (u, v).
      const Eigen::Vector2d uv = frame.color_intrinsics.Project(p.cast<double>());
      ASSERT_NEAR(uv.x(), u, 0.05);
      ASSERT_NEAR(uv.y(), v, 0.05);
      // On one of the two surfaces (z in the ToF frame is 2.0 or 1.2, within float error).
      const double z_range = (color_to_range * p.cast<double>()).z();
      if (std::abs(z_range - 2.0) < 1e-3) ++on_wall;
      else if (std::abs(z_range - 1.2) < 1e-3) ++on_box;
      else ADD_FAILURE() << "point at (" << u << ", " << v << ") has range z " << z_range;
    }
  }
  // The colour camera's field of view (28 degrees) lies inside the ToF's (47.5), so nearly every pixel is
  // covered, except where the box hides the wall from the ToF (a shadow) or the box edge triangles.
  EXPECT_GT(valid, 0.9 * 1360 * 1024);
  EXPECT_GT(on_box, 100000u);
  EXPECT_GT(on_wall, 500000u);
}

TEST(UpsampleTest, RegisteredFrameIsReproducedPixelForPixel) {
  const CameraIntrinsics k = KinectIntrinsics();
  cv::Mat depth(k.height, k.width, CV_32FC1, cv::Scalar(1.5f));
  RgbdFrame frame = MakeRegisteredFrame(cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar::all(0)), depth, k);
  ASSERT_OK_AND_ASSIGN(PointCloud dense, UpsampleRangeToColor(frame));
  const cv::Mat z = DepthImageOf(dense);
  EXPECT_NEAR(z.at<float>(240, 320), 1.5f, 1e-5);
  EXPECT_NEAR(z.at<float>(0, 0), 1.5f, 1e-5);
  EXPECT_NEAR(z.at<float>(479, 639), 1.5f, 1e-5);
}

TEST(UpsampleTest, UnorganizedPointsAreRefused) {
  RgbdFrame frame;
  frame.color_intrinsics = KinectIntrinsics();
  frame.color = cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0));
  frame.range_kind = RangeKind::kPoints;
  frame.points = PointCloud::Unorganized({{0.f, 0.f, 1.f}});
  EXPECT_THAT(UpsampleRangeToColor(frame),
              ::discern::testing::StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("organized")));
}

}  // namespace
}  // namespace discern::geometry
