// File: tests/core/objects/object_cv.h
//
// k-fold cross-validation of the object segmentation's options (core/objects)
// over labelled scenes: each segmentation pipeline runs once per scene, then
// every configuration of a grid is scored on every scene (UOIS overlap and
// boundary F, %75; found by mask; recall@5 of the ranked OBJECT list). For each
// fold the configuration with the best mean objective on the other folds is
// chosen and scored on the held-out fold; the held-out scores, pooled, are the
// reported figures. Folds are stratified by category (scene i of a category
// goes to fold i mod k). The configuration chosen on all scenes is what the
// defaults should be; its score on those scenes is in-sample and not a result.
//
//   objects_cv [--folds=5] [--pipeline=structure_discovery|tabletop|hough]
//              [--grid="min_convexity=-0.1,0,0.1;above_min_m=0.008|probe_cells=4,2"]
//              [--tie-clutter=60] [--train-clutter=0] [--seed=1]
//
// A grid axis named "structure.<name>" is an option of structure discovery
// (structure::ListStructureOptions): every scene is segmented again for each
// of its values, so that the segmentation's own tuned numbers are held out
// like the object segmentation's.

#ifndef DISCERN_TESTS_CORE_OBJECTS_OBJECT_CV_H_
#define DISCERN_TESTS_CORE_OBJECTS_OBJECT_CV_H_

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "core/objects/object_segmentation.h"
#include "core/structure/structure.h"
#include "opencv2/core.hpp"

namespace discern::objects_cv {

enum class Segmenter { kStructureDiscovery, kTabletop, kHoughMeanShift };

struct CvScene {
  std::string name;
  std::string category;
  RgbdFrame frame;
  std::vector<Structure> structures;  // ranked
  cv::Mat labels;                     // scene segmentation, index
  cv::Mat truth;                      // CV_32SC1: 0 none, 1 table, >= 2 objects
  std::optional<Eigen::Vector4f> support;  // the plane pipelines' support
};

// Runs `segmenter` on (frame, truth) pairs; `structure_options` are structure
// discovery's.
absl::StatusOr<CvScene> Prepare(
    std::string name, std::string category, RgbdFrame frame, cv::Mat truth,
    Segmenter segmenter,
    const structure::StructureOptions& structure_options = {});

// `scene` segmented again by structure discovery with `options`.
absl::StatusOr<CvScene> Reprepare(const CvScene& scene,
                                  const structure::StructureOptions& options);

// The mOSD scenes of `dir` (learnN.pcd), prepared.
absl::StatusOr<std::vector<CvScene>> LoadMosd(const std::string& dir,
                                              Segmenter segmenter);

struct SceneScore {
  double overlap_f = 0, boundary_f = 0, detected_075 = 0;
  double overlap_p = 0, overlap_r = 0, boundary_p = 0, boundary_r = 0;
  int objects = 0, found_mask = 0, recall5_objects = 0, recall10 = 0;
  // Found (mask IoU >= 0.5) in the segmentation's own scene segmentation.
  int scene_found_mask = 0;
  double objects_ms = 0;
  // The selection objective: overlap F + boundary F + %75.
  double Objective() const { return overlap_f + boundary_f + detected_075; }
};

absl::StatusOr<SceneScore> Score(const CvScene& scene,
                                 const objects::ObjectOptions& options);

using Config = std::vector<std::pair<std::string, double>>;
std::string ConfigName(const Config& config);
// "a=1,2;b=3" -> the cartesian product; kInvalidArgument for an unknown name
// or a bad value.
absl::StatusOr<std::vector<Config>> ParseGrid(const std::string& spec);
// The object options of `config` (its "structure." entries aside).
absl::StatusOr<objects::ObjectOptions> Apply(const Config& config);
// The structure discovery options of `config`: its "structure.<name>" entries.
absl::StatusOr<structure::StructureOptions> ApplyStructure(
    const Config& config);
// The "structure." entries of `config` alone (empty: structure discovery's
// defaults).
Config StructurePart(const Config& config);

// Pooled scores: means over scenes of the rates, sums of the counts.
struct Pooled {
  int scenes = 0, objects = 0;
  double overlap_p = 0, overlap_r = 0, overlap_f = 0;
  double boundary_p = 0, boundary_r = 0, boundary_f = 0, detected_075 = 0;
  double found_mask = 0, recall5_objects = 0, recall10 = 0;  // over objects
  double scene_found_mask = 0;                               // over objects
  double median_objects_ms = 0;
};
Pooled Pool(const std::vector<const SceneScore*>& scores);

struct CvResult {
  int folds = 0;
  std::vector<Config> chosen;  // per fold, on the other folds
  Pooled held_out;             // every scene scored with its fold's choice
  std::map<std::string, Pooled> held_out_by_category;
  Config chosen_on_all;  // the recommended defaults
  Pooled in_sample;      // chosen_on_all on every scene (not a result)
  Pooled defaults;       // ObjectOptions{} on every scene
};

// `train_only` scenes (synthetic clutter: the learn set has none) are in
// every fold's selection set and never held out, so that the choice also has
// to hold in clutter; the figures reported for clutter come from other seeds.
// `tie_break` scenes decide only between configurations whose selection
// objective ties (options the selection scenes cannot judge), and only by a
// gain over the first of them larger than two standard errors of the paired
// per-scene differences; they are never held out either. Configurations with
// "structure." entries segment the scenes again (Reprepare); the scenes must
// then come from structure discovery.
absl::StatusOr<CvResult> CrossValidate(
    const std::vector<CvScene>& scenes, const std::vector<Config>& grid,
    int folds, absl::Span<const CvScene> train_only = {},
    absl::Span<const CvScene> tie_break = {});

// Staged grids: each stage's grid is applied over the configuration the
// earlier stages chose (its entries in place of theirs), and chosen from the
// same way, for every fold on that fold's selection scenes: a later stage
// costs at most (folds + 1) times its own size, not a product with the
// earlier stages.
absl::StatusOr<CvResult> CrossValidateStages(
    const std::vector<CvScene>& scenes,
    const std::vector<std::vector<Config>>& stages, int folds,
    absl::Span<const CvScene> train_only = {},
    absl::Span<const CvScene> tie_break = {});
// "a=1,2;b=3|c=4,5" -> one grid per stage (ParseGrid's syntax each; an empty
// stage is kInvalidArgument).
absl::StatusOr<std::vector<std::vector<Config>>> ParseStages(
    const std::string& spec);
// `base` with the entries of `over` in place of its own (or after them).
Config Merge(const Config& base, const Config& over);

std::string FormatPooled(const std::string& label, const Pooled& p);

}  // namespace discern::objects_cv

#endif  // DISCERN_TESTS_CORE_OBJECTS_OBJECT_CV_H_
