#include "core/recognition/sift_features.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/features2d.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/status_matchers.h"

namespace discern::recognition {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

TEST(SiftBaseScale, DoublesUpToThePixelBudgetAndScalesDownBeyondIt) {
  const SiftOptions doubled;
  SiftOptions undoubled;
  undoubled.double_image = false;
  // A doubled 640x480 frame (1.2 MP) is within the default budget (2 MP).
  EXPECT_DOUBLE_EQ(SiftBaseScale({640, 480}, doubled), 2.0);
  EXPECT_DOUBLE_EQ(SiftBaseScale({640, 480}, undoubled), 1.0);
  EXPECT_DOUBLE_EQ(SiftBaseScale({1448, 1448}, undoubled), 1.0);
  // Beyond it, the first octave has max_pixels.
  for (const cv::Size size : {cv::Size(1280, 960), cv::Size(2560, 1920),
                              cv::Size(4096, 4096), cv::Size(16384, 64)}) {
    for (const SiftOptions& o : {doubled, undoubled}) {
      const double s = SiftBaseScale(size, o);
      EXPECT_LE(s, o.double_image ? 2.0 : 1.0);
      EXPECT_NEAR(s * s * size.area(),
                  std::min<double>(o.max_pixels,
                                   (o.double_image ? 4.0 : 1.0) * size.area()),
                  1.0)
          << size;
    }
  }
  SiftOptions small_budget;
  small_budget.max_pixels = 1 << 16;
  EXPECT_DOUBLE_EQ(SiftBaseScale({512, 512}, small_budget), 0.5);
}

TEST(SiftOptions, MaxPixelsOutOfRangeIsNamed) {
  SiftOptions o;
  o.max_pixels = 1000;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("sift.max_pixels")));
  o.max_pixels = 1 << 24;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("sift.max_pixels")));
  const cv::Mat gray(64, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT(ExtractSift(gray, cv::Mat(), o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("sift.max_pixels")));
}

// Keypoints found on a scaled-down copy are given in the input image's pixels:
// an image four times the size of a texture, over the budget, has the
// texture's keypoints at four times their position (pixel centres mapped) and
// size, matched by descriptor.
TEST(ExtractSift, KeypointsOfAnImageOverTheBudgetAreInItsPixels) {
  cv::Mat rgb = testing::Texture({480, 360}, 11, 60);
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  constexpr double kScale = 4.0;
  cv::Mat large;
  cv::resize(gray, large, cv::Size(), kScale, kScale, cv::INTER_CUBIC);
  SiftOptions o;
  o.double_image = false;
  o.max_pixels = gray.cols * gray.rows;
  ASSERT_DOUBLE_EQ(SiftBaseScale(gray.size(), o), 1.0);
  ASSERT_NEAR(SiftBaseScale(large.size(), o), 1.0 / kScale, 0.02);
  ASSERT_OK_AND_ASSIGN(SiftFeatures small_f, ExtractSift(gray, cv::Mat(), o));
  ASSERT_OK_AND_ASSIGN(SiftFeatures large_f, ExtractSift(large, cv::Mat(), o));
  ASSERT_GE(small_f.keypoints.size(), 100u);
  ASSERT_GE(large_f.keypoints.size(), 100u);
  // Every keypoint lies inside the large image, and they span it.
  float max_x = 0, max_y = 0;
  for (const cv::KeyPoint& k : large_f.keypoints) {
    EXPECT_GE(k.pt.x, -0.5f);
    EXPECT_GE(k.pt.y, -0.5f);
    EXPECT_LT(k.pt.x, large.cols);
    EXPECT_LT(k.pt.y, large.rows);
    max_x = std::max(max_x, k.pt.x);
    max_y = std::max(max_y, k.pt.y);
  }
  EXPECT_GT(max_x, 0.9f * large.cols);
  EXPECT_GT(max_y, 0.9f * large.rows);
  // Unambiguous descriptor matches (ratio 0.6) agree in position and size.
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(large_f.descriptors, small_f.descriptors, knn, 2);
  std::vector<double> position_err, size_ratio;
  for (const auto& m : knn) {
    if (m.size() < 2 || m[0].distance >= 0.6f * m[1].distance) continue;
    const cv::KeyPoint& a = large_f.keypoints[m[0].queryIdx];
    const cv::KeyPoint& b = small_f.keypoints[m[0].trainIdx];
    const cv::Point2f expected((b.pt.x + 0.5f) * kScale - 0.5f,
                               (b.pt.y + 0.5f) * kScale - 0.5f);
    position_err.push_back(cv::norm(a.pt - expected));
    size_ratio.push_back(a.size / b.size);
  }
  ASSERT_GE(position_err.size(), 50u);
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  // Both images are searched at the texture's resolution, so the same
  // keypoints come back, up to interpolation: within a pixel of the small
  // image (kScale large pixels), at kScale times the size.
  EXPECT_LT(median(position_err), 0.25 * kScale);
  EXPECT_NEAR(median(size_ratio), kScale, 0.05 * kScale);
}

}  // namespace
}  // namespace discern::recognition
