#include "core/eval/dataset_evaluation.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"

namespace discern::eval {
namespace {

using ::testing::HasSubstr;

// A frame with `objects` objects of which `found` are found by mask and box,
// each found object first matched at rank `rank`.
FrameEvaluation Frame(const std::string& category, int objects, int found,
                      int rank) {
  FrameEvaluation f;
  f.category = category;
  f.recall_k = {1, 5, 10};
  f.recall_hits_mask.assign(3, 0);
  f.recall_hits_box.assign(3, 0);
  for (int i = 0; i < objects; ++i) {
    ObjectEvaluation o;
    o.id = 2 + i;
    o.found_mask = o.found_box = i < found;
    o.segmentation_mask_iou = i < found ? 0.8 : 0.2;
    if (i < found) {
      o.first_mask_match = o.first_box_match = rank;
      for (int k = 0; k < 3; ++k) {
        f.recall_hits_mask[k] += rank < f.recall_k[k];
        f.recall_hits_box[k] += rank < f.recall_k[k];
      }
    }
    f.objects.push_back(o);
  }
  f.found_mask = f.found_box = found;
  f.structures_considered = 10;
  f.structures_matched = found;
  f.segments_considered = objects + 1;
  f.segments_matched = found + 1;
  return f;
}

// Totals add up overall and per category; rates and recall@K come from them.
TEST(DatasetEvaluation, AggregatesOverallAndPerCategory) {
  DatasetEvaluation d;
  d.Add(Frame("boxes", 4, 3, 0), 10.0);
  d.Add(Frame("boxes", 2, 2, 7), 30.0);
  d.Add(Frame("cylinders", 4, 1, 3), 20.0);
  d.Add(Frame("cylinders", 2, 0, 0), 40.0);
  EXPECT_EQ(d.overall().frames, 4);
  EXPECT_EQ(d.overall().objects, 12);
  EXPECT_EQ(d.overall().found_mask, 6);
  ASSERT_EQ(d.per_category().size(), 2u);
  const EvalTotals& boxes = d.per_category().at("boxes");
  EXPECT_EQ(boxes.objects, 6);
  EXPECT_EQ(boxes.found_mask, 5);
  EXPECT_EQ(boxes.recall_hits_mask, (std::vector<int>{3, 3, 5}));

  const EvalSummary s = Summarize(d);
  EXPECT_EQ(s.overall.category, "all");
  EXPECT_DOUBLE_EQ(s.overall.found_mask_rate, 0.5);
  ASSERT_EQ(s.categories.size(), 2u);
  EXPECT_EQ(s.categories[0].category, "boxes");
  EXPECT_DOUBLE_EQ(s.categories[0].found_mask_rate, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(s.categories[1].found_box_rate, 1.0 / 6.0);
  // recall@1: 3 (boxes, rank 0); @5: + 1 (cylinders, rank 3); @10: + 2 (boxes,
  // rank 7).
  ASSERT_EQ(s.overall.recall_at_k_mask.size(), 3u);
  EXPECT_EQ(s.overall.recall_at_k_mask[0].first, 1);
  EXPECT_DOUBLE_EQ(s.overall.recall_at_k_mask[0].second, 3.0 / 12.0);
  EXPECT_DOUBLE_EQ(s.overall.recall_at_k_mask[1].second, 4.0 / 12.0);
  EXPECT_DOUBLE_EQ(s.overall.recall_at_k_mask[2].second, 6.0 / 12.0);
  EXPECT_DOUBLE_EQ(s.overall.structure_precision, 6.0 / 40.0);
  EXPECT_DOUBLE_EQ(s.overall.segment_precision, 10.0 / 16.0);
  EXPECT_DOUBLE_EQ(s.overall.mean_segmentation_mask_iou,
                   (6 * 0.8 + 6 * 0.2) / 12.0);
  // Times 10, 30, 20, 40: median 25, nearest-rank p95 = 40; per category
  // medians 20 and 30.
  EXPECT_DOUBLE_EQ(s.overall.median_ms, 25.0);
  EXPECT_DOUBLE_EQ(s.overall.p95_ms, 40.0);
  EXPECT_DOUBLE_EQ(s.categories[0].median_ms, 20.0);
  EXPECT_DOUBLE_EQ(s.categories[1].median_ms, 30.0);
}

TEST(DatasetEvaluation, MedianAndPercentile) {
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(i);
  EXPECT_DOUBLE_EQ(MedianMs(v), 10.5);
  EXPECT_DOUBLE_EQ(Percentile95Ms(v), 19.0);
  EXPECT_DOUBLE_EQ(MedianMs({3.0}), 3.0);
  EXPECT_DOUBLE_EQ(Percentile95Ms({3.0}), 3.0);
  EXPECT_DOUBLE_EQ(MedianMs({}), 0.0);
}

TEST(DatasetEvaluation, FormatsATableAndJson) {
  DatasetEvaluation d;
  d.Add(Frame("boxes", 4, 3, 0), 12.5);
  d.Add(Frame("cylinders", 2, 1, 2));
  const std::string table = FormatTable(d);
  EXPECT_THAT(table, HasSubstr("R@1"));
  EXPECT_THAT(table, HasSubstr("R@10"));
  EXPECT_THAT(table, HasSubstr("boxes"));
  EXPECT_THAT(table, HasSubstr(" 75.0"));  // boxes found 3/4
  EXPECT_THAT(table, HasSubstr(" 66.7"));  // all found 4/6
  const nlohmann::json j = nlohmann::json::parse(ToJson(Summarize(d)));
  EXPECT_EQ(j["overall"]["objects"], 6);
  EXPECT_DOUBLE_EQ(j["overall"]["found_mask_rate"].get<double>(), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(j["overall"]["recall_at_k_mask"]["5"].get<double>(),
                   4.0 / 6.0);
  EXPECT_EQ(j["categories"].size(), 2u);
  EXPECT_EQ(j["categories"][1]["category"], "cylinders");
  EXPECT_EQ(j["categories"][1]["timed_frames"], 0);
  EXPECT_DOUBLE_EQ(j["overall"]["median_ms"].get<double>(), 12.5);
}

UoisMetrics Uois(double overlap_f, double boundary_f, double detected) {
  UoisMetrics u;
  u.overlap_precision = u.overlap_recall = u.overlap_f = overlap_f;
  u.boundary_precision = u.boundary_recall = u.boundary_f = boundary_f;
  u.objects_detected_075 = detected;
  u.gt_objects = 4;
  return u;
}

// UOIS figures are means over the frames that carry them (each image weighs
// the same whatever its object count), overall and per category; frames
// without them are left out of those means but still counted elsewhere.
TEST(DatasetEvaluation, AveragesUoisPerImageOverallAndPerCategory) {
  DatasetEvaluation d;
  FrameEvaluation a = Frame("boxes", 4, 3, 0);
  a.uois = Uois(0.9, 0.6, 0.75);
  FrameEvaluation b = Frame("boxes", 2, 2, 0);
  b.uois = Uois(0.5, 0.4, 0.5);
  FrameEvaluation c = Frame("cylinders", 4, 1, 0);
  c.uois = Uois(0.3, 0.2, 0.0);
  FrameEvaluation without = Frame("cylinders", 2, 0, 0);
  d.Add(a);
  d.Add(b);
  d.Add(c);
  d.Add(without);
  EXPECT_EQ(d.overall().uois_frames, 3);
  EXPECT_EQ(d.overall().uois_sums.gt_objects, 12);

  const EvalSummary s = Summarize(d);
  EXPECT_EQ(s.overall.frames, 4);
  EXPECT_EQ(s.overall.uois_frames, 3);
  // Overall: (0.9 + 0.5 + 0.3) / 3, (0.6 + 0.4 + 0.2) / 3, (0.75 + 0.5 + 0)
  // / 3.
  EXPECT_DOUBLE_EQ(s.overall.uois_overlap_f, 1.7 / 3.0);
  EXPECT_DOUBLE_EQ(s.overall.uois_overlap_precision, 1.7 / 3.0);
  EXPECT_DOUBLE_EQ(s.overall.uois_boundary_recall, 1.2 / 3.0);
  EXPECT_DOUBLE_EQ(s.overall.uois_075, 1.25 / 3.0);
  ASSERT_EQ(s.categories.size(), 2u);
  // boxes: (0.9 + 0.5) / 2 = 0.7, (0.6 + 0.4) / 2 = 0.5, (0.75 + 0.5) / 2.
  EXPECT_EQ(s.categories[0].uois_frames, 2);
  EXPECT_DOUBLE_EQ(s.categories[0].uois_overlap_f, 0.7);
  EXPECT_DOUBLE_EQ(s.categories[0].uois_boundary_f, 0.5);
  EXPECT_DOUBLE_EQ(s.categories[0].uois_075, 0.625);
  // cylinders: only c carries UOIS.
  EXPECT_EQ(s.categories[1].uois_frames, 1);
  EXPECT_DOUBLE_EQ(s.categories[1].uois_overlap_recall, 0.3);
  EXPECT_DOUBLE_EQ(s.categories[1].uois_boundary_precision, 0.2);
  EXPECT_DOUBLE_EQ(s.categories[1].uois_075, 0.0);

  const std::string table = FormatTable(d);
  EXPECT_THAT(table, HasSubstr("oF%"));
  EXPECT_THAT(table, HasSubstr("%75"));
  EXPECT_THAT(table, HasSubstr(" 70.0"));  // boxes overlap F
  EXPECT_THAT(table, HasSubstr(" 62.5"));  // boxes %75
  const nlohmann::json j = nlohmann::json::parse(ToJson(s));
  EXPECT_EQ(j["overall"]["uois_frames"], 3);
  EXPECT_DOUBLE_EQ(j["categories"][0]["uois_overlap_f"].get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(j["categories"][0]["uois_boundary_f"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["categories"][0]["uois_075"].get<double>(), 0.625);
  EXPECT_DOUBLE_EQ(j["overall"]["uois_overlap_recall"].get<double>(),
                   1.7 / 3.0);
}

// Without any UOIS frame the table keeps its columns and the JSON means are
// null rather than a misleading 0.
TEST(DatasetEvaluation, LeavesUoisOutWhenNoFrameHasIt) {
  DatasetEvaluation d;
  d.Add(Frame("boxes", 4, 3, 0), 12.5);
  EXPECT_THAT(FormatTable(d), ::testing::Not(HasSubstr("oF%")));
  const nlohmann::json j = nlohmann::json::parse(ToJson(Summarize(d)));
  EXPECT_EQ(j["overall"]["uois_frames"], 0);
  EXPECT_TRUE(j["overall"]["uois_overlap_f"].is_null());
  EXPECT_TRUE(j["overall"]["uois_075"].is_null());
}

}  // namespace
}  // namespace discern::eval
