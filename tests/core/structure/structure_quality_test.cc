// Quality of the scene segmentation, measured with core/eval: synthetic
// tabletop scenes (fixed seeds) and the whole mOSD learn set (45 scenes, 112
// objects; skipped without DISCERN_DATA_DIR). The floors are regression guards
// set just under the figures measured with the defaults
// (docs/structure-discovery.md).

#include <cstdio>

#include "core/eval/dataset_evaluation.h"
#include "core/eval/metrics.h"
#include "core/io/mosd.h"
#include "core/structure/structure.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::structure {
namespace {

void Evaluate(const RgbdFrame& frame, const cv::Mat& labels,
              const std::string& category, eval::DatasetEvaluation& dataset) {
  ASSERT_OK_AND_ASSIGN(StructureResult r, DiscoverStructures(frame));
  eval::GroundTruth gt{.object_labels = labels, .category = category};
  ASSERT_OK_AND_ASSIGN(eval::FrameEvaluation e,
                       eval::EvaluateFrame(gt, r.structures, r.scene_labels));
  dataset.Add(e);
}

TEST(StructureQuality, SyntheticTabletopObjectsAreFoundInTheSceneSegmentation) {
  eval::DatasetEvaluation dataset;
  // Seeds 1-30 (all of them; 141 objects).
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    Evaluate(scene.frame, scene.instance_labels, "synthetic", dataset);
  }
  const eval::EvalSummary summary = eval::Summarize(dataset);
  std::printf("%s", eval::FormatTable(dataset).c_str());
  EXPECT_EQ(summary.overall.objects, 141);
  // The requirement: at least 95 % found by mask (measured 96.5 %).
  EXPECT_GE(summary.overall.found_mask_rate, 0.95);
  EXPECT_GE(summary.overall.found_box_rate, 0.95);  // measured 97.9 %
}

TEST(StructureQuality, MosdLearnSetWholeSet) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  const std::vector<std::string> paths = io::ListMosdScenes(dir.string());
  ASSERT_EQ(paths.size(), 45u);
  eval::DatasetEvaluation dataset;
  for (const std::string& path : paths) {
    ASSERT_OK_AND_ASSIGN(io::MosdScene scene, io::ReadMosdScene(path));
    Evaluate(scene.frame, scene.object_labels, scene.category, dataset);
  }
  const eval::EvalSummary summary = eval::Summarize(dataset);
  std::printf("%s", eval::FormatTable(dataset).c_str());
  for (const eval::EvalSummaryRow& row : summary.categories) {
    std::printf(
        "%s: found %.1f %% (mask) / %.1f %% (box), recall@10 (mask) %.1f %%\n",
        row.category.c_str(), 100 * row.found_mask_rate,
        100 * row.found_box_rate,
        row.recall_at_k_mask.empty()
            ? 0.0
            : 100 * row.recall_at_k_mask.back().second);
  }
  EXPECT_EQ(summary.overall.objects, 112);
  // The target is 90 % found in the scene segmentation.
  EXPECT_GE(summary.overall.found_mask_rate, 0.91);  // measured 92.9 %
  EXPECT_GE(summary.overall.found_box_rate, 0.91);   // measured 92.9 %
  // Recall@10 of the (diversified) ranked list, mask IoU >= 0.5: measured
  // 89.3 % (100 of 112); the plain ranking (diversify=0) gets 0 %.
  ASSERT_EQ(summary.overall.recall_at_k_mask.back().first, 10);
  EXPECT_GE(summary.overall.recall_at_k_mask.back().second, 0.87);
}

}  // namespace
}  // namespace discern::structure
