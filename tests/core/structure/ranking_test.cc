// Ranking (core/structure/ranking.h): the plain ranking is the score order;
// the diversified ranking demotes near-duplicates (mask IoU), coplanar
// touching fragments of one surface and regionlets covered by kept ones, each
// behind every kept regionlet, and says which kept regionlet demoted it.

#include "core/structure/ranking.h"

#include <algorithm>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::structure {
namespace {

using ::discern::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr int kWidth = 100, kHeight = 80;

// A regionlet covering the pixel rectangle [x0, x1] x [y0, y1] with three
// (placeholder) points.
regionlets::Regionlet Rect(int x0, int y0, int x1, int y1) {
  regionlets::Regionlet r;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) r.pixels.push_back(y * kWidth + x);
  r.points = {0, 1, 2};
  r.box = PixelBox{x0, y0, x1, y1};
  return r;
}

// `r` with its pixels regrouped into sub-regionlets: squares of `side` over its
// box, row by row, each cell's pixels ascending (as BuildRegionlets groups
// them).
regionlets::Regionlet Gridded(regionlets::Regionlet r, int side) {
  std::vector<int32_t> grouped;
  r.cell_size_px = side;
  for (int gy = 0; r.box.y_min + gy * side <= r.box.y_max; ++gy) {
    for (int gx = 0; r.box.x_min + gx * side <= r.box.x_max; ++gx) {
      regionlets::SubRegionlet s;
      s.grid_x = gx, s.grid_y = gy;
      s.cell = PixelBox{r.box.x_min + gx * side, r.box.y_min + gy * side,
                        r.box.x_min + (gx + 1) * side - 1,
                        r.box.y_min + (gy + 1) * side - 1};
      s.pixel_begin = static_cast<int>(grouped.size());
      for (int32_t p : r.pixels) {
        const int x = p % kWidth, y = p / kWidth;
        if (x >= s.cell.x_min && x <= s.cell.x_max && y >= s.cell.y_min &&
            y <= s.cell.y_max)
          grouped.push_back(p);
      }
      s.pixel_end = static_cast<int>(grouped.size());
      if (s.pixel_end > s.pixel_begin) r.subregionlets.push_back(s);
    }
  }
  r.pixels = std::move(grouped);
  return r;
}

// The pixels (x, y) of [x0, x1] x [y0, y1] with `keep(x, y)`, ascending.
template <typename F>
regionlets::Regionlet Pixels(int x0, int y0, int x1, int y1, F keep) {
  regionlets::Regionlet r;
  r.box = PixelBox{kWidth, kHeight, -1, -1};
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if (!keep(x, y)) continue;
      r.pixels.push_back(y * kWidth + x);
      r.box.x_min = std::min(r.box.x_min, x),
      r.box.x_max = std::max(r.box.x_max, x);
      r.box.y_min = std::min(r.box.y_min, y),
      r.box.y_max = std::max(r.box.y_max, y);
    }
  }
  r.points = {0, 1, 2};
  return r;
}

scoring::RegionletScore Score(double log_score, Eigen::Vector3f normal,
                              Eigen::Vector3f centroid, float rms_m) {
  scoring::RegionletScore s;
  s.log_score = log_score;
  s.plane_normal = normal.normalized();
  s.centroid = centroid;
  s.plane_rms_m = rms_m;
  return s;
}

const Eigen::Vector3f kFacing(0, 0, -1);  // plane facing the camera
const Eigen::Vector3f kAt1m(0, 0, 1);

TEST(Ranking, PlainRankingIsTheScoreOrderWithTiesByInputOrder) {
  const std::vector<regionlets::Regionlet> rs = {
      Rect(0, 0, 9, 9), Rect(0, 0, 9, 8), Rect(50, 50, 59, 59)};
  const std::vector<scoring::RegionletScore> sc = {
      Score(-2, kFacing, kAt1m, 0.1f), Score(-1, kFacing, kAt1m, 0.1f),
      Score(-2, kFacing, kAt1m, 0.1f)};
  ASSERT_OK_AND_ASSIGN(
      Ranking r, RankRegionlets(rs, sc, {kWidth, kHeight}, {.diversify = 0}));
  EXPECT_THAT(r.order, ElementsAre(1, 0, 2));
  EXPECT_THAT(r.score_position, ElementsAre(1, 0, 2));
  EXPECT_EQ(r.kept, 3);
  EXPECT_THAT(r.demoted, ElementsAre(0, 0, 0));
}

