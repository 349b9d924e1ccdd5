// Tests of core/pipeline: composition of the stages on synthetic scenes,
// parameter overrides by name, top-N and output choices, cancellation between
// stages, and model registration through the store into the recognizer.

#include "core/pipeline/pipeline.h"

#include <set>

#include "absl/strings/str_cat.h"
#include "core/recognition/recognizer.h"
#include "core/store/model_store.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::pipeline {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

const synth::SyntheticScene& Scene() {
  static const synth::SyntheticScene* scene = [] {
    absl::StatusOr<synth::SyntheticScene> s =
        synth::GenerateScene({.seed = 3, .min_objects = 4, .max_objects = 5});
    return s.ok() ? new synth::SyntheticScene(*std::move(s)) : nullptr;
  }();
  return *scene;
}

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(&Scene(), nullptr);
    ASSERT_OK_AND_ASSIGN(store_, store::ModelStore::Open(":memory:"));
    ASSERT_OK_AND_ASSIGN(recognizer_, recognition::Recognizer::Create());
    ASSERT_OK_AND_ASSIGN(pipeline_,
                         Pipeline::Create(recognizer_.get(), store_.get()));
  }
  std::unique_ptr<store::ModelStore> store_;
  std::unique_ptr<recognition::Recognizer> recognizer_;
  std::unique_ptr<Pipeline> pipeline_;
};

TEST(PipelineOptions, RejectsUnknownParameterNamingTheKey) {
  PipelineOptions o;
  o.parameters = {{"tabletop.no_such_option", 1.0}};
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("tabletop.no_such_option")));
  o.parameters = {{"bogus", 1.0}};
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("\"bogus\"")));
  o.parameters = {{"structure.no_such_option", 1.0}};
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("structure.no_such_option")));
}

TEST(PipelineOptions, RejectsOutOfRangeValueNamingTheKey) {
  PipelineOptions o;
  o.parameters = {{"tabletop.cluster_tolerance_m", -1.0}};
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("tabletop.cluster_tolerance_m")));
  o.parameters = {{"recognition.ratio", 5.0}};
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("recognition.ratio")));
}

TEST(PipelineOptions, AcceptsDocumentedNames) {
  PipelineOptions o;
  o.parameters = {{"structure.image_k_min", 100.0},
                  {"tabletop.cluster_tolerance_m", 0.03},
                  {"hough_mean_shift.hough.max_planes", 2.0},
                  {"recognition.ratio", 0.7},
                  {"recognition.ratio_threshold", 0.75}};
  EXPECT_THAT(Validate(o), IsOk());
}

