// File: tests/core/objects/object_cv.cc

#include "tests/core/objects/object_cv.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string_view>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/common/parallel.h"
#include "core/common/status_macros.h"
#include "core/eval/metrics.h"
#include "core/eval/uois_metrics.h"
#include "core/io/mosd.h"
#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#include "core/structure/structure.h"
#include "core/structure/structure_options.h"

namespace discern::objects_cv {

namespace {

constexpr std::string_view kStructurePrefix = "structure.";
// Mean objectives this close are a tie (the same scores summed in the same
// order are equal; the tolerance only absorbs rounding).
constexpr double kTieTolerance = 1e-12;

// The mean of a[i] - b[i] when it exceeds two standard errors of those
// differences, else 0.
double SignificantGain(const std::vector<double>& a,
                       const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  if (n < 2) return 0;
  double mean = 0;
  for (size_t i = 0; i < n; ++i) mean += a[i] - b[i];
  mean /= n;
  double var = 0;
  for (size_t i = 0; i < n; ++i)
    var += (a[i] - b[i] - mean) * (a[i] - b[i] - mean);
  var /= n - 1;
  return mean > 2 * std::sqrt(var / n) ? mean : 0;
}

bool IsStructureKey(std::string_view key) {
  return key.substr(0, kStructurePrefix.size()) == kStructurePrefix;
}

}  // namespace

absl::StatusOr<CvScene> Prepare(
    std::string name, std::string category, RgbdFrame frame, cv::Mat truth,
    Segmenter segmenter, const structure::StructureOptions& structure_options) {
  CvScene s{.name = std::move(name),
            .category = std::move(category),
            .frame = std::move(frame),
            .structures = {},
            .labels = {},
            .truth = std::move(truth),
            .support = std::nullopt};
  if (segmenter == Segmenter::kStructureDiscovery) {
    DISCERN_ASSIGN_OR_RETURN(
        structure::StructureResult r,
        structure::DiscoverStructures(s.frame, structure_options));
    s.structures = std::move(r.structures);
    s.labels = std::move(r.scene_labels);
  } else {
    DISCERN_ASSIGN_OR_RETURN(planes::PlaneSegmentation r,
                             segmenter == Segmenter::kTabletop
                                 ? planes::SegmentTabletop(s.frame)
                                 : planes::SegmentHoughMeanShift(s.frame));
    s.structures = std::move(r.clusters);
    s.labels = std::move(r.labels);
    for (const Plane& p : r.planes)
      if (p.role == PlaneRole::kSupport) s.support = p.coefficients;
  }
  return s;
}

absl::StatusOr<CvScene> Reprepare(const CvScene& scene,
                                  const structure::StructureOptions& options) {
  if (scene.support.has_value())
    return absl::InvalidArgumentError(
        absl::StrCat(scene.name,
                     ": structure options apply to structure discovery's "
                     "scenes, not a plane pipeline's"));
  return Prepare(scene.name, scene.category, scene.frame, scene.truth,
                 Segmenter::kStructureDiscovery, options);
}

absl::StatusOr<std::vector<CvScene>> LoadMosd(const std::string& dir,
                                              Segmenter segmenter) {
  std::vector<CvScene> out;
  for (const std::string& path : io::ListMosdScenes(dir)) {
    DISCERN_ASSIGN_OR_RETURN(io::MosdScene m, io::ReadMosdScene(path));
    DISCERN_ASSIGN_OR_RETURN(
        CvScene s, Prepare(absl::StrCat("learn", m.index), m.category,
                           std::move(m.frame), m.object_labels, segmenter));
    out.push_back(std::move(s));
  }
  return out;
}

absl::StatusOr<SceneScore> Score(const CvScene& scene,
                                 const objects::ObjectOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(
      objects::ObjectSegmentation seg,
      objects::SegmentObjects(scene.frame, scene.structures, scene.labels,
                              options, scene.support));
  SceneScore out;
  for (const StageTiming& t : seg.timings)
    if (t.stage == "objects") out.objects_ms = t.ms;
  cv::Mat objects16(seg.object_labels.size(), CV_32SC1);
  seg.object_labels.convertTo(objects16, CV_32SC1, 1.0, 1.0);  // 1 + index
  DISCERN_ASSIGN_OR_RETURN(eval::UoisMetrics u,
                           eval::EvaluateUois(scene.truth, objects16));
  out.overlap_p = u.overlap_precision;
  out.overlap_r = u.overlap_recall;
  out.overlap_f = u.overlap_f;
  out.boundary_p = u.boundary_precision;
  out.boundary_r = u.boundary_recall;
  out.boundary_f = u.boundary_f;
  out.detected_075 = u.objects_detected_075;
  const eval::GroundTruth gt{.object_labels = scene.truth};
  std::vector<Structure> object_list;
  for (const Structure& s : seg.structures)
    if (s.role == StructureRole::kObject) object_list.push_back(s);
  DISCERN_ASSIGN_OR_RETURN(
      eval::FrameEvaluation objects_eval,
      eval::EvaluateFrame(gt, object_list, seg.object_labels));
  DISCERN_ASSIGN_OR_RETURN(eval::FrameEvaluation ranked_eval,
                           eval::EvaluateFrame(gt, seg.structures, cv::Mat()));
  out.objects = static_cast<int>(objects_eval.objects.size());
  out.found_mask = objects_eval.found_mask;
  out.recall5_objects = objects_eval.recall_hits_mask[1];  // K = 5
  out.recall10 = ranked_eval.recall_hits_mask[2];          // K = 10
  if (!scene.labels.empty()) {
    DISCERN_ASSIGN_OR_RETURN(
        eval::FrameEvaluation scene_eval,
        eval::EvaluateFrame(gt, scene.structures, scene.labels));
    out.scene_found_mask = scene_eval.found_mask;
  }
  return out;
}

std::string ConfigName(const Config& config) {
  if (config.empty()) return "(defaults)";
  std::string out;
  for (const auto& [k, v] : config)
    absl::StrAppend(&out, out.empty() ? "" : ",", k, "=", v);
  return out;
}

absl::StatusOr<std::vector<Config>> ParseGrid(const std::string& spec) {
  std::vector<Config> grid = {{}};
  for (absl::string_view axis : absl::StrSplit(spec, ';', absl::SkipEmpty())) {
    const std::vector<std::string> kv = absl::StrSplit(axis, '=');
    if (kv.size() != 2)
      return absl::InvalidArgumentError(
          absl::StrCat("grid: \"", std::string(axis), "\" is not name=v1,v2"));
    std::vector<Config> next;
    for (absl::string_view v : absl::StrSplit(kv[1], ',')) {
      double value = 0;
      if (!absl::SimpleAtod(v, &value))
        return absl::InvalidArgumentError(absl::StrCat(
            "grid: ", kv[0], ": \"", std::string(v), "\" is not a number"));
      if (IsStructureKey(kv[0])) {
        structure::StructureOptions probe;
        DISCERN_RETURN_IF_ERROR(structure::SetStructureOption(
            probe, kv[0].substr(kStructurePrefix.size()), value));
      } else {
        objects::ObjectOptions probe;
        DISCERN_RETURN_IF_ERROR(objects::SetObjectOption(probe, kv[0], value));
      }
      for (const Config& c : grid) {
        Config d = c;
        d.emplace_back(kv[0], value);
        next.push_back(std::move(d));
      }
    }
    grid = std::move(next);
  }
  return grid;
}

absl::StatusOr<objects::ObjectOptions> Apply(const Config& config) {
  objects::ObjectOptions o;
  for (const auto& [k, v] : config)
    if (!IsStructureKey(k))
      DISCERN_RETURN_IF_ERROR(objects::SetObjectOption(o, k, v));
  return o;
}

absl::StatusOr<structure::StructureOptions> ApplyStructure(
    const Config& config) {
  structure::StructureOptions o;
  for (const auto& [k, v] : config)
    if (IsStructureKey(k))
      DISCERN_RETURN_IF_ERROR(structure::SetStructureOption(
          o, std::string_view(k).substr(kStructurePrefix.size()), v));
  return o;
}

Config StructurePart(const Config& config) {
  Config out;
  for (const auto& entry : config)
    if (IsStructureKey(entry.first)) out.push_back(entry);
  return out;
}

Pooled Pool(const std::vector<const SceneScore*>& scores) {
  Pooled p;
  std::vector<double> ms;
  int found = 0, r5 = 0, r10 = 0, scene_found = 0;
  for (const SceneScore* s : scores) {
    ++p.scenes;
    p.objects += s->objects;
    p.overlap_p += s->overlap_p;
    p.overlap_r += s->overlap_r;
    p.overlap_f += s->overlap_f;
    p.boundary_p += s->boundary_p;
    p.boundary_r += s->boundary_r;
    p.boundary_f += s->boundary_f;
    p.detected_075 += s->detected_075;
    found += s->found_mask;
    r5 += s->recall5_objects;
    r10 += s->recall10;
    scene_found += s->scene_found_mask;
    ms.push_back(s->objects_ms);
  }
  if (p.scenes > 0) {
    for (double* v : {&p.overlap_p, &p.overlap_r, &p.overlap_f, &p.boundary_p,
                      &p.boundary_r, &p.boundary_f, &p.detected_075})
      *v /= p.scenes;
    std::sort(ms.begin(), ms.end());
    p.median_objects_ms =
        ms.size() % 2 == 1 ? ms[ms.size() / 2]
                           : 0.5 * (ms[ms.size() / 2 - 1] + ms[ms.size() / 2]);
  }
  if (p.objects > 0) {
    p.found_mask = static_cast<double>(found) / p.objects;
    p.recall5_objects = static_cast<double>(r5) / p.objects;
    p.recall10 = static_cast<double>(r10) / p.objects;
    p.scene_found_mask = static_cast<double>(scene_found) / p.objects;
  }
  return p;
}

namespace {

// Scores of configurations on the selection scenes (the scenes, then the
// train-only ones) and their objectives on the tie-break scenes, each computed
// once. Scenes are segmented again for a configuration's "structure." part;
// one such set is kept per kind at a time, since the frames and structures of
// a hundred scenes take about a gigabyte.
class Scorer {
 public:
  Scorer(const std::vector<CvScene>& scenes,
         absl::Span<const CvScene> train_only,
         absl::Span<const CvScene> tie_break) {
    for (const CvScene& s : scenes) given_[0].push_back(&s);
    for (const CvScene& s : train_only) given_[0].push_back(&s);
    for (const CvScene& s : tie_break) given_[1].push_back(&s);
  }

