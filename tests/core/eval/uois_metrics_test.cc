#include "core/eval/uois_metrics.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::eval {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// A ground truth of `size` that is all table (label 1).
cv::Mat Table(cv::Size size) { return cv::Mat(size, CV_32SC1, cv::Scalar(1)); }

cv::Mat NoObjects(cv::Size size) {
  return cv::Mat(size, CV_16UC1, cv::Scalar(0));
}

void ExpectRates(const UoisMetrics& m, double op, double orec, double of,
                 double bp, double br, double bf) {
  EXPECT_DOUBLE_EQ(m.overlap_precision, op);
  EXPECT_DOUBLE_EQ(m.overlap_recall, orec);
  EXPECT_DOUBLE_EQ(m.overlap_f, of);
  EXPECT_DOUBLE_EQ(m.boundary_precision, bp);
  EXPECT_DOUBLE_EQ(m.boundary_recall, br);
  EXPECT_DOUBLE_EQ(m.boundary_f, bf);
}

// The ground truth's objects predicted exactly, under other ids and without
// the table, score 1 everywhere.
TEST(EvaluateUois, PerfectPredictionScoresOne) {
  cv::Mat gt = Table({40, 30});
  gt(cv::Rect(3, 4, 10, 8)).setTo(2);
  gt(cv::Rect(20, 10, 12, 15)).setTo(3);
  cv::Mat pred = NoObjects({40, 30});
  pred(cv::Rect(3, 4, 10, 8)).setTo(1);
  pred(cv::Rect(20, 10, 12, 15)).setTo(2);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m, EvaluateUois(gt, pred));
  ExpectRates(m, 1, 1, 1, 1, 1, 1);
  EXPECT_DOUBLE_EQ(m.objects_detected_075, 1.0);
  EXPECT_EQ(m.objects_detected_075_count, 2);
  EXPECT_EQ(m.gt_objects, 2);
  EXPECT_EQ(m.predicted_objects, 2);
}

// The assignment does not depend on the ids: two objects predicted with each
// other's ids (and a CV_32SC1 prediction) are still perfect.
TEST(EvaluateUois, SwappedIdsAreStillPerfect) {
  cv::Mat gt = Table({40, 30});
  gt(cv::Rect(3, 4, 10, 8)).setTo(2);
  gt(cv::Rect(20, 10, 12, 15)).setTo(3);
  cv::Mat pred(30, 40, CV_32SC1, cv::Scalar(-1));
  pred(cv::Rect(3, 4, 10, 8)).setTo(3);
  pred(cv::Rect(20, 10, 12, 15)).setTo(2);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m, EvaluateUois(gt, pred));
  ExpectRates(m, 1, 1, 1, 1, 1, 1);
  EXPECT_DOUBLE_EQ(m.objects_detected_075, 1.0);
}

// The reference's degenerate images: nothing predicted over objects is
// P = 1, R = 0, F = 0 (overlap and boundary); objects predicted over none is
// P = 0, R = 1, F = 0; neither is all 1 with %75 = 1.
TEST(EvaluateUois, DegenerateImagesFollowTheReference) {
  cv::Mat gt = Table({20, 20});
  gt(cv::Rect(5, 5, 10, 10)).setTo(2);
  ASSERT_OK_AND_ASSIGN(UoisMetrics none, EvaluateUois(gt, NoObjects({20, 20})));
  ExpectRates(none, 1, 0, 0, 1, 0, 0);
  EXPECT_DOUBLE_EQ(none.objects_detected_075, 0.0);
  EXPECT_EQ(none.gt_objects, 1);
  EXPECT_EQ(none.predicted_objects, 0);

  cv::Mat pred = NoObjects({20, 20});
  pred(cv::Rect(0, 0, 4, 4)).setTo(7);
  ASSERT_OK_AND_ASSIGN(UoisMetrics spurious,
                       EvaluateUois(Table({20, 20}), pred));
  ExpectRates(spurious, 0, 1, 0, 0, 1, 0);
  EXPECT_DOUBLE_EQ(spurious.objects_detected_075, 0.0);
  EXPECT_EQ(spurious.gt_objects, 0);
  EXPECT_EQ(spurious.predicted_objects, 1);

  ASSERT_OK_AND_ASSIGN(UoisMetrics empty,
                       EvaluateUois(Table({20, 20}), NoObjects({20, 20})));
  ExpectRates(empty, 1, 1, 1, 1, 1, 1);
  EXPECT_DOUBLE_EQ(empty.objects_detected_075, 1.0);
  EXPECT_EQ(empty.objects_detected_075_count, 0);
}

