// File: core/eval/metrics.h
//
// Per-frame quality of a segmentation against ground-truth instance labels
// (exact definitions in docs/metrics.md): per object the best mask IoU and box
// IoU of (a) the scene segmentation's segments and (b) the ranked structures'
// own masks; "found" under PASCAL (box IoU >= 0.5) and under mask IoU >= 0.5;
// recall@K over the ranked list; precision of structures and segments; over-
// and under-segmentation.
//
//   eval::GroundTruth gt{.object_labels = scene.instance_labels, .category =
//   "boxes"}; DISCERN_ASSIGN_OR_RETURN(eval::FrameEvaluation e,
//   eval::EvaluateFrame(gt, structures, segmentation)); dataset.Add(e,
//   frame_ms);

#ifndef DISCERN_CORE_EVAL_METRICS_H_
#define DISCERN_CORE_EVAL_METRICS_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/label_image.h"
#include "core/common/scene.h"
#include "core/eval/uois_metrics.h"
#include "opencv2/core.hpp"

namespace discern::eval {

// Ground-truth label of the supporting table.
inline constexpr int kTableLabel = 1;
// Ground-truth objects are labels >= 2; 0 is background.
inline constexpr int kFirstObjectLabel = 2;

struct GroundTruth {
  // CV_32SC1 of the colour image's size: 0 (or negative) = background / no
  // object, 1 = table, >= 2 = objects.
  cv::Mat object_labels = {};
  // The objects to evaluate (each >= 2); empty = every label >= 2 present in
  // object_labels.
  std::vector<int> object_ids = {};
  std::string category = {};  // for per-category aggregation ("" is fine)
};

struct EvalOptions {
  double iou_threshold = 0.5;  // "found" / "match" when IoU >= this. (0, 1]
  std::vector<int> recall_at_k = {1, 5, 10};  // each >= 1
  // Structure precision uses the top this-many structures. >= 1.
  int precision_at_k = 10;
  // Smaller ground-truth objects are ignored. >= 1.
  int min_object_pixels = 100;
  // Smaller segments are left out of segment precision. >= 1.
  int min_segment_pixels = 100;
  // Over-segmentation: an object covered to >= over_coverage by segments that
  // each hold >= over_min_share of it (at least two such segments), none
  // reaching iou_threshold. Both in (0, 1].
  double over_coverage = 0.8;
  double over_min_share = 0.1;
  // Under-segmentation: a segment holding >= under_min_share of each of two or
  // more objects. (0, 1].
  double under_min_share = 0.5;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const EvalOptions& options);

struct ObjectEvaluation {
  int id = 0;           // ground-truth label
  int pixel_count = 0;  // ground-truth pixels
  PixelBox box;         // of its ground-truth pixels
  // Against the scene segmentation's segments (each segment's box is the
  // bounding box of its pixels); the best mask IoU and best box IoU are
  // maximised independently (they may come from different segments).
  double segmentation_mask_iou = 0.0;
  double segmentation_box_iou = 0.0;
  // Segment value with the best mask IoU, -1 for none.
  int segmentation_best_segment = -1;
  bool found_mask = false;  // segmentation_mask_iou >= iou_threshold
  bool found_box = false;   // segmentation_box_iou >= iou_threshold (PASCAL)
  // Against each ranked structure's own mask and box.
  double structures_mask_iou = 0.0;
  double structures_box_iou = 0.0;
  // Index in the ranked list of the first structure with mask IoU >= threshold.
  int first_mask_match = -1;
  int first_box_match = -1;  // same for box IoU
  bool over_segmented = false;
  // Not found by mask and >= under_min_share inside an under-segmenting
  // segment.
  bool under_segmented = false;
};

struct FrameEvaluation {
  std::string category;
  std::vector<int> recall_k;  // the K values (copied from the options)
  std::vector<ObjectEvaluation> objects;  // evaluated objects, by increasing id
  // Labels >= 2 below min_object_pixels (or not listed)
  int ignored_objects = 0;
  // Counts over objects.
  int found_mask = 0;
  int found_box = 0;
  std::vector<int>
      recall_hits_mask;  // per K: objects with first_mask_match < K
  std::vector<int> recall_hits_box;
  int over_segmented_objects = 0;
  int under_segmented_objects = 0;
  // Precision: of the top precision_at_k structures, how many match an object
  // or the table at mask IoU >= iou_threshold; of the scene segments with >=
  // min_segment_pixels, how many do.
  int structures_considered = 0;
  int structures_matched = 0;
  int segments_considered = 0;
  int segments_matched = 0;
  int segments = 0;  // distinct segment values >= 0 in the scene segmentation
  int under_segmented_segments = 0;
  // The UOIS metrics of the frame's object label image (uois_metrics.h), set
  // by the caller when there is one; EvaluateFrame leaves it empty.
  std::optional<UoisMetrics> uois;
};

// Evaluates one frame. `ranked_structures` is in rank order (index 0 best; the
// `rank` field is not used); each mask is CV_8UC1 of its box's size (non-zero =
// inside). `scene_segmentation` is CV_32SC1 of the labels' size (segment value
// >= 0, -1 = unassigned), or empty to skip the segmentation metrics.
// kInvalidArgument: labels empty, not CV_32SC1 or above 2^20; object_ids below
// 2; segmentation of another type or size; a structure whose mask disagrees
// with its box or whose box leaves the image; invalid options.
absl::StatusOr<FrameEvaluation> EvaluateFrame(
    const GroundTruth& ground_truth,
    const std::vector<Structure>& ranked_structures,
    const cv::Mat& scene_segmentation, const EvalOptions& options = {});

// The structure's mask pasted into a CV_8UC1 image of `size` (255 inside, 0
// elsewhere; parts outside clipped).
cv::Mat StructureMaskFull(const Structure& structure, cv::Size size);

// Mask IoU of two structures from their cropped masks, touching only the boxes'
// overlap. 0 when both empty.
double MaskIoU(const Structure& a, const Structure& b);

// The tight box of the non-zero pixels of a CV_8UC1 or CV_32SC1 image (empty
// box when none).
PixelBox NonZeroBox(const cv::Mat& mask);

}  // namespace discern::eval

#endif  // DISCERN_CORE_EVAL_METRICS_H_