  bool HasTieBreak() const { return !given_[1].empty(); }

  absl::StatusOr<const std::vector<SceneScore>*> Selection(const Config& c) {
    auto it = selection_.find(ConfigName(c));
    if (it == selection_.end()) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<SceneScore> scores, ScoreOn(0, c));
      it = selection_.emplace(ConfigName(c), std::move(scores)).first;
    }
    return &it->second;
  }

  // The objective of `c` on every tie-break scene.
  absl::StatusOr<const std::vector<double>*> TieObjectives(const Config& c) {
    auto it = tie_.find(ConfigName(c));
    if (it == tie_.end()) {
      DISCERN_ASSIGN_OR_RETURN(std::vector<SceneScore> scores, ScoreOn(1, c));
      std::vector<double> objectives;
      for (const SceneScore& s : scores) objectives.push_back(s.Objective());
      it = tie_.emplace(ConfigName(c), std::move(objectives)).first;
    }
    return &it->second;
  }

 private:
  // Every scene of `kind` (0 selection, 1 tie-break) scored with `c`, in
  // parallel (SegmentObjects' results do not depend on threads).
  absl::StatusOr<std::vector<SceneScore>> ScoreOn(int kind, const Config& c) {
    const Config part = StructurePart(c);
    if (!part.empty() && ConfigName(part) != part_name_[kind]) {
      DISCERN_ASSIGN_OR_RETURN(structure::StructureOptions so,
                               ApplyStructure(part));
      part_scenes_[kind].clear();
      part_name_[kind].clear();
      for (const CvScene* s : given_[kind]) {
        DISCERN_ASSIGN_OR_RETURN(CvScene r, Reprepare(*s, so));
        part_scenes_[kind].push_back(std::move(r));
      }
      part_name_[kind] = ConfigName(part);
    }
    DISCERN_ASSIGN_OR_RETURN(objects::ObjectOptions o, Apply(c));
    const size_t n = given_[kind].size();
    std::vector<absl::StatusOr<SceneScore>> scored(n, SceneScore{});
    ParallelFor(static_cast<int>(n), 0, [&](int i) {
      scored[i] =
          Score(part.empty() ? *given_[kind][i] : part_scenes_[kind][i], o);
    });
    std::vector<SceneScore> out;
    for (absl::StatusOr<SceneScore>& s : scored) {
      if (!s.ok()) return s.status();
      out.push_back(*s);
    }
    return out;
  }