TEST(Ranking, NearDuplicateIsDemotedBehindALowerScoringDistinctRegionlet) {
  // 0 and 1 overlap by 90 of 100 pixels (IoU 0.9); 2 is elsewhere and scores
  // lowest. Not planar (rms 10 cm), so only the IoU rule applies.
  const std::vector<regionlets::Regionlet> rs = {
      Rect(0, 0, 9, 9), Rect(0, 0, 9, 8), Rect(50, 50, 59, 59)};
  const std::vector<scoring::RegionletScore> sc = {
      Score(-1, kFacing, kAt1m, 0.1f), Score(-2, kFacing, kAt1m, 0.1f),
      Score(-3, kFacing, kAt1m, 0.1f)};
  ASSERT_OK_AND_ASSIGN(Ranking r, RankRegionlets(rs, sc, {kWidth, kHeight}));
  EXPECT_THAT(r.order, ElementsAre(0, 2, 1));
  EXPECT_EQ(r.kept, 2);
  EXPECT_EQ(r.demoted[1], Ranking::kOverlap);
  EXPECT_EQ(r.demoted_by_rank[1], 0);
  EXPECT_DOUBLE_EQ(r.demoted_by_iou[1], 0.9);
  EXPECT_EQ(r.score_position[1], 1);
  // Scene segmentation: each pixel to the highest-ranked regionlet holding
  // it; the demoted duplicate lies inside 0 and owns nothing.
  EXPECT_THAT(r.owned_pixels, ElementsAre(100, 100, 0));
  EXPECT_EQ(r.owner[5 * kWidth + 5], 0);
  EXPECT_EQ(r.owner[55 * kWidth + 55], 1);
  EXPECT_EQ(r.owner[30 * kWidth + 30], -1);
  // Below the threshold (and with the coverage rule off: it lies inside 0)
  // the duplicate is kept.
  ASSERT_OK_AND_ASSIGN(
      Ranking loose,
      RankRegionlets(rs, sc, {kWidth, kHeight},
                     {.diversity_iou = 0.95, .max_covered_fraction = 1}));
  EXPECT_THAT(loose.order, ElementsAre(0, 1, 2));
}

TEST(Ranking, CoplanarTouchingFragmentIsDemotedButAPerpendicularOneIsNot) {
  // Three disjoint rectangles side by side (0 touches 1, 1 touches 2), all
  // planar (1 mm RMS). 1 is coplanar with 0 (same plane z = 1 m); 2 is
  // perpendicular to 1 and touches it only; 3 is coplanar with 0 but far from
  // every kept one.
  const std::vector<regionlets::Regionlet> rs = {
      Rect(0, 0, 19, 19), Rect(20, 0, 39, 19), Rect(40, 0, 59, 19),
      Rect(80, 60, 89, 69)};
  const std::vector<scoring::RegionletScore> sc = {
      Score(-1, kFacing, {0, 0, 1}, 0.001f),
      Score(-2, kFacing, {0.1f, 0, 1.005f}, 0.001f),
      Score(-3, {1, 0, 0}, {0.2f, 0, 1.1f}, 0.001f),
      Score(-4, kFacing, {0.4f, 0.3f, 1}, 0.001f)};
  ASSERT_OK_AND_ASSIGN(Ranking r, RankRegionlets(rs, sc, {kWidth, kHeight}));
  EXPECT_THAT(r.order, ElementsAre(0, 2, 3, 1));
  EXPECT_EQ(r.demoted[1], Ranking::kFragment);
  EXPECT_EQ(r.demoted_by_rank[1], 0);
  EXPECT_EQ(r.demoted[2], Ranking::kKept);
  EXPECT_EQ(r.demoted[3], Ranking::kKept);
  // A non-planar pair (5 cm RMS at 1 m, above half the 3 cm x 1 tolerance) is
  // not a surface fragment.
  std::vector<scoring::RegionletScore> rough = sc;
  rough[1].plane_rms_m = 0.05f;
  ASSERT_OK_AND_ASSIGN(Ranking r2, RankRegionlets(rs, rough, {kWidth, kHeight},
                                                  {.fragment_tolerance = 1.0}));
  EXPECT_EQ(r2.demoted[1], Ranking::kKept);
  // Off by option.
  ASSERT_OK_AND_ASSIGN(Ranking r3, RankRegionlets(rs, sc, {kWidth, kHeight},
                                                  {.demote_fragments = 0}));
  EXPECT_THAT(r3.order, ElementsAre(0, 1, 2, 3));
}

