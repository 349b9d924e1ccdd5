// File: core/eval/dataset_evaluation.h
//
// Aggregation of per-frame evaluations over a dataset, overall and per
// category, with per-frame times given by the caller (median and 95th
// percentile), as a printable table and a JSON-ready summary.
//
//   eval::DatasetEvaluation dataset;
//   for (...) dataset.Add(*EvaluateFrame(gt, structures, segmentation),
//   /*frame_time_ms=*/ms); std::cout << eval::FormatTable(dataset);
//   WriteFile("eval.json", eval::ToJson(eval::Summarize(dataset)));

#ifndef DISCERN_CORE_EVAL_DATASET_EVALUATION_H_
#define DISCERN_CORE_EVAL_DATASET_EVALUATION_H_

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/metrics.h"

namespace discern::eval {

// Sums of FrameEvaluation counts.
struct EvalTotals {
  int frames = 0;
  int objects = 0;
  int ignored_objects = 0;
  int found_mask = 0;             // scene segmentation, mask IoU
  int found_box = 0;              // scene segmentation, box IoU (PASCAL)
  int found_mask_structures = 0;  // any ranked structure, mask IoU
  int found_box_structures = 0;
  std::vector<int> recall_k;
  std::vector<int> recall_hits_mask;
  std::vector<int> recall_hits_box;
  int structures_considered = 0;
  int structures_matched = 0;
  int segments_considered = 0;
  int segments_matched = 0;
  int over_segmented_objects = 0;
  int under_segmented_objects = 0;
  int under_segmented_segments = 0;
  // Over objects, for the mean best IoU.
  double sum_segmentation_mask_iou = 0.0;
  std::vector<double> frame_times_ms;
  // Frames carrying UOIS metrics, and the field-wise sums of their metrics
  // (object counts summed too), for per-image means.
  int uois_frames = 0;
  UoisMetrics uois_sums;
};

class DatasetEvaluation {
 public:
  // Adds a frame to the overall totals and to its category's. Frames must share
  // their recall K values (frames with other K values are added without their
  // recall counts).
  void Add(const FrameEvaluation& frame,
           std::optional<double> frame_time_ms = std::nullopt);

  const EvalTotals& overall() const { return overall_; }
  const std::map<std::string, EvalTotals>& per_category() const {
    return per_category_;
  }

 private:
  EvalTotals overall_;
  std::map<std::string, EvalTotals> per_category_;
};

// One row of results: rates are fractions in [0, 1] (0 when the denominator is
// 0).
struct EvalSummaryRow {
  std::string category;  // "all" for the overall row
  int frames = 0;
  int objects = 0;
  double found_mask_rate = 0.0;
  double found_box_rate = 0.0;
  double found_mask_rate_structures = 0.0;
  double found_box_rate_structures = 0.0;
  std::vector<std::pair<int, double>> recall_at_k_mask;  // (K, rate)
  std::vector<std::pair<int, double>> recall_at_k_box;
  double structure_precision = 0.0;
  double segment_precision = 0.0;
  double mean_segmentation_mask_iou = 0.0;
  int over_segmented_objects = 0;
  int under_segmented_objects = 0;
  int under_segmented_segments = 0;
  int timed_frames = 0;
  double median_ms = 0.0;  // 0 when no frame was timed
  double p95_ms = 0.0;     // nearest-rank 95th percentile
  // UOIS metrics (uois_metrics.h): means over the uois_frames frames that
  // carry them (each image weighs the same, as in the reference's dataset
  // figures); 0 when none does.
  int uois_frames = 0;
  double uois_overlap_precision = 0.0;
  double uois_overlap_recall = 0.0;
  double uois_overlap_f = 0.0;
  double uois_boundary_precision = 0.0;
  double uois_boundary_recall = 0.0;
  double uois_boundary_f = 0.0;
  double uois_075 = 0.0;  // mean of objects_detected_075
};

struct EvalSummary {
  EvalSummaryRow overall;
  std::vector<EvalSummaryRow> categories;  // by category name
};

EvalSummaryRow SummarizeTotals(const std::string& category,
                               const EvalTotals& totals);
EvalSummary Summarize(const DatasetEvaluation& dataset);

// Median (mean of the two middle values for an even count) and nearest-rank p95
// of `values_ms`; 0 for empty.
double MedianMs(std::vector<double> values_ms);
double Percentile95Ms(std::vector<double> values_ms);

// A fixed-width text table: one row per category and an "all" row. When some
// frame carries UOIS metrics, seven more columns (in %) end each row: overlap
// P, R, F ("oP%", "oR%", "oF%"), boundary P, R, F ("bP%", "bR%", "bF%") and
// "%75", "-" for a category without UOIS frames.
std::string FormatTable(const DatasetEvaluation& dataset);

// The summary as a JSON object (keys as the EvalSummaryRow field names; recall
// as {"1": rate, ...}; the UOIS means are null when uois_frames is 0).
std::string ToJson(const EvalSummary& summary);

}  // namespace discern::eval

#endif  // DISCERN_CORE_EVAL_DATASET_EVALUATION_H_
