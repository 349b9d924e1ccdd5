// Both plane pipelines on seeded synthetic scenes (core/synth) with exact
// ground truth: the table plane, every object's mask, the wall as the Hough
// pipeline's second plane, the paper's time-of-flight set-up end to end,
// determinism and the fields of the returned structures.

#include <cmath>
#include <string>

#include "core/eval/metrics.h"
#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::planes {
namespace {

// Scenes where every object stands apart on the table (no touching, no
// stacking), so that "every object found" is a fair demand of both pipelines.
synth::SyntheticScene SeparateObjectsScene(
    uint64_t seed, synth::SensorRig rig = synth::RegisteredKinectRig()) {
  synth::SceneOptions options{.seed = seed};
  options.sensors = rig;
  options.touching_probability = 0.0;
  options.stacking_probability = 0.0;
  absl::StatusOr<synth::SyntheticScene> scene = synth::GenerateScene(options);
  EXPECT_TRUE(scene.ok()) << scene.status();
  return scene.ok() ? *std::move(scene) : synth::SyntheticScene{};
}

const synth::ScenePlane& NamedPlane(const synth::SyntheticScene& scene,
                                    const std::string& name) {
  for (const synth::ScenePlane& p : scene.planes) {
    if (p.name == name) return p;
  }
  static const synth::ScenePlane kNone;
  return kNone;
}

double AngleDeg(const Eigen::Vector4f& a, const Eigen::Vector4d& b) {
  const double c =
      a.head<3>().cast<double>().normalized().dot(b.head<3>().normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

const Plane* Support(const PlaneSegmentation& seg) {
  for (const Plane& p : seg.planes) {
    if (p.role == PlaneRole::kSupport) return &p;
  }
  return nullptr;
}

eval::FrameEvaluation Evaluate(const synth::SyntheticScene& scene,
                               const PlaneSegmentation& seg) {
  absl::StatusOr<eval::FrameEvaluation> e = eval::EvaluateFrame(
      {.object_labels = scene.instance_labels}, seg.clusters, seg.labels);
  EXPECT_TRUE(e.ok()) << e.status();
  return e.ok() ? *e : eval::FrameEvaluation{};
}

class PipelinesOnSyntheticScenes : public ::testing::TestWithParam<uint64_t> {};

TEST_P(PipelinesOnSyntheticScenes,
       HoughFindsTableWithinTwoDegreesTheWallSecondAndEveryObject) {
  const synth::SyntheticScene scene = SeparateObjectsScene(GetParam());
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation seg,
                       SegmentHoughMeanShift(scene.frame));
  ASSERT_GE(seg.planes.size(), 2u);
  const Plane* support = Support(seg);
  ASSERT_NE(support, nullptr);
  EXPECT_LT(
      AngleDeg(support->coefficients, NamedPlane(scene, "table").coefficients),
      2.0);
  EXPECT_NEAR(support->coefficients[3],
              NamedPlane(scene, "table").coefficients[3], 0.01);
  // The paper's "second major plane": the wall, removed as background.
  EXPECT_EQ(seg.planes[1].role, PlaneRole::kBackground);
  EXPECT_LT(AngleDeg(seg.planes[1].coefficients,
                     NamedPlane(scene, "wall").coefficients),
            2.0);
  EXPECT_NEAR(seg.planes[1].coefficients[3],
              NamedPlane(scene, "wall").coefficients[3], 0.02);
  const eval::FrameEvaluation e = Evaluate(scene, seg);
  EXPECT_EQ(e.found_mask, static_cast<int>(scene.objects.size()));
  for (const eval::ObjectEvaluation& o : e.objects)
    EXPECT_GE(o.segmentation_mask_iou, 0.5) << "object " << o.id;
}

TEST_P(PipelinesOnSyntheticScenes,
       TabletopFindsTableWithinTwoDegreesAndEveryObject) {
  const synth::SyntheticScene scene = SeparateObjectsScene(GetParam());
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation seg, SegmentTabletop(scene.frame));
  ASSERT_FALSE(seg.planes.empty());
  ASSERT_EQ(seg.planes[0].role, PlaneRole::kSupport);
  EXPECT_LT(AngleDeg(seg.planes[0].coefficients,
                     NamedPlane(scene, "table").coefficients),
            2.0);
  const eval::FrameEvaluation e = Evaluate(scene, seg);
  EXPECT_EQ(e.found_mask, static_cast<int>(scene.objects.size()));
  for (const eval::ObjectEvaluation& o : e.objects)
    EXPECT_GE(o.segmentation_mask_iou, 0.5) << "object " << o.id;
}

INSTANTIATE_TEST_SUITE_P(Seeds, PipelinesOnSyntheticScenes,
                         ::testing::Values(1, 2, 3, 4));

TEST(HoughMeanShiftTimeOfFlight,
     PaperSetUpUpsamplesIntoTheColourCameraEndToEnd) {
  // 176x144 ToF depth beside a 1360x1024 colour camera with R,t: up-sampled by
  // linear interpolation, planes and clusters in the colour camera, labels and
  // masks in the colour image.
  int found = 0, objects = 0;
  for (uint64_t seed : {1, 2, 3}) {
    const synth::SyntheticScene scene =
        SeparateObjectsScene(seed, synth::TimeOfFlightRig());
    ASSERT_EQ(scene.frame.depth.cols, 176);
    ASSERT_OK_AND_ASSIGN(PlaneSegmentation seg,
                         SegmentHoughMeanShift(scene.frame));
    EXPECT_EQ(seg.labels.cols, 1360);
    EXPECT_EQ(seg.labels.rows, 1024);
    const Plane* support = Support(seg);
    ASSERT_NE(support, nullptr);
    EXPECT_LT(AngleDeg(support->coefficients,
                       NamedPlane(scene, "table").coefficients),
              2.0)
        << "seed " << seed;
    // Up-sampling gives about one point per covered colour pixel: far more than
    // the 25344 range pixels.
    EXPECT_GT(support->inlier_count, 200000);
    const eval::FrameEvaluation e = Evaluate(scene, seg);
    found += e.found_mask;
    objects += static_cast<int>(e.objects.size());
  }
  // Measured: 10 of 12 (the sparse, noisier ToF data splits two textured
  // objects).
  EXPECT_GE(found, 9) << "of " << objects;
}

TEST(TabletopThirdResolution, PaintsLowResolutionRangeIntoColourImageMasks) {
  // Depth at a third of the colour resolution: every range point owns a disc of
  // colour pixels.
  const synth::SyntheticScene scene =
      SeparateObjectsScene(2, synth::ThirdResolutionRig());
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation seg, SegmentTabletop(scene.frame));
  EXPECT_EQ(seg.labels.size(), scene.instance_labels.size());
  const eval::FrameEvaluation e = Evaluate(scene, seg);
  EXPECT_EQ(e.found_mask, static_cast<int>(scene.objects.size()));
}

