// The object segmentation on the mOSD learn set, scored as the unseen-object
// literature scores OSD (UOIS overlap / boundary F, %75) with held-out folds:
// the options are chosen on four folds and scored on the fifth, so that the
// figures asserted here are not figures of options tuned on the same scenes.

#include <iostream>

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
  // Measured: 91.7 / 81.3 / 91.4, found and recall@5 94.6.
  EXPECT_GE(r.held_out.overlap_f, 0.91);
  EXPECT_GE(r.held_out.boundary_f, 0.80);
  EXPECT_GE(r.held_out.detected_075, 0.90);
  EXPECT_GE(r.held_out.found_mask, 0.93);
  EXPECT_GE(r.held_out.recall5_objects, 0.93);
}

}  // namespace
}  // namespace discern::objects_cv