  std::vector<const CvScene*> given_[2];
  std::string part_name_[2];
  std::vector<CvScene> part_scenes_[2];
  std::map<std::string, std::vector<SceneScore>> selection_;
  std::map<std::string, std::vector<double>> tie_;
};

// The configuration of `grid` with the best mean objective on the selection
// scenes `in_set` says. Among those that tie, the first listed unless another
// beats it on the tie-break scenes by more than the noise of so few scenes:
// a mean per-scene gain over it of more than two standard errors (of the
// paired differences); of several such, the one of the largest gain.
template <typename InSet>
absl::StatusOr<size_t> BestOn(Scorer& scorer, const std::vector<Config>& grid,
                              InSet in_set) {
  std::vector<double> value(grid.size());
  for (size_t c = 0; c < grid.size(); ++c) {
    DISCERN_ASSIGN_OR_RETURN(const std::vector<SceneScore>* s,
                             scorer.Selection(grid[c]));
    double v = 0;
    int n = 0;
    for (size_t i = 0; i < s->size(); ++i) {
      if (!in_set(i)) continue;
      v += (*s)[i].Objective();
      ++n;
    }
    value[c] = v / std::max(1, n);
  }
  size_t best = 0;
  for (size_t c = 1; c < grid.size(); ++c)
    if (value[c] > value[best] + kTieTolerance) best = c;
  for (size_t c = 0; c < best; ++c)  // the first of those that tie
    if (std::abs(value[c] - value[best]) <= kTieTolerance) best = c;
  if (!scorer.HasTieBreak()) return best;
  const std::vector<double>* first = nullptr;  // scored once a tie appears
  size_t chosen = best;
  double chosen_gain = 0;
  for (size_t c = best + 1; c < grid.size(); ++c) {
    if (std::abs(value[c] - value[best]) > kTieTolerance) continue;
    if (first == nullptr) {
      DISCERN_ASSIGN_OR_RETURN(first, scorer.TieObjectives(grid[best]));
    }
    DISCERN_ASSIGN_OR_RETURN(const std::vector<double>* other,
                             scorer.TieObjectives(grid[c]));
    const double gain = SignificantGain(*other, *first);
    if (gain > chosen_gain + kTieTolerance) {
      chosen_gain = gain;
      chosen = c;
    }
  }
  return chosen;
}

}  // namespace

