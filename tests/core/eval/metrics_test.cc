#include "core/eval/metrics.h"

#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::eval {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// A 20x10 ground truth: object A (label 2) fills x 0..9 (100 px), object B
// (label 3) x 10..19, y 0..4 (50 px), the table (label 1) x 10..19, y 5..9 (50
// px).
cv::Mat TwoObjects() {
  cv::Mat labels(10, 20, CV_32SC1, cv::Scalar(1));
  labels(cv::Rect(0, 0, 10, 10)).setTo(2);
  labels(cv::Rect(10, 0, 10, 5)).setTo(3);
  return labels;
}

// A structure from a full-image mask (its tight box and cropped mask).
Structure FromMask(const cv::Mat& full) {
  Structure s;
  s.box = NonZeroBox(full);
  if (s.box.empty()) return s;
  s.mask =
      full(cv::Rect(s.box.x_min, s.box.y_min, s.box.width(), s.box.height()))
          .clone();
  s.pixel_count = cv::countNonZero(s.mask);
  return s;
}

Structure FromRect(cv::Size size, cv::Rect r) {
  cv::Mat full(size, CV_8UC1, cv::Scalar(0));
  full(r).setTo(255);
  return FromMask(full);
}

// PASCAL and mask criteria differ: a segment with A's box but only 41 of its
// 100 pixels is found by box (IoU 1.0) and not by mask (IoU 0.41). B's segment
// also holds 20 table pixels: IoU 50/70 by mask and box.
TEST(EvaluateFrame, PascalBoxAndMaskCriteriaDiffer) {
  const cv::Mat labels = TwoObjects();
  cv::Mat seg(10, 20, CV_32SC1, cv::Scalar(-1));
  seg(cv::Rect(0, 0, 10, 4)).setTo(0);
  seg.at<int>(9, 9) = 0;
  seg(cv::Rect(10, 0, 10, 7)).setTo(1);
  seg(cv::Rect(10, 7, 10, 3)).setTo(2);
  ASSERT_OK_AND_ASSIGN(
      FrameEvaluation e,
      EvaluateFrame({.object_labels = labels}, {}, seg,
                    {.min_object_pixels = 1, .min_segment_pixels = 1}));
  ASSERT_EQ(e.objects.size(), 2u);
  const ObjectEvaluation& a = e.objects[0];
  const ObjectEvaluation& b = e.objects[1];
  EXPECT_EQ(a.id, 2);
  EXPECT_EQ(a.pixel_count, 100);
  EXPECT_DOUBLE_EQ(a.segmentation_mask_iou, 0.41);
  EXPECT_DOUBLE_EQ(a.segmentation_box_iou, 1.0);
  EXPECT_EQ(a.segmentation_best_segment, 0);
  EXPECT_FALSE(a.found_mask);
  EXPECT_TRUE(a.found_box);
  EXPECT_EQ(b.id, 3);
  EXPECT_DOUBLE_EQ(b.segmentation_mask_iou, 50.0 / 70.0);
  EXPECT_DOUBLE_EQ(b.segmentation_box_iou, 50.0 / 70.0);
  EXPECT_TRUE(b.found_mask);
  EXPECT_EQ(e.found_mask, 1);
  EXPECT_EQ(e.found_box, 2);
  // Segment precision: segment 1 matches B, segment 2 the table (30/50 = 0.6),
  // segment 0 nothing.
  EXPECT_EQ(e.segments, 3);
  EXPECT_EQ(e.segments_considered, 3);
  EXPECT_EQ(e.segments_matched, 2);
  EXPECT_EQ(e.over_segmented_objects, 0);
  EXPECT_EQ(e.under_segmented_segments, 0);
}