// An over-segmented object: only one half is assigned, so half of the
// prediction and half of the object count.
TEST(EvaluateUois, ObjectSplitInTwoHalves) {
  // Object A: 10x10 = 100 px at (5, 5); predicted as its left 5x10 half (id 1)
  // and right half (id 2). Each pair: tp 50, p = 50/50 = 1, r = 50/100 = 0.5,
  // F = 2 * 1 * 0.5 / 1.5 = 2/3 (< 0.75: not detected). One pair is assigned:
  // overlap P = 50 / 100 predicted px = 0.5, R = 50 / 100 object px = 0.5,
  // F = 0.5.
  // Boundaries at a 1 px tolerance: A's is its 36-pixel perimeter, each half's
  // its 26-pixel perimeter (denominators 52 predicted, 36 ground truth). Of
  // the assigned half's 26, the 6 inner-edge pixels more than 1 px from A's
  // perimeter (rows 2..7 of the cut) miss: 20. Of A's 36, its outer side on
  // the assigned half's side (10) and 5 pixels of the top and bottom rows each
  // (the half's 4 and the next one, 1 px away) match: 20. P = 20/52, R = 20/36,
  // F = 2 * 20 * 20 / (20 * 36 + 20 * 52) = 40/88.
  cv::Mat gt = Table({30, 20});
  gt(cv::Rect(5, 5, 10, 10)).setTo(2);
  cv::Mat pred = NoObjects({30, 20});
  pred(cv::Rect(5, 5, 5, 10)).setTo(1);
  pred(cv::Rect(10, 5, 5, 10)).setTo(2);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m,
                       EvaluateUois(gt, pred, {.boundary_tolerance_px = 1}));
  ExpectRates(m, 0.5, 0.5, 0.5, 20.0 / 52.0, 20.0 / 36.0, 40.0 / 88.0);
  EXPECT_EQ(m.objects_detected_075_count, 0);
  EXPECT_DOUBLE_EQ(m.objects_detected_075, 0.0);
  EXPECT_EQ(m.predicted_objects, 2);
}

// Ground-truth table pixels predicted as an object are false positives: the
// object is perfect, but precision falls by the table segment's pixels.
TEST(EvaluateUois, TablePredictedAsAnObjectLowersPrecision) {
  // A: 10x10 = 100 px; the table piece predicted as object 2: 10x5 = 50 px,
  // 10 px away from A (beyond the 1 px tolerance). Overlap P = 100 / 150,
  // R = 1, F = 2 * (2/3) / (5/3) = 0.8. Boundary: A's perimeter 36, the table
  // piece's 26: P = 36 / 62, R = 1, F = 2 * (36/62) / (98/62) = 72/98.
  cv::Mat gt = Table({40, 20});
  gt(cv::Rect(2, 5, 10, 10)).setTo(2);
  cv::Mat pred = NoObjects({40, 20});
  pred(cv::Rect(2, 5, 10, 10)).setTo(1);
  pred(cv::Rect(22, 5, 10, 5)).setTo(2);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m,
                       EvaluateUois(gt, pred, {.boundary_tolerance_px = 1}));
  ExpectRates(m, 100.0 / 150.0, 1.0, 0.8, 36.0 / 62.0, 1.0, 72.0 / 98.0);
  EXPECT_DOUBLE_EQ(m.objects_detected_075, 1.0);
  EXPECT_EQ(m.gt_objects, 1);
  EXPECT_EQ(m.predicted_objects, 2);
}