absl::StatusOr<std::vector<std::vector<Config>>> ParseStages(
    const std::string& spec) {
  std::vector<std::vector<Config>> stages;
  for (absl::string_view stage : absl::StrSplit(spec, '|')) {
    if (absl::StripAsciiWhitespace(stage).empty())
      return absl::InvalidArgumentError(
          absl::StrCat("grid: \"", spec, "\" has an empty stage"));
    DISCERN_ASSIGN_OR_RETURN(std::vector<Config> grid,
                             ParseGrid(std::string(stage)));
    stages.push_back(std::move(grid));
  }
  return stages;
}

Config Merge(const Config& base, const Config& over) {
  Config out = base;
  for (const auto& entry : over) {
    auto it = std::find_if(out.begin(), out.end(), [&](const auto& e) {
      return e.first == entry.first;
    });
    if (it != out.end()) {
      it->second = entry.second;
    } else {
      out.push_back(entry);
    }
  }
  return out;
}

absl::StatusOr<CvResult> CrossValidate(const std::vector<CvScene>& scenes,
                                       const std::vector<Config>& grid,
                                       int folds,
                                       absl::Span<const CvScene> train_only,
                                       absl::Span<const CvScene> tie_break) {
  return CrossValidateStages(scenes, {grid}, folds, train_only, tie_break);
}