TEST(Ranking, RegionletCoveredByKeptOnesIsDemoted) {
  // 2 is the union of the halves 0 and 1 (IoU 0.5 with each, not above a
  // threshold of 0.5), so it is fully covered once both are kept.
  const std::vector<regionlets::Regionlet> rs = {
      Rect(0, 0, 9, 9), Rect(10, 0, 19, 9), Rect(0, 0, 19, 9)};
  const std::vector<scoring::RegionletScore> sc = {
      Score(-1, kFacing, kAt1m, 0.1f), Score(-2, {1, 0, 0}, kAt1m, 0.1f),
      Score(-3, kFacing, kAt1m, 0.1f)};
  ASSERT_OK_AND_ASSIGN(
      Ranking off,
      RankRegionlets(rs, sc, {kWidth, kHeight},
                     {.diversity_iou = 0.5, .max_covered_fraction = 1}));
  EXPECT_THAT(off.order, ElementsAre(0, 1, 2));
  EXPECT_DOUBLE_EQ(off.covered_fraction[2], 1.0);
  EXPECT_DOUBLE_EQ(off.covered_fraction[1], 0.0);
  ASSERT_OK_AND_ASSIGN(
      Ranking on,
      RankRegionlets(rs, sc, {kWidth, kHeight},
                     {.diversity_iou = 0.5, .max_covered_fraction = 0.9}));
  EXPECT_EQ(on.demoted[2], Ranking::kCovered);
  EXPECT_EQ(on.kept, 2);
}