// The assignment maximises the summed F-measure where matching the best pair
// first does not.
TEST(EvaluateUois, HungarianAssignmentBeatsGreedy) {
  // Columns of a 4-row band: ground truth A = 0..1, B = 2..6, C = 7..11;
  // prediction P = 0..4, Q = 5..6, R = 7..11. F: A-P = 4/7 (tp 2, p 2/5, r 1),
  // B-P = 3/5 (tp 3 of 5 and 5), B-Q = 4/7 (tp 2, p 1, r 2/5), C-R = 1.
  // Greedy takes C-R, then B-P (3/5), then A-Q (0): sum 1.6, tp 5 + 3 + 0 = 8
  // columns. The optimum A-P, B-Q, C-R sums 2.14 with tp 2 + 2 + 5 = 9
  // columns: P = R = F = 9/12 = 0.75. Only C-R has F > 0.75: %75 = 1/3.
  cv::Mat gt = Table({16, 8});
  gt(cv::Rect(2, 2, 2, 4)).setTo(2);
  gt(cv::Rect(4, 2, 5, 4)).setTo(3);
  gt(cv::Rect(9, 2, 5, 4)).setTo(4);
  cv::Mat pred = NoObjects({16, 8});
  pred(cv::Rect(2, 2, 5, 4)).setTo(1);
  pred(cv::Rect(7, 2, 2, 4)).setTo(2);
  pred(cv::Rect(9, 2, 5, 4)).setTo(3);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m, EvaluateUois(gt, pred));
  EXPECT_DOUBLE_EQ(m.overlap_precision, 0.75);
  EXPECT_DOUBLE_EQ(m.overlap_recall, 0.75);
  EXPECT_DOUBLE_EQ(m.overlap_f, 0.75);
  EXPECT_EQ(m.objects_detected_075_count, 1);
  EXPECT_DOUBLE_EQ(m.objects_detected_075, 1.0 / 3.0);
}

// Boundaries match within ceil(0.003 * diagonal) = 3 px at 640x480: a
// prediction shifted by 2 or 3 px has boundary F 1, one shifted by 4 or 5 px
// does not (pixels of its side edges are farther than 3 px from the truth).
TEST(EvaluateUois, BoundaryToleranceIsThreePixelsAt640x480) {
  const cv::Size size(640, 480);
  EXPECT_EQ(UoisBoundaryTolerancePx(size), 3);
  EXPECT_EQ(UoisBoundaryTolerancePx(size, {.boundary_tolerance_px = 7}), 7);
  cv::Mat gt = Table(size);
  gt(cv::Rect(200, 150, 100, 80)).setTo(2);
  auto shifted = [&](int dx) {
    cv::Mat pred = NoObjects(size);
    pred(cv::Rect(200 + dx, 150, 100, 80)).setTo(1);
    return EvaluateUois(gt, pred);
  };
  for (int dx : {2, 3}) {
    ASSERT_OK_AND_ASSIGN(UoisMetrics m, shifted(dx));
    EXPECT_DOUBLE_EQ(m.boundary_f, 1.0) << dx;
    // Overlap: 100 - dx of the 100 columns.
    EXPECT_DOUBLE_EQ(m.overlap_f, (100.0 - dx) / 100.0) << dx;
  }
  for (int dx : {4, 5}) {
    ASSERT_OK_AND_ASSIGN(UoisMetrics m, shifted(dx));
    EXPECT_LT(m.boundary_f, 1.0) << dx;
    EXPECT_GT(m.boundary_f, 0.5) << dx;
  }
  // A larger tolerance forgives the 5 px shift.
  cv::Mat pred = NoObjects(size);
  pred(cv::Rect(205, 150, 100, 80)).setTo(1);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m,
                       EvaluateUois(gt, pred, {.boundary_tolerance_px = 5}));
  EXPECT_DOUBLE_EQ(m.boundary_f, 1.0);
}

