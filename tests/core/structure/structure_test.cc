#include "core/structure/structure.h"

#include <set>
#include <string>

#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::structure {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

synth::SyntheticScene Scene(
    uint64_t seed, synth::SensorRig rig = synth::RegisteredKinectRig()) {
  absl::StatusOr<synth::SyntheticScene> s =
      synth::GenerateScene({.seed = seed, .sensors = rig});
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

double Feature(const Structure& s, const std::string& name) {
  for (const auto& [n, v] : s.features)
    if (n == name) return v;
  ADD_FAILURE() << "no feature " << name;
  return 0.0;
}

TEST(DiscoverStructures, OutputsAreConsistent) {
  const synth::SyntheticScene scene = Scene(11);
  ASSERT_OK_AND_ASSIGN(StructureResult r, DiscoverStructures(scene.frame));
  ASSERT_FALSE(r.structures.empty());
  EXPECT_EQ(r.scene_labels.type(), CV_32SC1);
  EXPECT_EQ(r.scene_labels.size(), scene.frame.color.size());
  for (size_t i = 0; i < r.structures.size(); ++i) {
    const Structure& s = r.structures[i];
    EXPECT_EQ(s.rank, static_cast<int>(i));
    // The diversified ranking: kept structures first, then demoted ones,
    // each group in score order.
    if (i > 0) {
      const Structure& prev = r.structures[i - 1];
      const bool demoted = Feature(s, "demoted") > 0;
      const bool prev_demoted = Feature(prev, "demoted") > 0;
      EXPECT_TRUE(demoted || !prev_demoted) << "kept after demoted at " << i;
      if (demoted == prev_demoted) {
        EXPECT_LE(s.score, prev.score);
        EXPECT_GT(Feature(s, "score_position"),
                  Feature(prev, "score_position"));
      }
    }
    // Demoted by overlap (1) or as a surface fragment (2): by a kept one
    // ranked above it; as covered (3): mostly inside kept ones.
    const double demotion = Feature(s, "demoted");
    if (demotion == 1 || demotion == 2) {
      EXPECT_GE(Feature(s, "demoted_by_rank"), 0);
      EXPECT_LT(Feature(s, "demoted_by_rank"), static_cast<double>(i));
    } else if (demotion == 3) {
      EXPECT_GT(Feature(s, "covered_fraction"), 0.9);
    }
    EXPECT_EQ(s.mask.rows, s.box.height());
    EXPECT_EQ(s.mask.cols, s.box.width());
    EXPECT_EQ(cv::countNonZero(s.mask), s.pixel_count);
    EXPECT_GT(s.point_count, 0);
    EXPECT_GT(s.centroid.z(), 0.3f);
    EXPECT_FALSE(s.features.empty());
  }
  // Scene labels point into the structures and only at pixels of their masks.
  for (int y = 0; y < r.scene_labels.rows; y += 7) {
    for (int x = 0; x < r.scene_labels.cols; x += 7) {
      const int l = r.scene_labels.at<int32_t>(y, x);
      if (l < 0) continue;
      ASSERT_LT(l, static_cast<int>(r.structures.size()));
      const Structure& s = r.structures[l];
      ASSERT_TRUE(x >= s.box.x_min && x <= s.box.x_max && y >= s.box.y_min &&
                  y <= s.box.y_max);
      EXPECT_EQ(s.mask.at<uint8_t>(y - s.box.y_min, x - s.box.x_min), 255);
    }
  }
  bool has_total = false;
  for (const StageTiming& t : r.timings)
    has_total |= t.stage == "total" && t.ms > 0.0;
  EXPECT_TRUE(has_total);
}

TEST(DiscoverStructures, PlainRankingIsTheScoreOrder) {
  const synth::SyntheticScene scene = Scene(11);
  StructureOptions plain;
  plain.diversify = 0;
  ASSERT_OK_AND_ASSIGN(StructureResult r,
                       DiscoverStructures(scene.frame, plain));
  ASSERT_GT(r.structures.size(), 1u);
  for (size_t i = 1; i < r.structures.size(); ++i) {
    EXPECT_LE(r.structures[i].score, r.structures[i - 1].score);
    EXPECT_EQ(Feature(r.structures[i], "demoted"), 0);
  }
}

// Which thread runs which threshold job (the image graph's helper takes image
// thresholds while PrepareFrame runs, as many as fit) and how RankRegionlets'
// and the assembly's tasks are shared out must not change the result: 1, 2
// and 3 threads give the same structures, scene labels and point labels, with
// both modalities, images only (the helper may take every job) and ranges
// only (the helper has none).
TEST(DiscoverStructures, SameResultForAnyThreadCount) {
  const synth::SyntheticScene scene = Scene(5);
  for (int modalities = 0; modalities < 3; ++modalities) {
    StructureOptions base;
    base.use_image = modalities != 2;
    base.use_range = modalities != 1;
    base.num_threads = 1;
    ASSERT_OK_AND_ASSIGN(StructureResult a,
                         DiscoverStructures(scene.frame, base));
    ASSERT_GT(a.structures.size(), 3u) << "modalities " << modalities;
    for (int threads : {2, 3}) {
      SCOPED_TRACE(::testing::Message()
                   << "modalities " << modalities << ", threads " << threads);
      StructureOptions o = base;
      o.num_threads = threads;
      ASSERT_OK_AND_ASSIGN(StructureResult b,
                           DiscoverStructures(scene.frame, o));
      ASSERT_EQ(a.structures.size(), b.structures.size());
      for (size_t i = 0; i < a.structures.size(); ++i) {
        EXPECT_EQ(a.structures[i].score, b.structures[i].score);
        EXPECT_EQ(a.structures[i].pixel_count, b.structures[i].pixel_count);
        EXPECT_EQ(a.structures[i].point_count, b.structures[i].point_count);
        EXPECT_EQ(a.structures[i].modality, b.structures[i].modality);
        EXPECT_EQ(a.structures[i].threshold_k, b.structures[i].threshold_k);
        ASSERT_EQ(a.structures[i].mask.size(), b.structures[i].mask.size());
        EXPECT_EQ(
            cv::countNonZero(a.structures[i].mask != b.structures[i].mask), 0);
      }
      EXPECT_EQ(cv::countNonZero(a.scene_labels != b.scene_labels), 0);
      EXPECT_EQ(a.point_labels, b.point_labels);
    }
  }
}

// A colour-only frame is analysed image-only without being told: image
// structures without points, no range features, no point labels; with the
// image segmentations off there is nothing to run.
TEST(DiscoverStructures, ColourOnlyFrameRunsImageOnly) {
  synth::SyntheticScene scene = Scene(2);
  RgbdFrame colour_only = scene.frame;
  colour_only.range_kind = RangeKind::kNone;
  colour_only.depth = cv::Mat();
  ASSERT_OK_AND_ASSIGN(StructureResult result, DiscoverStructures(colour_only));
  ASSERT_GT(result.structures.size(), 0u);
  EXPECT_TRUE(result.point_labels.empty());
  for (const Structure& s : result.structures) {
    EXPECT_EQ(s.modality, Modality::kImage);
    EXPECT_EQ(s.point_count, 0);
    std::set<std::string> names;
    for (const auto& [name, value] : s.features) names.insert(name);
    EXPECT_TRUE(names.count("appearance") && names.count("compactness") &&
                names.count("color_histogram"));
    for (const char* range :
         {"shape", "self_continuity", "verticality", "pair_continuity",
          "concavity", "projection", "alignment", "surface_compatibility",
          "plane_rms_m"})
      EXPECT_EQ(names.count(range), 0u) << range;
  }
  int owned = 0;
  for (int y = 0; y < result.scene_labels.rows; ++y)
    for (int x = 0; x < result.scene_labels.cols; ++x)
      owned += result.scene_labels.at<int32_t>(y, x) >= 0;
  EXPECT_GT(owned, result.scene_labels.total() / 2);
  StructureOptions range_only;
  range_only.use_image = 0;
  EXPECT_THAT(
      DiscoverStructures(colour_only, range_only),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("use_image")));
}

TEST(DiscoverStructures, RejectsBadOptionsAndFrames) {
  synth::SyntheticScene scene = Scene(2);
  StructureOptions o;
  o.merge_iou = 0.0;
  EXPECT_THAT(
      DiscoverStructures(scene.frame, o),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("merge_iou")));
  RgbdFrame broken = scene.frame;
  broken.color = cv::Mat();
  EXPECT_THAT(DiscoverStructures(broken),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("color")));
}

}  // namespace
}  // namespace discern::structure