TEST(Ranking, OverlapDemotionIsDecidedByTheExactMaskIoU) {
  // A kept 20x20 square in 5x5 sub-regionlets, and candidates of which the
  // boxes overlap it almost wholly (so the box bound does not decide): the
  // pixels of one checkerboard colour (200 of its 400 pixels) plus 40 more,
  // inside it (IoU 240 / 400 = 0.6) or beside it (200 / 440 = 0.4545).
  const auto even = [](int x, int y) { return (x + y) % 2 == 0; };
  const regionlets::Regionlet square = Gridded(Rect(0, 0, 19, 19), 5);
  const regionlets::Regionlet inside = Gridded(
      Pixels(0, 0, 19, 19, [&](int x, int y) { return even(x, y) || y < 4; }),
      5);
  const regionlets::Regionlet beside =
      Pixels(0, 0, 21, 19, [&](int x, int y) { return x >= 20 || even(x, y); });
  ASSERT_EQ(inside.pixels.size(), 240u);
  ASSERT_EQ(beside.pixels.size(), 240u);
  const scoring::RegionletScore big = Score(-1, kFacing, kAt1m, 0.1f),
                                small = Score(-2, kFacing, kAt1m, 0.1f);
  ASSERT_OK_AND_ASSIGN(
      Ranking in,
      RankRegionlets({square, inside}, {big, small}, {kWidth, kHeight}));
  EXPECT_EQ(in.demoted[1], Ranking::kOverlap);
  EXPECT_EQ(in.demoted_by_iou[1], 240.0 / 400.0);
  EXPECT_EQ(in.covered_fraction[1], 1.0);
  // Demotion needs the IoU strictly above the threshold.
  ASSERT_OK_AND_ASSIGN(
      Ranking at,
      RankRegionlets(
          {square, inside}, {big, small}, {kWidth, kHeight},
          {.diversity_iou = 240.0 / 400.0, .max_covered_fraction = 1}));
  EXPECT_EQ(at.demoted[1], Ranking::kKept);
  EXPECT_EQ(at.demoted_by_iou[1], 0.0);
  // IoU 0.4545 stays below 0.5: kept, 200 of its 240 pixels covered.
  ASSERT_OK_AND_ASSIGN(
      Ranking out, RankRegionlets({square, beside}, {big, small},
                                  {kWidth, kHeight}, {.diversity_iou = 0.5}));
  EXPECT_EQ(out.demoted[1], Ranking::kKept);
  EXPECT_EQ(out.covered_fraction[1], 200.0 / 240.0);
  EXPECT_THAT(out.owned_pixels, ElementsAre(400, 40));
  ASSERT_OK_AND_ASSIGN(
      Ranking loose,
      RankRegionlets({square, beside}, {big, small}, {kWidth, kHeight},
                     {.diversity_iou = 0.45}));
  EXPECT_EQ(loose.demoted[1], Ranking::kOverlap);
  EXPECT_EQ(loose.demoted_by_iou[1], 200.0 / 440.0);
}

TEST(Ranking, InvalidInputIsNamed) {
  const std::vector<regionlets::Regionlet> rs = {Rect(0, 0, 9, 9)};
  const std::vector<scoring::RegionletScore> sc = {
      Score(-1, kFacing, kAt1m, 0.1f)};
  EXPECT_THAT(
      RankRegionlets(rs, sc, {kWidth, kHeight}, {.diversity_iou = 0}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("diversity_iou")));
  EXPECT_THAT(
      RankRegionlets(rs, sc, {kWidth, kHeight}, {.diversify = 2}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("diversify")));
  EXPECT_THAT(
      RankRegionlets(rs, {}, {kWidth, kHeight}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("scores")));
  EXPECT_THAT(
      RankRegionlets(rs, sc, {5, 5}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("regionlets[0]")));
  EXPECT_THAT(RankRegionlets(rs, sc, {kWidth, kHeight},
                             {.noise = {.noise_depth_exponent = 4}})
                  .status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("noise_depth_exponent")));
  // The error names the lowest-index bad regionlet, also when a higher one
  // outranks it, in both rankings.
  const std::vector<regionlets::Regionlet> two_bad = {
      Rect(0, 0, 9, 9), Rect(0, 0, 9, 9), Rect(0, 0, 9, 9)};
  std::vector<regionlets::Regionlet> bad = two_bad;
  bad[1].pixels.push_back(kWidth * kHeight);
  bad[2].pixels.push_back(-1);
  const std::vector<scoring::RegionletScore> three = {
      Score(-1, kFacing, kAt1m, 0.1f), Score(-3, kFacing, kAt1m, 0.1f),
      Score(-2, kFacing, kAt1m, 0.1f)};
  for (int diversify : {0, 1}) {
    EXPECT_THAT(
        RankRegionlets(bad, three, {kWidth, kHeight}, {.diversify = diversify})
            .status(),
        StatusIs(absl::StatusCode::kInvalidArgument,
                 HasSubstr("regionlets[1]: pixel outside")));
    // No image: every pixel is outside it; a negative size is no size.
    EXPECT_THAT(RankRegionlets(two_bad, three, {0, 0}, {.diversify = diversify})
                    .status(),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr("regionlets[0]: pixel outside")));
    EXPECT_THAT(
        RankRegionlets(two_bad, three, {-3, 4}, {.diversify = diversify})
            .status(),
        StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("image_size")));
  }
}

}  // namespace
}  // namespace discern::structure
