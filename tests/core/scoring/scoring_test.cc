#include "core/scoring/scoring.h"

#include <map>

#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::scoring {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// A registered 640x480 frame: a grey wall at 1.5 m and a red square at 1.0 m
// (a depth jump) over pixels [200, 360) x [140, 300).
RgbdFrame JumpFrame() {
  cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(1.5f));
  const cv::Rect square(200, 140, 160, 160);
  rgb(square).setTo(cv::Scalar(200, 30, 30));
  depth(square).setTo(cv::Scalar(1.0f));
  return MakeRegisteredFrame(rgb, depth, KinectIntrinsics());
}

// Two hypotheses of the same size: the square itself, and a window of the
// same size straddling its right edge (half square, half wall).
std::map<std::string, double> FeaturesOf(const RegionletScore& s) {
  return {s.features.begin(), s.features.end()};
}

TEST(ScoreRegionlets, WholeSurfaceBeatsAWindowAcrossADepthJump) {
  ASSERT_OK_AND_ASSIGN(regionlets::FrameData data,
                       regionlets::PrepareFrame(JumpFrame()));
  segmentation::Segmentation seg;
  seg.num_segments = 3;
  seg.labels.assign(640 * 480, 0);
  for (int y = 140; y < 300; ++y) {
    for (int x = 200; x < 360; ++x) seg.labels[y * 640 + x] = 1;
  }
  segmentation::Segmentation straddle = seg;
  std::fill(straddle.labels.begin(), straddle.labels.end(), 0);
  for (int y = 140; y < 300; ++y) {
    for (int x = 280; x < 440; ++x) straddle.labels[y * 640 + x] = 2;
  }
  ASSERT_OK_AND_ASSIGN(
      std::vector<regionlets::Regionlet> rs,
      regionlets::BuildRegionlets(
          data, {{Modality::kImage, &seg}, {Modality::kImage, &straddle}}));
  const regionlets::Regionlet* whole = nullptr;
  const regionlets::Regionlet* across = nullptr;
  for (const auto& r : rs) {
    if (r.segmentation == 0 && r.segment == 1) whole = &r;
    if (r.segmentation == 1 && r.segment == 2) across = &r;
  }
  ASSERT_NE(whole, nullptr);
  ASSERT_NE(across, nullptr);
  ASSERT_OK_AND_ASSIGN(std::vector<RegionletScore> scores,
                       ScoreRegionlets(data, rs));
  const RegionletScore& a = scores[whole - rs.data()];
  const RegionletScore& b = scores[across - rs.data()];
  EXPECT_GT(a.log_score, b.log_score);
  std::map<std::string, double> fa = FeaturesOf(a), fb = FeaturesOf(b);
  // A flat fronto-parallel surface: continuity, verticality, colour near 1.
  EXPECT_GT(fa["pair_continuity"], 0.95);
  EXPECT_GT(fa["verticality"], 0.9);
  EXPECT_GT(fa["color_histogram"], 0.95);
  EXPECT_GT(fa["projection"], 0.95);
  // Across the 0.5 m jump: the pairs that span it fail.
  EXPECT_LT(fb["pair_continuity"], fa["pair_continuity"] - 0.1);
  EXPECT_LT(fb["alignment"], fa["alignment"] - 0.1);
  EXPECT_LT(fb["color_histogram"], fa["color_histogram"] - 0.1);
  EXPECT_LT(fb["self_continuity"], 0.1);
  // Centroid and 3D box of the square at 1 m.
  EXPECT_NEAR(a.centroid.z(), 1.0f, 0.01f);
  EXPECT_NEAR(a.box3d.extent(0), 160.0f / 525.0f, 0.02f);
}

TEST(ScoreRegionlets, RejectsBadOptionsAndForeignRegionlets) {
  ASSERT_OK_AND_ASSIGN(regionlets::FrameData data,
                       regionlets::PrepareFrame(JumpFrame()));
  EXPECT_THAT(
      ScoreRegionlets(data, {}, {.w_appearance = -1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("w_appearance")));
  EXPECT_THAT(
      ScoreRegionlets(data, {}, {.noise = {.noise_at_1m_m = 0.0}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("noise_at_1m_m")));
  regionlets::Regionlet bad;
  bad.pixels = {640 * 480 + 5};
  EXPECT_THAT(ScoreRegionlets(data, {bad}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("outside the image")));
  // Regionlets are checked by the scoring workers; the error still names the
  // lowest bad index, for any thread count.
  regionlets::Regionlet bad_point;
  bad_point.points = {-1};
  for (int threads : {1, 2}) {
    EXPECT_THAT(ScoreRegionlets(data, {regionlets::Regionlet{}, bad_point, bad},
                                {.num_threads = threads}),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr("regionlets[1]: point -1")));
  }
  // Frame data whose per-point tables disagree in size (the point check reads
  // pixel_of_point for every cloud index) is refused before any regionlet.
  regionlets::FrameData short_table = data;
  ASSERT_GT(short_table.pixel_of_point.size(), 1u);
  short_table.pixel_of_point.pop_back();
  EXPECT_THAT(ScoreRegionlets(short_table, {regionlets::Regionlet{}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("data: frame data is inconsistent")));
}

}  // namespace
}  // namespace discern::scoring
