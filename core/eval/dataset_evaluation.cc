#include "core/eval/dataset_evaluation.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"

namespace discern::eval {
namespace {

void AddTo(const FrameEvaluation& f, std::optional<double> time_ms,
           EvalTotals& t) {
  if (t.frames == 0 && t.recall_k.empty()) {
    t.recall_k = f.recall_k;
    t.recall_hits_mask.assign(f.recall_k.size(), 0);
    t.recall_hits_box.assign(f.recall_k.size(), 0);
  }
  ++t.frames;
  t.objects += static_cast<int>(f.objects.size());
  t.ignored_objects += f.ignored_objects;
  t.found_mask += f.found_mask;
  t.found_box += f.found_box;
  for (const ObjectEvaluation& o : f.objects) {
    t.found_mask_structures += o.first_mask_match >= 0;
    t.found_box_structures += o.first_box_match >= 0;
    t.sum_segmentation_mask_iou += o.segmentation_mask_iou;
  }
  if (f.recall_k == t.recall_k) {
    for (size_t k = 0; k < t.recall_k.size(); ++k) {
      t.recall_hits_mask[k] += f.recall_hits_mask[k];
      t.recall_hits_box[k] += f.recall_hits_box[k];
    }
  }
  t.structures_considered += f.structures_considered;
  t.structures_matched += f.structures_matched;
  t.segments_considered += f.segments_considered;
  t.segments_matched += f.segments_matched;
  t.over_segmented_objects += f.over_segmented_objects;
  t.under_segmented_objects += f.under_segmented_objects;
  t.under_segmented_segments += f.under_segmented_segments;
  if (time_ms.has_value()) t.frame_times_ms.push_back(*time_ms);
  if (f.uois.has_value()) {
    const UoisMetrics& u = *f.uois;
    UoisMetrics& sum = t.uois_sums;
    ++t.uois_frames;
    sum.overlap_precision += u.overlap_precision;
    sum.overlap_recall += u.overlap_recall;
    sum.overlap_f += u.overlap_f;
    sum.boundary_precision += u.boundary_precision;
    sum.boundary_recall += u.boundary_recall;
    sum.boundary_f += u.boundary_f;
    sum.objects_detected_075 += u.objects_detected_075;
    sum.objects_detected_075_count += u.objects_detected_075_count;
    sum.gt_objects += u.gt_objects;
    sum.predicted_objects += u.predicted_objects;
  }
}

double Rate(double num, double den) { return den > 0 ? num / den : 0.0; }

std::string Percent(double rate) {
  return absl::StrFormat("%5.1f", 100.0 * rate);
}

}  // namespace

void DatasetEvaluation::Add(const FrameEvaluation& frame,
                            std::optional<double> frame_time_ms) {
  AddTo(frame, frame_time_ms, overall_);
  AddTo(frame, frame_time_ms, per_category_[frame.category]);
}

double MedianMs(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Percentile95Ms(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t rank =
      static_cast<size_t>(std::ceil(0.95 * static_cast<double>(v.size())));
  return v[std::max<size_t>(rank, 1) - 1];
}

EvalSummaryRow SummarizeTotals(const std::string& category,
                               const EvalTotals& t) {
  EvalSummaryRow r;
  r.category = category;
  r.frames = t.frames;
  r.objects = t.objects;
  r.found_mask_rate = Rate(t.found_mask, t.objects);
  r.found_box_rate = Rate(t.found_box, t.objects);
  r.found_mask_rate_structures = Rate(t.found_mask_structures, t.objects);
  r.found_box_rate_structures = Rate(t.found_box_structures, t.objects);
  for (size_t k = 0; k < t.recall_k.size(); ++k) {
    r.recall_at_k_mask.emplace_back(t.recall_k[k],
                                    Rate(t.recall_hits_mask[k], t.objects));
    r.recall_at_k_box.emplace_back(t.recall_k[k],
                                   Rate(t.recall_hits_box[k], t.objects));
  }
  r.structure_precision = Rate(t.structures_matched, t.structures_considered);
  r.segment_precision = Rate(t.segments_matched, t.segments_considered);
  r.mean_segmentation_mask_iou = Rate(t.sum_segmentation_mask_iou, t.objects);
  r.over_segmented_objects = t.over_segmented_objects;
  r.under_segmented_objects = t.under_segmented_objects;
  r.under_segmented_segments = t.under_segmented_segments;
  r.timed_frames = static_cast<int>(t.frame_times_ms.size());
  r.median_ms = MedianMs(t.frame_times_ms);
  r.p95_ms = Percentile95Ms(t.frame_times_ms);
  r.uois_frames = t.uois_frames;
  const UoisMetrics& u = t.uois_sums;
  r.uois_overlap_precision = Rate(u.overlap_precision, t.uois_frames);
  r.uois_overlap_recall = Rate(u.overlap_recall, t.uois_frames);
  r.uois_overlap_f = Rate(u.overlap_f, t.uois_frames);
  r.uois_boundary_precision = Rate(u.boundary_precision, t.uois_frames);
  r.uois_boundary_recall = Rate(u.boundary_recall, t.uois_frames);
  r.uois_boundary_f = Rate(u.boundary_f, t.uois_frames);
  r.uois_075 = Rate(u.objects_detected_075, t.uois_frames);
  return r;
}

EvalSummary Summarize(const DatasetEvaluation& dataset) {
  EvalSummary s;
  s.overall = SummarizeTotals("all", dataset.overall());
  for (const auto& [name, totals] : dataset.per_category())
    s.categories.push_back(SummarizeTotals(name, totals));
  return s;
}

std::string FormatTable(const DatasetEvaluation& dataset) {
  const EvalSummary s = Summarize(dataset);
  std::string header = absl::StrFormat("%-20s %6s %7s %6s %6s", "category",
                                       "frames", "objects", "mask%", "box%");
  for (const auto& [k, rate] : s.overall.recall_at_k_mask)
    header += absl::StrFormat(" %6s", absl::StrCat("R@", k));
  header += absl::StrFormat(" %6s %6s %5s %5s %5s %8s %8s", "prec%", "segp%",
                            "over", "under", "mIoU", "med_ms", "p95_ms");
  const bool uois = s.overall.uois_frames > 0;
  if (uois) {
    header += absl::StrFormat(" %5s %5s %5s %5s %5s %5s %5s", "oP%", "oR%",
                              "oF%", "bP%", "bR%", "bF%", "%75");
  }
  header += "\n";
  std::string out = header;
  auto row = [&](const EvalSummaryRow& r) {
    std::string line = absl::StrFormat(
        "%-20s %6d %7d %6s %6s", r.category.empty() ? "(none)" : r.category,
        r.frames, r.objects, Percent(r.found_mask_rate),
        Percent(r.found_box_rate));
    for (const auto& [k, rate] : r.recall_at_k_mask)
      line += absl::StrFormat(" %6s", Percent(rate));
    for (size_t i = r.recall_at_k_mask.size();
         i < s.overall.recall_at_k_mask.size(); ++i)
      line += "      -";
    line += absl::StrFormat(
        " %6s %6s %5d %5d %5.2f", Percent(r.structure_precision),
        Percent(r.segment_precision), r.over_segmented_objects,
        r.under_segmented_objects, r.mean_segmentation_mask_iou);
    if (r.timed_frames > 0) {
      line += absl::StrFormat(" %8.1f %8.1f", r.median_ms, r.p95_ms);
    } else {
      line += absl::StrFormat(" %8s %8s", "-", "-");
    }
    if (uois) {
      for (double rate :
           {r.uois_overlap_precision, r.uois_overlap_recall, r.uois_overlap_f,
            r.uois_boundary_precision, r.uois_boundary_recall,
            r.uois_boundary_f, r.uois_075}) {
        line += r.uois_frames > 0 ? absl::StrFormat(" %5.1f", 100.0 * rate)
                                  : absl::StrFormat(" %5s", "-");
      }
    }
    return line + "\n";
  };
  for (const EvalSummaryRow& r : s.categories) out += row(r);
  out += row(s.overall);
  return out;
}

namespace {

nlohmann::json RowJson(const EvalSummaryRow& r) {
  nlohmann::json j;
  j["category"] = r.category;
  j["frames"] = r.frames;
  j["objects"] = r.objects;
  j["found_mask_rate"] = r.found_mask_rate;
  j["found_box_rate"] = r.found_box_rate;
  j["found_mask_rate_structures"] = r.found_mask_rate_structures;
  j["found_box_rate_structures"] = r.found_box_rate_structures;
  nlohmann::json mask = nlohmann::json::object(),
                 box = nlohmann::json::object();
  for (const auto& [k, rate] : r.recall_at_k_mask)
    mask[std::to_string(k)] = rate;
  for (const auto& [k, rate] : r.recall_at_k_box) box[std::to_string(k)] = rate;
  j["recall_at_k_mask"] = mask;
  j["recall_at_k_box"] = box;
  j["structure_precision"] = r.structure_precision;
  j["segment_precision"] = r.segment_precision;
  j["mean_segmentation_mask_iou"] = r.mean_segmentation_mask_iou;
  j["over_segmented_objects"] = r.over_segmented_objects;
  j["under_segmented_objects"] = r.under_segmented_objects;
  j["under_segmented_segments"] = r.under_segmented_segments;
  j["timed_frames"] = r.timed_frames;
  j["median_ms"] = r.median_ms;
  j["p95_ms"] = r.p95_ms;
  j["uois_frames"] = r.uois_frames;
  auto uois = [&r](double mean) {
    return r.uois_frames > 0 ? nlohmann::json(mean) : nlohmann::json(nullptr);
  };
  j["uois_overlap_precision"] = uois(r.uois_overlap_precision);
  j["uois_overlap_recall"] = uois(r.uois_overlap_recall);
  j["uois_overlap_f"] = uois(r.uois_overlap_f);
  j["uois_boundary_precision"] = uois(r.uois_boundary_precision);
  j["uois_boundary_recall"] = uois(r.uois_boundary_recall);
  j["uois_boundary_f"] = uois(r.uois_boundary_f);
  j["uois_075"] = uois(r.uois_075);
  return j;
}

}  // namespace

std::string ToJson(const EvalSummary& summary) {
  nlohmann::json j;
  j["overall"] = RowJson(summary.overall);
  j["categories"] = nlohmann::json::array();
  for (const EvalSummaryRow& r : summary.categories)
    j["categories"].push_back(RowJson(r));
  return j.dump(2);
}

}  // namespace discern::eval