absl::StatusOr<CvResult> CrossValidateStages(
    const std::vector<CvScene>& scenes,
    const std::vector<std::vector<Config>>& stages, int folds,
    absl::Span<const CvScene> train_only, absl::Span<const CvScene> tie_break) {
  if (folds < 2 || scenes.size() < static_cast<size_t>(folds))
    return absl::InvalidArgumentError(
        absl::StrCat("folds: ", folds, " for ", scenes.size(), " scenes"));
  if (stages.empty()) return absl::InvalidArgumentError("grid: no stage");
  for (const std::vector<Config>& grid : stages)
    if (grid.empty()) return absl::InvalidArgumentError("grid: empty stage");
  Scorer scorer(scenes, train_only, tie_break);
  // The first stage's configurations are scored grouped by their structure
  // part, so that each set of scenes is segmented again once.
  std::vector<std::string> parts;
  for (const Config& c : stages[0]) {
    const std::string p = ConfigName(StructurePart(c));
    if (std::find(parts.begin(), parts.end(), p) == parts.end())
      parts.push_back(p);
  }
  for (const std::string& p : parts)
    for (const Config& c : stages[0])
      if (ConfigName(StructurePart(c)) == p)
        DISCERN_RETURN_IF_ERROR(scorer.Selection(c).status());
  // Stratified folds: the i-th scene of a category goes to fold i mod k.
  // train_only scenes are in no fold (-1).
  std::vector<int> fold(scenes.size() + train_only.size(), -1);
  std::map<std::string, int> seen;
  for (size_t i = 0; i < scenes.size(); ++i)
    fold[i] = seen[scenes[i].category]++ % folds;
  // Each stage's choice on the selection scenes `in_set` says, the later
  // stages' grids applied over the earlier ones' choice.
  auto choose = [&](auto in_set) -> absl::StatusOr<Config> {
    Config chosen;
    for (const std::vector<Config>& stage : stages) {
      std::vector<Config> grid;
      for (const Config& c : stage) grid.push_back(Merge(chosen, c));
      DISCERN_ASSIGN_OR_RETURN(const size_t best, BestOn(scorer, grid, in_set));
      chosen = grid[best];
    }
    return chosen;
  };
  CvResult out;
  out.folds = folds;
  std::vector<const SceneScore*> held(scenes.size());
  for (int f = 0; f < folds; ++f) {
    DISCERN_ASSIGN_OR_RETURN(Config c,
                             choose([&](size_t i) { return fold[i] != f; }));
    DISCERN_ASSIGN_OR_RETURN(const std::vector<SceneScore>* s,
                             scorer.Selection(c));
    out.chosen.push_back(std::move(c));
    for (size_t i = 0; i < scenes.size(); ++i)
      if (fold[i] == f) held[i] = &(*s)[i];
  }
  out.held_out = Pool(held);
  std::map<std::string, std::vector<const SceneScore*>> by_cat;
  for (size_t i = 0; i < scenes.size(); ++i)
    by_cat[scenes[i].category].push_back(held[i]);
  for (const auto& [cat, v] : by_cat) out.held_out_by_category[cat] = Pool(v);
  DISCERN_ASSIGN_OR_RETURN(out.chosen_on_all,
                           choose([](size_t) { return true; }));
  // A configuration pooled over the (learn) scenes, train-only ones aside.
  auto on_scenes = [&](const Config& c) -> absl::StatusOr<Pooled> {
    DISCERN_ASSIGN_OR_RETURN(const std::vector<SceneScore>* s,
                             scorer.Selection(c));
    std::vector<const SceneScore*> ptrs;
    for (size_t i = 0; i < scenes.size(); ++i) ptrs.push_back(&(*s)[i]);
    return Pool(ptrs);
  };
  DISCERN_ASSIGN_OR_RETURN(out.in_sample, on_scenes(out.chosen_on_all));
  DISCERN_ASSIGN_OR_RETURN(out.defaults, on_scenes(Config{}));  // as shipped
  return out;
}

std::string FormatPooled(const std::string& label, const Pooled& p) {
  return absl::StrFormat(
      "%-28s scenes %3d objects %4d | overlap P/R/F %5.1f %5.1f %5.1f | "
      "boundary P/R/F %5.1f %5.1f %5.1f | %%75 %5.1f | found(mask) %5.1f | "
      "recall@5 objects %5.1f | recall@10 ranked %5.1f | objects median %.2f "
      "ms | scene seg found(mask) %5.1f",
      label, p.scenes, p.objects, 100 * p.overlap_p, 100 * p.overlap_r,
      100 * p.overlap_f, 100 * p.boundary_p, 100 * p.boundary_r,
      100 * p.boundary_f, 100 * p.detected_075, 100 * p.found_mask,
      100 * p.recall5_objects, 100 * p.recall10, p.median_objects_ms,
      100 * p.scene_found_mask);
}

}  // namespace discern::objects_cv
