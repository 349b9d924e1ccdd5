#include "core/geometry/zbuffer.h"

#include "gtest/gtest.h"

namespace discern::geometry {
namespace {

TEST(ZBufferTest, NearerPointsPaintOverFartherOnes) {
  const PointCloud cloud = PointCloud::Unorganized({{0.f, 0.f, 2.0f}, {0.f, 0.f, 1.0f}, {0.f, 0.f, 3.0f}});
  const std::vector<Eigen::Vector2f> pixels = {{10.f, 10.f}, {12.f, 10.f}, {11.f, 10.f}};
  const std::vector<float> radii = {3.0f, 1.0f, 5.0f};
  const cv::Mat owner = PaintPointIndices(pixels, cloud, radii, {32, 24});
  EXPECT_EQ(owner.at<int>(10, 12), 1);  // nearest
  EXPECT_EQ(owner.at<int>(10, 13), 1);  // inside point 1's disc of radius 1
  EXPECT_EQ(owner.at<int>(10, 14), 2);  // beyond point 1 and point 0 (10 + 3 = 13), in point 2's disc
  EXPECT_EQ(owner.at<int>(10, 8), 0);
  EXPECT_EQ(owner.at<int>(10, 17), -1);  // outside every disc
  EXPECT_EQ(owner.at<int>(13, 10), 0);   // point 0's disc reaches 3 px down
  // Painting order does not matter: reversing the points gives the same owners (mapped).
  const PointCloud reversed = PointCloud::Unorganized({cloud.points[2], cloud.points[1], cloud.points[0]});
  const cv::Mat owner2 = PaintPointIndices({pixels[2], pixels[1], pixels[0]}, reversed,
                                           {radii[2], radii[1], radii[0]}, {32, 24});
  for (int y = 0; y < 24; ++y) {
    for (int x = 0; x < 32; ++x) {
      const int a = owner.at<int>(y, x), b = owner2.at<int>(y, x);
      EXPECT_EQ(a, b < 0 ? -1 : 2 - b) << x << "," << y;
    }
  }
}

TEST(ZBufferTest, RadiiFollowLocalDensity) {
  // An organized 20x20 grid whose right half is spaced three times wider in the image, in both directions.
  PointCloud cloud = PointCloud::Organized(20, 20);
  std::vector<Eigen::Vector2f> pixels(cloud.size());
  for (int y = 0; y < 20; ++y) {
    for (int x = 0; x < 20; ++x) {
      cloud.at(x, y) = {0.f, 0.f, 1.0f};
      const float px = x < 10 ? 2.0f * x : 20.0f + 6.0f * (x - 10);
      pixels[y * 20 + x] = {px, (x < 10 ? 2.0f : 6.0f) * y};
    }
  }
  const std::vector<float> radii = EstimatePaintRadii(cloud, pixels, {.spacing_factor = 0.75f});
  EXPECT_NEAR(radii[5 * 20 + 3], 1.5f, 1e-5);   // spacing 2 px
  EXPECT_NEAR(radii[5 * 20 + 15], 4.5f, 1e-5);  // spacing 6 px
  // The unorganized estimate sees the same density.
  PointCloud flat = cloud;
  flat.width = static_cast<int>(flat.size());
  flat.height = 1;
  const std::vector<float> flat_radii = EstimatePaintRadii(flat, pixels, {.spacing_factor = 0.75f});
  EXPECT_NEAR(flat_radii[5 * 20 + 3], 1.5f, 1e-5);
  EXPECT_NEAR(flat_radii[5 * 20 + 15], 4.5f, 1e-5);
}

}  // namespace
}  // namespace discern::geometry