// Objects touching the image border keep their border pixels as boundary (the
// contours are traced as if the image were padded with background).
TEST(EvaluateUois, ObjectsAtTheImageBorderArePerfectToo) {
  cv::Mat gt = Table({20, 10});
  gt(cv::Rect(0, 0, 8, 10)).setTo(2);
  gt(cv::Rect(8, 0, 12, 4)).setTo(3);
  cv::Mat pred = NoObjects({20, 10});
  pred(cv::Rect(0, 0, 8, 10)).setTo(5);
  pred(cv::Rect(8, 0, 12, 4)).setTo(9);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m,
                       EvaluateUois(gt, pred, {.boundary_tolerance_px = 1}));
  ExpectRates(m, 1, 1, 1, 1, 1, 1);
}

// The detection threshold is strict: an F of exactly the threshold is not a
// detected object.
TEST(EvaluateUois, DetectedThresholdIsStrict) {
  // A: 10x10; prediction its left 6 columns: p = 1, r = 0.6, F = 0.75.
  cv::Mat gt = Table({20, 20});
  gt(cv::Rect(5, 5, 10, 10)).setTo(2);
  cv::Mat pred = NoObjects({20, 20});
  pred(cv::Rect(5, 5, 6, 10)).setTo(1);
  ASSERT_OK_AND_ASSIGN(UoisMetrics m, EvaluateUois(gt, pred));
  EXPECT_DOUBLE_EQ(m.overlap_f, 0.75);
  EXPECT_EQ(m.objects_detected_075_count, 0);
  ASSERT_OK_AND_ASSIGN(UoisMetrics lower,
                       EvaluateUois(gt, pred, {.detected_f_threshold = 0.7}));
  EXPECT_EQ(lower.objects_detected_075_count, 1);
}

TEST(EvaluateUois, RejectsBadInput) {
  const cv::Mat gt = Table({20, 10});
  const cv::Mat pred = NoObjects({20, 10});
  EXPECT_THAT(EvaluateUois(cv::Mat(), pred).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("gt_labels: empty")));
  EXPECT_THAT(
      EvaluateUois(cv::Mat(10, 20, CV_16UC1, cv::Scalar(0)), pred).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("gt_labels: must be CV_32SC1")));
  EXPECT_THAT(EvaluateUois(gt, cv::Mat()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("predicted_objects: empty")));
  EXPECT_THAT(
      EvaluateUois(gt, cv::Mat(10, 20, CV_8UC1, cv::Scalar(0))).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("predicted_objects: must be CV_32SC1 or CV_16UC1")));
  EXPECT_THAT(EvaluateUois(gt, NoObjects({21, 10})).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("predicted_objects: 21x10 differs")));
  EXPECT_THAT(EvaluateUois(gt, pred, {.detected_f_threshold = 1.5}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("detected_f_threshold")));
  EXPECT_THAT(
      EvaluateUois(gt, pred, {.boundary_tolerance_fraction = 0.0}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("boundary_tolerance_fraction")));
  EXPECT_THAT(EvaluateUois(gt, pred, {.boundary_tolerance_px = -1}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("boundary_tolerance_px")));
  EXPECT_THAT(EvaluateUois(gt, pred, {.max_objects = 0}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("max_objects: must be")));
  // Three predicted objects against a limit of two.
  cv::Mat three = NoObjects({20, 10});
  three.at<uint16_t>(0, 0) = 1;
  three.at<uint16_t>(0, 5) = 2;
  three.at<uint16_t>(0, 9) = 3;
  EXPECT_THAT(EvaluateUois(gt, three, {.max_objects = 2}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("predicted_objects: 3 objects, more than "
                                 "max_objects (2)")));
}

}  // namespace
}  // namespace discern::eval
