// File: core/eval/uois_metrics.h
//
// The unseen-object instance segmentation (UOIS) metrics of one image, as the
// published evaluation code defines them (chrisdxie/uois src/evaluation.py,
// `multilabel_metrics`; exact definitions and the differences of
// NVlabs/UnseenObjectClustering in docs/metrics.md): the pixel F-measure of
// every (ground-truth object, predicted object) pair, a Hungarian assignment
// maximising the summed F-measure, overlap and boundary precision / recall /
// F-measure over the assigned pairs, and the fraction of ground-truth objects
// assigned with an F-measure above 0.75.
//
//   DISCERN_ASSIGN_OR_RETURN(eval::UoisMetrics m,
//                            eval::EvaluateUois(gt.object_labels, objects));
//   frame_evaluation.uois = m;

#ifndef DISCERN_CORE_EVAL_UOIS_METRICS_H_
#define DISCERN_CORE_EVAL_UOIS_METRICS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "opencv2/core.hpp"

namespace discern::eval {

struct UoisOptions {
  // An assigned pair is a detected object when its overlap F-measure is above
  // this (the reference's obj_detect_threshold). [0, 1].
  double detected_f_threshold = 0.75;
  // Boundary match tolerance as a fraction of the image diagonal: the
  // tolerance is ceil(fraction * sqrt(width^2 + height^2)) pixels (3 at
  // 640x480; the reference's bound_th). (0, 1).
  double boundary_tolerance_fraction = 0.003;
  // When > 0, the tolerance in pixels instead of the fraction (the reference's
  // bound_th >= 1). >= 0.
  int boundary_tolerance_px = 0;
  // More distinct objects than this on either side is kInvalidArgument: the
  // assignment holds a square matrix of the larger count. [1, 65536].
  int max_objects = 2048;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const UoisOptions& options);

// All rates in [0, 1].
struct UoisMetrics {
  // Sum of the assigned pairs' intersections over all predicted-object pixels
  // (precision) and over all ground-truth-object pixels (recall);
  // F = 2PR / (P + R), 0 when P + R = 0.
  double overlap_precision = 0.0;
  double overlap_recall = 0.0;
  double overlap_f = 0.0;
  // The same on one-pixel object boundaries matched within the tolerance.
  double boundary_precision = 0.0;
  double boundary_recall = 0.0;
  double boundary_f = 0.0;
  // objects_detected_075_count / gt_objects (the reference's
  // obj_detected_075_percentage, a fraction despite its name; 1 when there are
  // neither ground-truth nor predicted objects).
  double objects_detected_075 = 0.0;
  // Assigned pairs with overlap F-measure > detected_f_threshold.
  int objects_detected_075_count = 0;
  int gt_objects = 0;         // distinct ground-truth labels >= 2
  int predicted_objects = 0;  // distinct predicted labels > 0
};

// The pixel boundary tolerance for an image of `size` under `options`.
int UoisBoundaryTolerancePx(cv::Size size, const UoisOptions& options = {});

// Scores one image. `gt_labels` is CV_32SC1 with discern's ground-truth
// convention (<= 0 background, 1 table, >= 2 objects; every label >= 2 is an
// object, whatever its size). `predicted_objects` is CV_32SC1 or CV_16UC1 of
// the same size: <= 0 no object, every value > 0 one predicted object (there
// is no table class in a prediction). Degenerate images follow the reference:
// no predicted object but ground-truth objects gives precisions 1, recalls and
// F-measures 0; predicted objects but none in the ground truth gives
// precisions 0, recalls 1, F-measures 0; neither gives every rate 1.
// kInvalidArgument: either image empty; `gt_labels` not CV_32SC1;
// `predicted_objects` not CV_32SC1 / CV_16UC1 or of another size; more than
// max_objects ground-truth or predicted objects; invalid options.
absl::StatusOr<UoisMetrics> EvaluateUois(const cv::Mat& gt_labels,
                                         const cv::Mat& predicted_objects,
                                         const UoisOptions& options = {});

}  // namespace discern::eval

#endif  // DISCERN_CORE_EVAL_UOIS_METRICS_H_
