// The object segmentation on the mOSD learn set, scored as the unseen-object
// literature scores OSD (UOIS overlap / boundary F, %75) with held-out folds:
// the options are chosen on four folds and scored on the fifth, so that the
// figures asserted here are not figures of options tuned on the same scenes.

#include <cmath>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/synth/clutter_generator.h"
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

// Tie-break scenes decide only between configurations that tie on the
// selection scenes: the choice on all scenes is the best selection objective,
// then, among the tied, the first listed unless another beats it on the
// tie-break scenes by more than two standard errors.
TEST(ObjectsCrossValidation, TieBreakScenesDecideOnlyBetweenTiedChoices) {
  auto prepare = [](bool clutter, uint64_t seed) -> absl::StatusOr<CvScene> {
    absl::StatusOr<synth::SyntheticScene> sc =
        clutter ? synth::GenerateClutterScene({.seed = seed})
                : synth::GenerateScene({.seed = seed});
    if (!sc.ok()) return sc.status();
    return Prepare(absl::StrCat(clutter ? "clutter_" : "synthetic_", seed),
                   clutter ? "clutter" : "synthetic", sc->frame,
                   sc->instance_labels, Segmenter::kStructureDiscovery);
  };
  std::vector<CvScene> selection, tie_break;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    ASSERT_OK_AND_ASSIGN(CvScene s, prepare(false, seed));
    selection.push_back(std::move(s));
  }
  for (uint64_t seed = 1001; seed <= 1012; ++seed) {
    ASSERT_OK_AND_ASSIGN(CvScene s, prepare(true, seed));
    tie_break.push_back(std::move(s));
  }
  // min_convexity 2 joins nothing (the selection scenes score it lower); the
  // simple scenes have no second surface, so second_support ties on them,
  // and clutter's objects on a second surface decide it.
  ASSERT_OK_AND_ASSIGN(std::vector<Config> grid,
                       ParseGrid("min_convexity=2,0;second_support=0,1"));
  auto objectives =
      [&](const std::vector<CvScene>& set,
          const Config& c) -> absl::StatusOr<std::vector<double>> {
    DISCERN_ASSIGN_OR_RETURN(objects::ObjectOptions o, Apply(c));
    std::vector<double> out;
    for (const CvScene& s : set) {
      DISCERN_ASSIGN_OR_RETURN(SceneScore sc, Score(s, o));
      out.push_back(sc.Objective());
    }
    return out;
  };
  auto mean = [](const std::vector<double>& v) {
    double sum = 0;
    for (double x : v) sum += x;
    return sum / v.size();
  };
  std::vector<double> selection_mean;
  std::vector<std::vector<double>> tie;
  for (const Config& c : grid) {
    ASSERT_OK_AND_ASSIGN(std::vector<double> v, objectives(selection, c));
    ASSERT_OK_AND_ASSIGN(std::vector<double> t, objectives(tie_break, c));
    selection_mean.push_back(mean(v));
    tie.push_back(std::move(t));
  }
  size_t first_tied = 0;
  for (size_t c = 1; c < grid.size(); ++c)
    if (selection_mean[c] > selection_mean[first_tied] + 1e-12) first_tied = c;
  // A tied configuration replaces the first by a paired per-scene gain of
  // more than two standard errors.
  size_t want = first_tied;
  double want_gain = 0;
  for (size_t c = first_tied + 1; c < grid.size(); ++c) {
    if (std::abs(selection_mean[c] - selection_mean[first_tied]) > 1e-12)
      continue;
    std::vector<double> d;
    for (size_t i = 0; i < tie[c].size(); ++i)
      d.push_back(tie[c][i] - tie[first_tied][i]);
    const double m = mean(d);
    double var = 0;
    for (double x : d) var += (x - m) * (x - m);
    const double se = std::sqrt(var / (d.size() - 1) / d.size());
    if (m > 2 * se && m > want_gain) {
      want_gain = m;
      want = c;
    }
  }
  // The case the test is about: the best configurations tie on the selection
  // scenes, and the tie-break scenes pick one other than the first of them.
  ASSERT_NE(want, first_tied);
  ASSERT_OK_AND_ASSIGN(CvResult with,
                       CrossValidate(selection, grid, 2, {}, tie_break));
  EXPECT_EQ(ConfigName(with.chosen_on_all), ConfigName(grid[want]));
  ASSERT_OK_AND_ASSIGN(CvResult without, CrossValidate(selection, grid, 2));
  EXPECT_EQ(ConfigName(without.chosen_on_all), ConfigName(grid[first_tied]));
  // The same grid in two stages, the second over the first's choice, chooses
  // the same.
  ASSERT_OK_AND_ASSIGN(std::vector<std::vector<Config>> stages,
                       ParseStages("min_convexity=2,0|second_support=0,1"));
  ASSERT_EQ(stages.size(), 2u);
  ASSERT_OK_AND_ASSIGN(CvResult staged, CrossValidateStages(selection, stages,
                                                            2, {}, tie_break));
  EXPECT_EQ(ConfigName(staged.chosen_on_all), ConfigName(grid[want]));
  EXPECT_DOUBLE_EQ(staged.held_out.overlap_f, with.held_out.overlap_f);
  // Tie-break scenes that cannot tell the tied configurations apart (the
  // selection scenes themselves) leave the first.
  ASSERT_OK_AND_ASSIGN(CvResult same,
                       CrossValidate(selection, grid, 2, {}, selection));
  EXPECT_EQ(ConfigName(same.chosen_on_all), ConfigName(grid[first_tied]));
}

TEST(ObjectsCrossValidation, MergeOverridesAndAppends) {
  EXPECT_EQ(ConfigName(Merge({{"a", 1}, {"b", 2}}, {{"b", 3}, {"c", 4}})),
            "a=1,b=3,c=4");
  EXPECT_FALSE(ParseStages("min_convexity=0|no_such_option=1").ok());
  EXPECT_FALSE(ParseStages("min_convexity=0|").ok());
  EXPECT_FALSE(ParseStages("min_convexity=0||probe_cells=2").ok());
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
