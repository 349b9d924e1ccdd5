// The object segmentation on the mOSD learn set, scored as the unseen-object
// literature scores OSD (UOIS overlap / boundary F, %75) with held-out folds:
// the options are chosen on four folds and scored on the fifth, so that the
// figures asserted here are not figures of options tuned on the same scenes.

#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/synth/scene_generator.h"
#include "gtest/gtest.h"
#include "tests/core/objects/object_cv.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::objects_cv {
namespace {

// The grid the shipped defaults were chosen from (docs/objects.md), reduced to
// its decisive axes so that the test stays under a minute.
constexpr char kGrid[] =
    "min_convexity=-0.1,0;segment_min_above=0.2,0.35;support_band_cells=0,3;"
    "split_jump=0,0.08";

TEST(ObjectsCrossValidation, HeldOutFoldsOfTheMosdLearnSet) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  ASSERT_OK_AND_ASSIGN(std::vector<CvScene> scenes,
                       LoadMosd(dir.string(), Segmenter::kStructureDiscovery));
  ASSERT_EQ(scenes.size(), 45u);
  ASSERT_OK_AND_ASSIGN(std::vector<Config> grid, ParseGrid(kGrid));
  ASSERT_OK_AND_ASSIGN(CvResult r, CrossValidate(scenes, grid, 5));
  std::cout << FormatPooled("held-out", r.held_out) << "\n"
            << FormatPooled("shipped defaults", r.defaults) << "\n";
  // Floors just under the measured held-out figures (docs/objects.md).
  // Measured: 92.2 / 82.1 / 91.4, found and recall@5 94.6, the scene
  // segmentation (structure discovery's defaults) 92.9.
  EXPECT_GE(r.held_out.overlap_f, 0.92);
  EXPECT_GE(r.held_out.boundary_f, 0.82);
  EXPECT_GE(r.held_out.detected_075, 0.91);
  EXPECT_GE(r.held_out.found_mask, 0.94);
  EXPECT_GE(r.held_out.recall5_objects, 0.94);
  EXPECT_GE(r.held_out.scene_found_mask, 0.92);
}

// A "structure." axis segments every scene again with that structure
// discovery option: its held-out figures are those of scenes segmented with
// it, not of the scenes as given.
TEST(ObjectsCrossValidation, StructureAxesSegmentTheScenesAgain) {
  std::vector<CvScene> given, range_only;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene sc,
                         synth::GenerateScene({.seed = seed}));
    ASSERT_OK_AND_ASSIGN(
        CvScene s,
        Prepare(absl::StrCat("synthetic_", seed), "synthetic", sc.frame,
                sc.instance_labels, Segmenter::kStructureDiscovery));
    ASSERT_OK_AND_ASSIGN(
        CvScene r, Prepare(s.name, s.category, sc.frame, sc.instance_labels,
                           Segmenter::kStructureDiscovery, {.use_image = 0}));
    given.push_back(std::move(s));
    range_only.push_back(std::move(r));
  }
  ASSERT_OK_AND_ASSIGN(std::vector<Config> grid,
                       ParseGrid("structure.use_image=0;split_jump=0.08"));
  ASSERT_EQ(grid.size(), 1u);
  ASSERT_OK_AND_ASSIGN(structure::StructureOptions so, ApplyStructure(grid[0]));
  EXPECT_EQ(so.use_image, 0);
  ASSERT_OK_AND_ASSIGN(CvResult r, CrossValidate(given, grid, 2));
  std::vector<SceneScore> expected;
  for (const CvScene& s : range_only) {
    ASSERT_OK_AND_ASSIGN(SceneScore sc, Score(s, {.split_jump = 0.08}));
    expected.push_back(sc);
  }
  std::vector<const SceneScore*> ptrs;
  for (const SceneScore& sc : expected) ptrs.push_back(&sc);
  const Pooled want = Pool(ptrs);
  EXPECT_DOUBLE_EQ(r.held_out.overlap_f, want.overlap_f);
  EXPECT_DOUBLE_EQ(r.held_out.boundary_f, want.boundary_f);
  // The scenes as given (colour and range) score otherwise.
  EXPECT_NE(r.defaults.boundary_f, want.boundary_f);
}

TEST(ObjectsCrossValidation, UnknownStructureOptionInTheGridIsNamed) {
  const absl::StatusOr<std::vector<Config>> grid =
      ParseGrid("structure.no_such_option=1");
  ASSERT_FALSE(grid.ok());
  EXPECT_NE(grid.status().message().find("no_such_option"), std::string::npos)
      << grid.status();
  EXPECT_FALSE(ParseGrid("structure.diversity_iou=2").ok());
}

}  // namespace
}  // namespace discern::objects_cv