// Recall@K follows the list order, by mask and by box; precision counts
// structures matching an object or the table within the top precision_at_k.
TEST(EvaluateFrame, RecallAtKFollowsTheRankedOrder) {
  const cv::Mat labels = TwoObjects();
  const cv::Size size = labels.size();
  cv::Mat corners(size, CV_8UC1, cv::Scalar(0));
  corners.at<uint8_t>(0, 0) = corners.at<uint8_t>(0, 9) =
      corners.at<uint8_t>(9, 0) = corners.at<uint8_t>(9, 9) = 255;
  const std::vector<Structure> ranked = {
      FromRect(size, {10, 5, 10, 5}),  // 0: the table
      FromRect(size, {10, 0, 10, 5}),  // 1: B exactly
      FromRect(size, {0, 0, 2, 2}),    // 2: 4 px of A
      FromMask(corners),               // 3: A's box, 4 px of A's mask
      FromRect(size, {15, 2, 1, 1}),   // 4: 1 px of B
      FromRect(size, {0, 0, 7, 10}),   // 5: 70 % of A
  };
  ASSERT_OK_AND_ASSIGN(FrameEvaluation e,
                       EvaluateFrame({.object_labels = labels}, ranked,
                                     cv::Mat(), {.min_object_pixels = 1}));
  const ObjectEvaluation& a = e.objects[0];
  const ObjectEvaluation& b = e.objects[1];
  EXPECT_EQ(a.first_mask_match, 5);
  EXPECT_EQ(a.first_box_match, 3);
  EXPECT_DOUBLE_EQ(a.structures_mask_iou, 0.7);
  EXPECT_DOUBLE_EQ(a.structures_box_iou, 1.0);
  EXPECT_EQ(b.first_mask_match, 1);
  EXPECT_EQ(b.first_box_match, 1);
  EXPECT_DOUBLE_EQ(b.structures_mask_iou, 1.0);
  EXPECT_EQ(e.recall_k, (std::vector<int>{1, 5, 10}));
  EXPECT_EQ(e.recall_hits_mask, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(e.recall_hits_box, (std::vector<int>{0, 2, 2}));
  EXPECT_EQ(e.structures_considered, 6);
  EXPECT_EQ(e.structures_matched, 3);  // table, B, 70 % of A
  // No segmentation given: its metrics stay empty.
  EXPECT_EQ(e.segments, 0);
  EXPECT_FALSE(a.found_mask);

  ASSERT_OK_AND_ASSIGN(
      FrameEvaluation top5,
      EvaluateFrame({.object_labels = labels}, ranked, cv::Mat(),
                    {.precision_at_k = 5, .min_object_pixels = 1}));
  EXPECT_EQ(top5.structures_considered, 5);
  EXPECT_EQ(top5.structures_matched, 2);
}

// A split into three strips of 40/30/30 % (best IoU 0.4) is over-segmented; one
// segment holding all of A and B is under-segmented: A is still found (IoU
// 100/150), B (IoU 50/150) is lost to the merge.
TEST(EvaluateFrame, CountsOverAndUnderSegmentation) {
  const cv::Mat labels = TwoObjects();
  cv::Mat over(10, 20, CV_32SC1, cv::Scalar(-1));
  over(cv::Rect(0, 0, 4, 10)).setTo(0);
  over(cv::Rect(4, 0, 3, 10)).setTo(1);
  over(cv::Rect(7, 0, 3, 10)).setTo(2);
  ASSERT_OK_AND_ASSIGN(FrameEvaluation e1,
                       EvaluateFrame({.object_labels = labels}, {}, over,
                                     {.min_object_pixels = 1}));
  EXPECT_DOUBLE_EQ(e1.objects[0].segmentation_mask_iou, 0.4);
  EXPECT_TRUE(e1.objects[0].over_segmented);
  EXPECT_FALSE(e1.objects[1].over_segmented);  // B is not covered at all
  EXPECT_EQ(e1.over_segmented_objects, 1);

  // Two halves of 50 % each reach IoU 0.5: found, so not over-segmented.
  cv::Mat halves(10, 20, CV_32SC1, cv::Scalar(-1));
  halves(cv::Rect(0, 0, 5, 10)).setTo(0);
  halves(cv::Rect(5, 0, 5, 10)).setTo(1);
  ASSERT_OK_AND_ASSIGN(FrameEvaluation e2,
                       EvaluateFrame({.object_labels = labels}, {}, halves,
                                     {.min_object_pixels = 1}));
  EXPECT_TRUE(e2.objects[0].found_mask);
  EXPECT_EQ(e2.over_segmented_objects, 0);

  cv::Mat merged(10, 20, CV_32SC1, cv::Scalar(7));
  merged(cv::Rect(10, 5, 10, 5)).setTo(8);
  ASSERT_OK_AND_ASSIGN(FrameEvaluation e3,
                       EvaluateFrame({.object_labels = labels}, {}, merged,
                                     {.min_object_pixels = 1}));
  EXPECT_DOUBLE_EQ(e3.objects[0].segmentation_mask_iou, 100.0 / 150.0);
  EXPECT_DOUBLE_EQ(e3.objects[1].segmentation_mask_iou, 50.0 / 150.0);
  EXPECT_EQ(e3.objects[0].segmentation_best_segment, 7);
  EXPECT_EQ(e3.under_segmented_segments, 1);
  EXPECT_FALSE(e3.objects[0].under_segmented);
  EXPECT_TRUE(e3.objects[1].under_segmented);
  EXPECT_EQ(e3.under_segmented_objects, 1);
}

// Objects below min_object_pixels, or not in object_ids, are ignored and
// counted as such.
TEST(EvaluateFrame, IgnoresSmallAndUnlistedObjects) {
  const cv::Mat labels = TwoObjects();
  ASSERT_OK_AND_ASSIGN(FrameEvaluation small,
                       EvaluateFrame({.object_labels = labels}, {}, cv::Mat(),
                                     {.min_object_pixels = 60}));
  ASSERT_EQ(small.objects.size(), 1u);
  EXPECT_EQ(small.objects[0].id, 2);
  EXPECT_EQ(small.ignored_objects, 1);
  ASSERT_OK_AND_ASSIGN(
      FrameEvaluation listed,
      EvaluateFrame({.object_labels = labels, .object_ids = {3}}, {}, cv::Mat(),
                    {.min_object_pixels = 1}));
  ASSERT_EQ(listed.objects.size(), 1u);
  EXPECT_EQ(listed.objects[0].id, 3);
}

// The generator's own ground truth fed back as a perfect prediction: every
// object found by mask and box, in the segmentation and in the ranked list, and
// every structure and segment matches.
TEST(EvaluateFrame, GeneratorGroundTruthAsPredictionIsPerfect) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    const cv::Mat& labels = scene.instance_labels;
    std::vector<Structure> ranked;
    cv::Mat seg(labels.size(), CV_32SC1, cv::Scalar(-1));
    std::vector<int> ids;
    for (const synth::SceneObject& o : scene.objects) ids.push_back(o.id);
    ids.push_back(1);  // the table last
    for (int id : ids) {
      cv::Mat mask = labels == id;
      seg.setTo(static_cast<int>(ranked.size()), mask);
      ranked.push_back(FromMask(mask));
    }
    ASSERT_OK_AND_ASSIGN(FrameEvaluation e,
                         EvaluateFrame({.object_labels = labels}, ranked, seg));
    const int n = static_cast<int>(scene.objects.size());
    ASSERT_EQ(static_cast<int>(e.objects.size()), n);
    EXPECT_EQ(e.found_mask, n);
    EXPECT_EQ(e.found_box, n);
    EXPECT_EQ(e.recall_hits_mask[2], n);  // K = 10 >= 7 structures
    EXPECT_EQ(e.recall_hits_mask[0], 1);  // K = 1: only the first object
    EXPECT_EQ(e.structures_matched, e.structures_considered);
    EXPECT_EQ(e.segments_matched, e.segments_considered);
    for (const ObjectEvaluation& o : e.objects) {
      EXPECT_DOUBLE_EQ(o.segmentation_mask_iou, 1.0);
      EXPECT_DOUBLE_EQ(o.structures_box_iou, 1.0);
    }
  }
}