TEST(PlanePipelines, SameInputAndSeedGiveTheSameResult) {
  const synth::SyntheticScene scene = SeparateObjectsScene(3);
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation a, SegmentHoughMeanShift(scene.frame));
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation b, SegmentHoughMeanShift(scene.frame));
  EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0);
  ASSERT_EQ(a.planes.size(), b.planes.size());
  EXPECT_EQ(a.planes[0].coefficients, b.planes[0].coefficients);
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation c, SegmentTabletop(scene.frame));
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation d, SegmentTabletop(scene.frame));
  EXPECT_EQ(cv::countNonZero(c.labels != d.labels), 0);
  // Another seed draws other vote and mean-shift samples but finds the same
  // table.
  HoughMeanShiftOptions other;
  other.hough.seed = 99;
  ASSERT_OK_AND_ASSIGN(PlaneSegmentation e,
                       SegmentHoughMeanShift(scene.frame, other));
  EXPECT_LT(AngleDeg(e.planes[0].coefficients,
                     a.planes[0].coefficients.cast<double>()),
            0.5);
}

TEST(PlanePipelines, ClustersAreRankedStructuresConsistentWithTheLabelImage) {
  const synth::SyntheticScene scene = SeparateObjectsScene(4);
  for (int which = 0; which < 2; ++which) {
    ASSERT_OK_AND_ASSIGN(PlaneSegmentation seg,
                         which == 0 ? SegmentHoughMeanShift(scene.frame)
                                    : SegmentTabletop(scene.frame));
    ASSERT_FALSE(seg.clusters.empty());
    EXPECT_FALSE(seg.timings.empty());
    const Plane* support = Support(seg);
    ASSERT_NE(support, nullptr);
    EXPECT_GE(support->outline.size(), 3u);
    for (size_t r = 0; r < seg.clusters.size(); ++r) {
      const Structure& s = seg.clusters[r];
      SCOPED_TRACE(::testing::Message()
                   << "pipeline " << which << " rank " << r);
      EXPECT_EQ(s.rank, static_cast<int>(r));
      EXPECT_EQ(s.modality,
                which == 0 ? Modality::kHoughMeanShift : Modality::kTabletop);
      if (r > 0) EXPECT_LE(s.pixel_count, seg.clusters[r - 1].pixel_count);
      EXPECT_DOUBLE_EQ(s.score, std::log(static_cast<double>(s.pixel_count)));
      ASSERT_EQ(s.mask.cols, s.box.width());
      ASSERT_EQ(s.mask.rows, s.box.height());
      EXPECT_EQ(cv::countNonZero(s.mask), s.pixel_count);
      EXPECT_EQ(cv::countNonZero(seg.labels == static_cast<int>(r)),
                s.pixel_count);
      // Objects stand on the table: the centroid is above it, the box has a
      // size.
      const float height = support->coefficients.head<3>().dot(s.centroid) +
                           support->coefficients[3];
      EXPECT_GT(height, 0.01f);
      EXPECT_LT(height, 0.5f);
      EXPECT_GT(s.box3d.extent[0], 0.02f);
      EXPECT_GE(s.box3d.extent[0], s.box3d.extent[1]);
      EXPECT_GT(s.point_count, 0);
    }
  }
}

}  // namespace
}  // namespace discern::planes