TEST(PipelineOptions, RejectsEmptyAndRepeatedPipelinesAndNegativeTopN) {
  EXPECT_THAT(
      Validate(PipelineOptions{.pipelines = {}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pipelines")));
  EXPECT_THAT(
      Validate(PipelineOptions{
          .pipelines = {PipelineKind::kTabletop, PipelineKind::kTabletop}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pipelines[1]")));
  EXPECT_THAT(Validate(PipelineOptions{.top_n = -1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("top_n")));
}

TEST(PipelineParameters, ListsEveryStagePrefixSortedByName) {
  const std::vector<ParameterInfo> params = Pipeline::Parameters();
  std::set<std::string> names;
  for (const ParameterInfo& p : params) names.insert(p.name);
  EXPECT_TRUE(names.count("structure.image_k_min"));
  EXPECT_TRUE(names.count("tabletop.cluster_tolerance_m"));
  EXPECT_TRUE(names.count("hough_mean_shift.hough.max_planes"));
  EXPECT_TRUE(names.count("recognition.ratio_threshold"));
  for (size_t i = 1; i < params.size(); ++i)
    EXPECT_LT(params[i - 1].name, params[i].name);
  for (const ParameterInfo& p : params) {
    PipelineOptions o;
    o.parameters = {{p.name, p.default_value}};
    EXPECT_THAT(Validate(o), IsOk())
        << p.name << " rejects its own default " << p.default_value;
  }
}

TEST_F(PipelineTest, TabletopThenHoughGroupsStructuresAndPlanesByPipeline) {
  ASSERT_OK_AND_ASSIGN(
      SceneResult r,
      pipeline_->Analyze(Scene().frame,
                         {.pipelines = {PipelineKind::kTabletop,
                                        PipelineKind::kHoughMeanShift},
                          .include_label_image = true}));
  ASSERT_EQ(r.structures.size(), r.structure_pipelines.size());
  ASSERT_EQ(r.planes.size(), r.plane_pipelines.size());
  ASSERT_FALSE(r.structures.empty());
  // Tabletop first, each group ranked 0, 1, 2, ...
  int expected_rank = 0;
  PipelineKind group = PipelineKind::kTabletop;
  bool saw_hough = false;
  for (size_t i = 0; i < r.structures.size(); ++i) {
    if (r.structure_pipelines[i] != group) {
      EXPECT_EQ(group, PipelineKind::kTabletop);
      group = r.structure_pipelines[i];
      expected_rank = 0;
    }
    saw_hough = saw_hough || group == PipelineKind::kHoughMeanShift;
    EXPECT_EQ(r.structures[i].rank, expected_rank++);
    EXPECT_FALSE(r.structures[i].mask.empty());
    EXPECT_EQ(r.structures[i].detection, -1);
  }
  EXPECT_TRUE(saw_hough);
  // At least one support plane from each plane pipeline.
  std::set<PipelineKind> with_support;
  for (size_t i = 0; i < r.planes.size(); ++i) {
    if (r.planes[i].role == PlaneRole::kSupport)
      with_support.insert(r.plane_pipelines[i]);
  }
  EXPECT_EQ(with_support.size(), 2u);
  // The label image is the first pipeline's, holding its ranks.
  ASSERT_EQ(r.labels.type(), CV_32SC1);
  EXPECT_EQ(r.labels.cols, Scene().frame.color.cols);
  double min_label = 0, max_label = 0;
  cv::minMaxLoc(r.labels, &min_label, &max_label);
  EXPECT_EQ(min_label, -1);
  EXPECT_GE(max_label, 0);
  EXPECT_EQ(r.frame_id, Scene().frame.frame_id);
  std::set<std::string> stages;
  for (const StageTiming& t : r.timings) stages.insert(t.stage);
  EXPECT_TRUE(stages.count("tabletop"));
  EXPECT_TRUE(stages.count("hough_mean_shift"));
  EXPECT_EQ(r.timings.back().stage, "total");
  EXPECT_TRUE(r.detections.empty());  // recognition is off without models
}

TEST_F(PipelineTest, StructureDiscoveryIsTheDefault) {
  ASSERT_OK_AND_ASSIGN(SceneResult r, pipeline_->Analyze(Scene().frame));
  ASSERT_FALSE(r.structures.empty());
  for (PipelineKind k : r.structure_pipelines)
    EXPECT_EQ(k, PipelineKind::kStructureDiscovery);
  EXPECT_FALSE(r.structures[0].features.empty());
  EXPECT_TRUE(r.labels.empty());  // not asked for
}

TEST_F(PipelineTest, TopNKeepsTheBestAndCutsTheLabelImage) {
  ASSERT_OK_AND_ASSIGN(SceneResult all, pipeline_->Analyze(Scene().frame));
  ASSERT_GE(all.structures.size(), 4u);
  ASSERT_OK_AND_ASSIGN(
      SceneResult top,
      pipeline_->Analyze(Scene().frame,
                         {.top_n = 3, .include_label_image = true}));
  ASSERT_EQ(top.structures.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(top.structures[i].rank, i);
    EXPECT_EQ(top.structures[i].pixel_count, all.structures[i].pixel_count);
    EXPECT_DOUBLE_EQ(top.structures[i].score, all.structures[i].score);
  }
  // Pixels owned by structures cut by top_n are unowned in the label image.
  double min_label = 0, max_label = 0;
  cv::minMaxLoc(top.labels, &min_label, &max_label);
  EXPECT_LE(max_label, 2);
  EXPECT_EQ(min_label, -1);
}

TEST_F(PipelineTest, EveryPipelineLeadsWithItsObjectsAndFillsTheirImage) {
  // Each pipeline's OBJECT structures come first (ranks 0 .. object_count-1),
  // the object image gives every object pixel to exactly the object whose mask
  // holds it, and the scene's objects are found (IoU >= 0.5) by structure
  // discovery.
  for (PipelineKind kind :
       {PipelineKind::kStructureDiscovery, PipelineKind::kTabletop,
        PipelineKind::kHoughMeanShift}) {
    ASSERT_OK_AND_ASSIGN(
        SceneResult r,
        pipeline_->Analyze(Scene().frame, {.pipelines = {kind},
                                           .include_object_image = true}));
    SCOPED_TRACE(PipelineName(kind));
    ASSERT_GT(r.object_count, 0);
    ASSERT_EQ(r.object_labels.type(), CV_32SC1);
    for (size_t i = 0; i < r.structures.size(); ++i) {
      const Structure& s = r.structures[i];
      EXPECT_EQ(s.role == StructureRole::kObject,
                static_cast<int>(i) < r.object_count)
          << "rank " << s.rank;
      if (s.role != StructureRole::kObject) continue;
      int own = 0;
      for (int y = s.box.y_min; y <= s.box.y_max; ++y)
        for (int x = s.box.x_min; x <= s.box.x_max; ++x)
          if (s.mask.at<uint8_t>(y - s.box.y_min, x - s.box.x_min) != 0) {
            EXPECT_EQ(r.object_labels.at<int32_t>(y, x), static_cast<int>(i));
            ++own;
          }
      EXPECT_EQ(own, cv::countNonZero(r.object_labels == static_cast<int>(i)));
    }
    bool has_support = false;
    for (const Structure& s : r.structures)
      has_support = has_support || s.role == StructureRole::kSupport ||
                    kind != PipelineKind::kStructureDiscovery;
    EXPECT_TRUE(has_support);  // the table, among structure discovery's
    if (kind != PipelineKind::kStructureDiscovery) continue;
    int found = 0;
    for (const synth::SceneObject& o : Scene().objects) {
      const cv::Mat truth = Scene().instance_labels == o.id;
      double best = 0.0;
      for (int i = 0; i < r.object_count; ++i) {
        const cv::Mat mine = r.object_labels == i;
        const double inter = cv::countNonZero(truth & mine);
        best = std::max(best, inter / cv::countNonZero(truth | mine));
      }
      found += best >= 0.5;
    }
    // Measured: 3 of the scene's 4 objects.
    EXPECT_GE(found, static_cast<int>(Scene().objects.size()) - 1);
  }
}

TEST_F(PipelineTest, RolesOptionKeepsOnlyThoseRolesObjectsFirst) {
  ASSERT_OK_AND_ASSIGN(SceneResult all, pipeline_->Analyze(Scene().frame));
  ASSERT_OK_AND_ASSIGN(
      SceneResult objects,
      pipeline_->Analyze(Scene().frame, {.roles = {StructureRole::kObject}}));
  ASSERT_EQ(static_cast<int>(objects.structures.size()), all.object_count);
  for (int i = 0; i < all.object_count; ++i) {
    EXPECT_EQ(objects.structures[i].role, StructureRole::kObject);
    EXPECT_EQ(objects.structures[i].pixel_count, all.structures[i].pixel_count);
  }
  ASSERT_OK_AND_ASSIGN(
      SceneResult surfaces,
      pipeline_->Analyze(
          Scene().frame,
          {.top_n = 2,
           .roles = {StructureRole::kSupport, StructureRole::kBackground}}));
  ASSERT_EQ(surfaces.structures.size(), 2u);  // roles first, then top_n
  for (const Structure& s : surfaces.structures)
    EXPECT_NE(s.role, StructureRole::kObject);
}

TEST_F(PipelineTest, ObjectParametersReachTheObjectStage) {
  // A minimum object size above every object's leaves none; an unknown
  // objects.* name is refused by name.
  ASSERT_OK_AND_ASSIGN(
      SceneResult r,
      pipeline_->Analyze(Scene().frame,
                         {.parameters = {{"objects.min_object_pixels", 1e6}}}));
  EXPECT_EQ(r.object_count, 0);
  EXPECT_THAT(
      pipeline_->Analyze(Scene().frame, {.parameters = {{"objects.bogus", 1}}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("objects.bogus")));
}

TEST_F(PipelineTest, OutputChoicesDropMasksAndFeatures) {
  ASSERT_OK_AND_ASSIGN(
      SceneResult r,
      pipeline_->Analyze(Scene().frame, {.pipelines = {PipelineKind::kTabletop},
                                         .include_masks = false,
                                         .include_features = false}));
  ASSERT_FALSE(r.structures.empty());
  for (const Structure& s : r.structures) {
    EXPECT_TRUE(s.mask.empty());
    EXPECT_TRUE(s.features.empty());
    EXPECT_GT(s.pixel_count, 0);
  }
}

TEST_F(PipelineTest, ParameterOverrideReachesTheStage) {
  // No cluster can have 10^8 pixels in a 640x480 image: the override must empty
  // the result.
  PipelineOptions o{.pipelines = {PipelineKind::kTabletop}};
  o.parameters = {{"tabletop.min_cluster_pixels", 1e8}};
  ASSERT_OK_AND_ASSIGN(SceneResult r, pipeline_->Analyze(Scene().frame, o));
  EXPECT_TRUE(r.structures.empty());
  EXPECT_FALSE(r.planes.empty());
}

TEST_F(PipelineTest, CancelledTokenStopsBeforeTheFirstStage) {
  CancelToken token;
  token.Cancel();
  EXPECT_THAT(
      pipeline_->Analyze(Scene().frame, {}, &token),
      StatusIs(absl::StatusCode::kCancelled, HasSubstr("structure_discovery")));
}

TEST_F(PipelineTest, PassedDeadlineGivesDeadlineExceeded) {
  CancelToken token(absl::Now() - absl::Milliseconds(1));
  EXPECT_THAT(
      pipeline_->Analyze(Scene().frame,
                         {.pipelines = {PipelineKind::kTabletop}}, &token),
      StatusIs(absl::StatusCode::kDeadlineExceeded, HasSubstr("tabletop")));
}

// The scoring features computed from range points; on a colour-only frame
// they are absent from a structure's features (not zero).
bool IsRangeFeature(const std::string& name) {
  static const std::set<std::string> kRange = {
      "shape",           "self_continuity",
      "verticality",     "sub_self_continuity",
      "sub_verticality", "pair_continuity",
      "concavity",       "projection",
      "alignment",       "surface_compatibility",
      "plane_rms_m"};
  return kRange.count(name) > 0;
}

RgbdFrame ColourOnly(const RgbdFrame& frame) {
  RgbdFrame colour_only = frame;
  colour_only.range_kind = RangeKind::kNone;
  colour_only.depth = cv::Mat();
  return colour_only;
}

// Structure discovery runs image-only on a colour-only frame with the default
// options: structures from the image segmentations with only the 2D cues,
// every role UNKNOWN (no support plane) and a warning saying why.
TEST_F(PipelineTest, ColourOnlyFrameIsAnalysedImageOnly) {
  ASSERT_OK_AND_ASSIGN(SceneResult with_range,
                       pipeline_->Analyze(Scene().frame));
  ASSERT_GT(with_range.object_count, 0);
  ASSERT_OK_AND_ASSIGN(SceneResult scene,
                       pipeline_->Analyze(ColourOnly(Scene().frame)));
  printf("colour-only: %zu structures (with range: %zu)\n",
         scene.structures.size(), with_range.structures.size());
  ASSERT_GT(scene.structures.size(), 0u);
  EXPECT_EQ(scene.object_count, 0);
  int with_appearance = 0;
  for (const Structure& s : scene.structures) {
    EXPECT_EQ(s.modality, Modality::kImage);
    EXPECT_EQ(s.role, StructureRole::kUnknown);
    EXPECT_EQ(s.point_count, 0);
    EXPECT_GT(s.pixel_count, 0);
    for (const auto& [name, value] : s.features) {
      EXPECT_FALSE(IsRangeFeature(name)) << name << " on a colour-only frame";
      with_appearance += name == "appearance";
    }
  }
  EXPECT_EQ(with_appearance, static_cast<int>(scene.structures.size()));
  // With range data the same features are there.
  bool range_features = false;
  for (const Structure& s : with_range.structures)
    for (const auto& [name, value] : s.features)
      range_features |= IsRangeFeature(name);
  EXPECT_TRUE(range_features);
  bool warned = false;
  for (const std::string& w : scene.warnings)
    warned |= w.find("objects: the frame has no range data") == 0;
  EXPECT_TRUE(warned) << "no objects warning";
  for (const std::string& w : with_range.warnings)
    EXPECT_EQ(w.find("objects:"), std::string::npos) << w;
}

TEST_F(PipelineTest, ColourOnlyFrameIsAFailedPreconditionForRangePipelines) {
  const RgbdFrame frame = ColourOnly(Scene().frame);
  for (PipelineKind kind :
       {PipelineKind::kTabletop, PipelineKind::kHoughMeanShift}) {
    EXPECT_THAT(
        pipeline_->Analyze(frame, {.pipelines = {kind}}),
        StatusIs(absl::StatusCode::kFailedPrecondition,
                 HasSubstr(absl::StrCat("frame.range: ", PipelineName(kind),
                                        " needs range data"))));
  }
  // Named even after a pipeline that runs on it.
  EXPECT_THAT(pipeline_->Analyze(
                  frame, {.pipelines = {PipelineKind::kStructureDiscovery,
                                        PipelineKind::kHoughMeanShift}}),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("hough_mean_shift needs range data")));
  // Structure discovery with the image segmentations off has nothing left.
  EXPECT_THAT(
      pipeline_->Analyze(frame, {.parameters = {{"structure.use_image", 0}}}),
      StatusIs(absl::StatusCode::kFailedPrecondition,
               HasSubstr("frame.range: structure_discovery with "
                         "structure.use_image = 0 needs range data")));
}

RgbdFrame RangeOnly(const RgbdFrame& frame) {
  RgbdFrame range_only = frame;
  EXPECT_OK(SetRangeOnlyColorGrid(range_only));
  return range_only;
}

// A frame without a colour image (SetRangeOnlyColorGrid: the range camera's
// grid with a black placeholder) is analysed by every pipeline: structure
// discovery range-only (range segmentations, no colour cue), the plane
// pipelines as with colour, the objects on the range camera's grid; by
// default it is not searched for registered objects, and asking for
// recognition is a FAILED_PRECONDITION naming frame.color.
TEST_F(PipelineTest, RangeOnlyFrameIsAnalysedByEveryPipeline) {
  const RgbdFrame frame = RangeOnly(Scene().frame);
  ASSERT_FALSE(frame.has_color);
  auto objects = [](const SceneResult& r) {
    int n = 0;
    for (const Structure& s : r.structures)
      n += s.role == StructureRole::kObject;
    return n;
  };
  for (PipelineKind kind :
       {PipelineKind::kStructureDiscovery, PipelineKind::kTabletop,
        PipelineKind::kHoughMeanShift}) {
    const PipelineOptions options{.pipelines = {kind}};
    ASSERT_OK_AND_ASSIGN(SceneResult with_color,
                         pipeline_->Analyze(Scene().frame, options));
    ASSERT_OK_AND_ASSIGN(SceneResult scene, pipeline_->Analyze(frame, options));
    printf("range-only %s: %zu structures, %d objects (with colour %zu, %d)\n",
           PipelineName(kind), scene.structures.size(), objects(scene),
           with_color.structures.size(), objects(with_color));
    EXPECT_GT(objects(scene), 0) << PipelineName(kind);
    for (const Structure& s : scene.structures) {
      EXPECT_NE(s.modality, Modality::kImage) << PipelineName(kind);
      for (const auto& [name, value] : s.features)
        EXPECT_NE(name, "color_histogram") << "colour cue, range-only frame";
    }
    // The plane pipelines read range data only: the same objects either way.
    if (kind != PipelineKind::kStructureDiscovery)
      EXPECT_EQ(objects(scene), objects(with_color)) << PipelineName(kind);
  }
  EXPECT_THAT(
      pipeline_->Analyze(frame, {.recognition = true}),
      StatusIs(absl::StatusCode::kFailedPrecondition,
               HasSubstr("frame.color: recognition needs a colour image")));
  EXPECT_THAT(
      pipeline_->Analyze(frame, {.parameters = {{"structure.use_range", 0}}}),
      StatusIs(absl::StatusCode::kFailedPrecondition,
               HasSubstr("frame.color: structure_discovery with "
                         "structure.use_range = 0 needs a colour image")));
}

TEST(PipelineNeeds, ListsTheInputsOfEachPipeline) {
  EXPECT_EQ(PipelineNeeds(PipelineKind::kStructureDiscovery),
            std::vector<std::string>{"color|range"});
  EXPECT_EQ(PipelineNeeds(PipelineKind::kTabletop),
            (std::vector<std::string>{"range"}));
  EXPECT_EQ(PipelineNeeds(PipelineKind::kHoughMeanShift),
            (std::vector<std::string>{"range"}));
  EXPECT_THAT(CheckFrameInputs({}, false), IsOk());
  EXPECT_THAT(CheckFrameInputs({.pipelines = {PipelineKind::kTabletop}}, true),
              IsOk());
}

TEST(PipelineWithoutStore, RecognitionAndModelsNeedAStore) {
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<Pipeline> p,
                       Pipeline::Create(nullptr, nullptr));
  EXPECT_THAT(
      p->Analyze(Scene().frame,
                 {.pipelines = {PipelineKind::kTabletop}, .recognition = true}),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("recognizer")));
  EXPECT_EQ(p->ListObjects().status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(p->ModelCount(), 0);
}

TEST_F(PipelineTest, RegisteredStructureIsRecognisedAndAttachedToItsStructure) {
  // Register the best tabletop cluster of the scene as an object, then analyse
  // the same frame again: the detection must come back attached to a structure,
  // and the structure carries it.
  const PipelineOptions tabletop{.pipelines = {PipelineKind::kTabletop}};
  // The first (seed, rank) whose tabletop cluster is textured enough for a SIFT
  // model (8 keypoints to be registered; 20 kept here, since the synthetic
  // checker and stripe textures repeat and the ratio test leaves fewer than
  // the 10 inliers a detection needs of a model with 18 or 19).
  synth::SyntheticScene scene;
  absl::StatusOr<recognition::ObjectModel> registered =
      absl::NotFoundError("no textured structure");
  for (uint64_t seed = 1; seed <= 8 && !registered.ok(); ++seed) {
    ASSERT_OK_AND_ASSIGN(scene, synth::GenerateScene({.seed = seed}));
    for (int rank = 0; rank < 3 && !registered.ok(); ++rank) {
      registered =
          pipeline_->RegisterStructure("thing", scene.frame, tabletop, rank);
      if (registered.ok() && registered->views[0].keypoints.size() < 20) {
        ASSERT_OK(pipeline_->DeleteObject(registered->id));
        registered = absl::NotFoundError("too few keypoints");
      }
    }
  }
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel model, std::move(registered));
  EXPECT_GT(model.id, 0);
  EXPECT_EQ(pipeline_->ModelCount(), 1);
  ASSERT_OK_AND_ASSIGN(std::vector<store::ModelSummary> listed,
                       pipeline_->ListObjects());
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].label, "thing");

  ASSERT_OK_AND_ASSIGN(
      SceneResult r,
      pipeline_->Analyze(scene.frame,
                         tabletop));  // recognition on by default
  ASSERT_FALSE(r.detections.empty());
  EXPECT_EQ(r.detections[0].label, "thing");
  const int s = r.detections[0].structure;
  ASSERT_GE(s, 0);
  EXPECT_EQ(r.structures[s].detection, 0);
  bool timed = false;
  for (const StageTiming& t : r.timings)
    timed = timed || t.stage == "recognition";
  EXPECT_TRUE(timed);

  EXPECT_THAT(pipeline_->DeleteObject(model.id), IsOk());
  EXPECT_EQ(pipeline_->ModelCount(), 0);
  EXPECT_EQ(pipeline_->DeleteObject(model.id).code(),
            absl::StatusCode::kNotFound);
}

TEST_F(PipelineTest, RegisterStructureRejectsARankBeyondTheStructures) {
  EXPECT_THAT(
      pipeline_->RegisterStructure(
          "x", Scene().frame, {.pipelines = {PipelineKind::kTabletop}}, 999),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("structure_rank")));
}

}  // namespace
}  // namespace discern::pipeline