TEST(EvaluateFrame, RejectsBadInput) {
  const cv::Mat labels = TwoObjects();
  EXPECT_THAT(
      EvaluateFrame({.object_labels = cv::Mat()}, {}, cv::Mat()),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("object_labels")));
  EXPECT_THAT(
      EvaluateFrame({.object_labels = cv::Mat(10, 20, CV_8UC1)}, {}, cv::Mat()),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("object_labels")));
  cv::Mat huge = labels.clone();
  huge.at<int>(0, 0) = 1 << 30;
  EXPECT_THAT(EvaluateFrame({.object_labels = huge}, {}, cv::Mat()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("largest supported label")));
  EXPECT_THAT(
      EvaluateFrame({.object_labels = labels, .object_ids = {1}}, {},
                    cv::Mat()),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("object_ids")));
  EXPECT_THAT(
      EvaluateFrame({.object_labels = labels}, {}, cv::Mat(10, 19, CV_32SC1)),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("scene_segmentation")));
  Structure s = FromRect(labels.size(), {0, 0, 4, 4});
  s.box.x_max = 4;  // box 5 wide, mask 4 wide
  EXPECT_THAT(EvaluateFrame({.object_labels = labels}, {s}, cv::Mat()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ranked_structures[0].mask")));
  Structure outside = FromRect(labels.size(), {16, 0, 4, 4});
  outside.box.x_min += 2;
  outside.box.x_max += 2;
  EXPECT_THAT(EvaluateFrame({.object_labels = labels},
                            {FromRect(labels.size(), {0, 0, 1, 1}), outside},
                            cv::Mat()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ranked_structures[1].box")));
  EXPECT_THAT(
      EvaluateFrame({.object_labels = labels}, {}, cv::Mat(),
                    {.iou_threshold = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("iou_threshold")));
  EXPECT_THAT(
      EvaluateFrame({.object_labels = labels}, {}, cv::Mat(),
                    {.recall_at_k = {0}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("recall_at_k")));
}

// IoU of cropped masks via their boxes: two 4x4 squares overlapping in 2x2 -> 4
// / 28.
TEST(MaskIoU, UsesTheBoxesOverlap) {
  const cv::Size size(10, 10);
  const Structure a = FromRect(size, {0, 0, 4, 4});
  const Structure b = FromRect(size, {2, 2, 4, 4});
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 4.0 / 28.0);
  EXPECT_DOUBLE_EQ(MaskIoU(a, a), 1.0);
  EXPECT_DOUBLE_EQ(MaskIoU(a, FromRect(size, {6, 6, 2, 2})), 0.0);
  EXPECT_DOUBLE_EQ(MaskIoU(Structure{}, Structure{}), 0.0);
}

TEST(StructureMaskFull, PastesAndClipsTheCroppedMask) {
  Structure s;
  s.box = {8, 8, 11, 11};
  s.mask = cv::Mat(4, 4, CV_8UC1, cv::Scalar(1));
  const cv::Mat full = StructureMaskFull(s, {10, 10});
  EXPECT_EQ(cv::countNonZero(full), 4);
  EXPECT_EQ(full.at<uint8_t>(9, 9), 255);
  EXPECT_EQ(full.at<uint8_t>(7, 7), 0);
}

}  // namespace
}  // namespace discern::eval
