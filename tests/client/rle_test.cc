// COCO uncompressed RLE: counts hand-computed the way pycocotools' rleEncode
// computes them (column-major, alternating runs starting with zeros, the last
// run always written).

#include "client/rle.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/testing/status_matchers.h"

namespace discern::client {
namespace {

using ::discern::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

cv::Mat MaskOf(std::initializer_list<std::initializer_list<int>> rows) {
  cv::Mat m(static_cast<int>(rows.size()),
            static_cast<int>(rows.begin()->size()), CV_8UC1);
  int y = 0;
  for (const auto& row : rows) {
    int x = 0;
    for (int v : row) m.at<uint8_t>(y, x++) = static_cast<uint8_t>(v ? 255 : 0);
    ++y;
  }
  return m;
}

TEST(EncodeRle, MatchesPycocotoolsColumnMajorCounts) {
  // Fortran order: column 0 = 0 0, column 1 = 1 0, column 2 = 1 1 -> 0 0 1 0
  // 1 1.
  ASSERT_OK_AND_ASSIGN(CocoRle rle, EncodeRle(MaskOf({{0, 1, 1}, {0, 0, 1}})));
  EXPECT_EQ(rle.height, 2);
  EXPECT_EQ(rle.width, 3);
  EXPECT_THAT(rle.counts, ElementsAre(2, 1, 1, 2));
}

TEST(EncodeRle, StartsWithAZeroRunWhenTheFirstPixelIsSet) {
  // 1 1 | 0 1
  ASSERT_OK_AND_ASSIGN(CocoRle rle, EncodeRle(MaskOf({{1, 0}, {1, 1}})));
  EXPECT_THAT(rle.counts, ElementsAre(0, 2, 1, 1));
}

TEST(EncodeRle, LowerTriangleOfThreeByThree) {
  // Columns 0 0 1 | 0 1 1 | 1 1 1 -> runs 2 zeros, 1 one, 1 zero, 5 ones.
  ASSERT_OK_AND_ASSIGN(CocoRle rle,
                       EncodeRle(MaskOf({{0, 0, 1}, {0, 1, 1}, {1, 1, 1}})));
  EXPECT_THAT(rle.counts, ElementsAre(2, 1, 1, 5));
}

TEST(EncodeRle, EmptyAndFullMasks) {
  ASSERT_OK_AND_ASSIGN(CocoRle empty,
                       EncodeRle(cv::Mat(3, 4, CV_8UC1, cv::Scalar(0))));
  EXPECT_THAT(empty.counts, ElementsAre(12));
  ASSERT_OK_AND_ASSIGN(CocoRle full,
                       EncodeRle(cv::Mat(3, 4, CV_8UC1, cv::Scalar(1))));
  EXPECT_THAT(full.counts, ElementsAre(0, 12));
  EXPECT_EQ(RleArea(full), 12);
  EXPECT_EQ(RleArea(empty), 0);
  EXPECT_TRUE(RleBoundingBox(empty).empty());
}

TEST(EncodeRle, RejectsNonByteMasks) {
  EXPECT_THAT(
      EncodeRle(cv::Mat(2, 2, CV_32SC1, cv::Scalar(1))).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("CV_8UC1")));
}

TEST(EncodeBoxMaskRle, EqualsTheEncodingOfThePastedMask) {
  // A 2x3 box mask at x 1..3, y 2..3 of a 5x6 image.
  const cv::Mat box_mask = MaskOf({{1, 0, 1}, {1, 1, 0}});
  const PixelBox box{1, 2, 3, 3};
  cv::Mat full(6, 5, CV_8UC1, cv::Scalar(0));
  box_mask.copyTo(full(cv::Rect(1, 2, 3, 2)));
  ASSERT_OK_AND_ASSIGN(CocoRle from_box, EncodeBoxMaskRle(box_mask, box, 5, 6));
  ASSERT_OK_AND_ASSIGN(CocoRle from_full, EncodeRle(full));
  EXPECT_EQ(from_box, from_full);
  // Column 0: 6 zeros; column 1: 2 zeros, 2 ones (y = 2, 3), 2 zeros; column 2:
  // 3 zeros, 1 one, 2 zeros; column 3: 2 zeros, 1, 3 zeros; column 4: 6 zeros.
  EXPECT_THAT(from_box.counts, ElementsAre(8, 2, 5, 1, 4, 1, 9));
  EXPECT_EQ(RleBoundingBox(from_box).x_min, 1);
  EXPECT_EQ(RleBoundingBox(from_box).y_min, 2);
  EXPECT_EQ(RleBoundingBox(from_box).x_max, 3);
  EXPECT_EQ(RleBoundingBox(from_box).y_max, 3);
}

TEST(EncodeBoxMaskRle, ClipsABoxLeavingTheImage) {
  const cv::Mat box_mask(4, 4, CV_8UC1, cv::Scalar(255));
  ASSERT_OK_AND_ASSIGN(CocoRle rle,
                       EncodeBoxMaskRle(box_mask, {-2, -2, 1, 1}, 3, 3));
  // Pixels (0..1, 0..1) are inside: columns 1 1 0 | 1 1 0 | 0 0 0.
  EXPECT_THAT(rle.counts, ElementsAre(0, 2, 1, 2, 4));
}

TEST(EncodeBoxMaskRle, RejectsAMaskOfAnotherSizeThanItsBox) {
  EXPECT_THAT(
      EncodeBoxMaskRle(cv::Mat(2, 2, CV_8UC1), {0, 0, 2, 2}, 10, 10).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("box_mask")));
}

TEST(DecodeRle, RoundTripsEveryMaskOfAGrid) {
  // Every 3x3 mask (512 of them) survives encode -> decode, and its box and
  // area are right.
  for (int bits = 0; bits < 512; ++bits) {
    cv::Mat m(3, 3, CV_8UC1);
    for (int i = 0; i < 9; ++i)
      m.at<uint8_t>(i / 3, i % 3) = (bits >> i) & 1 ? 255 : 0;
    ASSERT_OK_AND_ASSIGN(CocoRle rle, EncodeRle(m));
    ASSERT_OK_AND_ASSIGN(cv::Mat back, DecodeRle(rle));
    ASSERT_EQ(cv::countNonZero(back != m), 0) << "bits " << bits;
    EXPECT_EQ(RleArea(rle), cv::countNonZero(m));
    std::vector<cv::Point> points;
    cv::findNonZero(m, points);
    const PixelBox box = RleBoundingBox(rle);
    if (points.empty()) {
      EXPECT_TRUE(box.empty());
    } else {
      const cv::Rect r = cv::boundingRect(points);
      EXPECT_EQ(box.x_min, r.x) << bits;
      EXPECT_EQ(box.y_min, r.y) << bits;
      EXPECT_EQ(box.x_max, r.x + r.width - 1) << bits;
      EXPECT_EQ(box.y_max, r.y + r.height - 1) << bits;
    }
  }
}

TEST(DecodeRle, RejectsCountsThatDoNotSumToTheImage) {
  EXPECT_THAT(
      DecodeRle({.height = 2, .width = 2, .counts = {1, 2}}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sum to 3")));
}

TEST(DecodeRle, RejectsAZeroRunAfterTheFirst) {
  EXPECT_THAT(
      DecodeRle({.height = 2, .width = 2, .counts = {1, 0, 3}}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("counts[1]")));
}

TEST(RleJson, HasSizeHeightWidthAndCounts) {
  const CocoRle rle{.height = 2, .width = 3, .counts = {2, 1, 1, 2}};
  const nlohmann::json j = RleToJson(rle);
  EXPECT_EQ(j.dump(), R"({"counts":[2,1,1,2],"size":[2,3]})");
  ASSERT_OK_AND_ASSIGN(CocoRle back, RleFromJson(j));
  EXPECT_EQ(back, rle);
}

TEST(RleJson, RefusesCompressedStringCountsByName) {
  EXPECT_THAT(
      RleFromJson(nlohmann::json::parse(R"({"size":[2,3],"counts":"52203"})"))
          .status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("compressed")));
}

TEST(RleJson, RefusesMalformedObjects) {
  EXPECT_THAT(
      RleFromJson(nlohmann::json::parse("[1,2]")).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("object")));
  EXPECT_THAT(
      RleFromJson(nlohmann::json::parse(R"({"size":[2],"counts":[4]})"))
          .status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rle.size")));
  EXPECT_THAT(
      RleFromJson(nlohmann::json::parse(R"({"size":[2,2],"counts":[-1,5]})"))
          .status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("counts[0]")));
  EXPECT_THAT(
      RleFromJson(nlohmann::json::parse(R"({"size":[2,2]})")).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("missing")));
}

}  // namespace
}  // namespace discern::client
