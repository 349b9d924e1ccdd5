// File: core/pipeline/pipeline.cc

#include "core/pipeline/pipeline.h"

#include <algorithm>
#include <set>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "core/common/status_macros.h"
#include "core/objects/object_segmentation.h"
#if DISCERN_PIPELINE_HAS_STRUCTURE
#include "core/structure/structure.h"
#include "core/structure/structure_options.h"
#endif
#if DISCERN_PIPELINE_HAS_PLANES
#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#endif

namespace discern::pipeline {
namespace {

constexpr char kStructurePrefix[] = "structure.";
constexpr char kTabletopPrefix[] = "tabletop.";
constexpr char kHoughPrefix[] = "hough_mean_shift.";
constexpr char kRecognitionPrefix[] = "recognition.";
constexpr char kObjectsPrefix[] = "objects.";

// The options of every stage, after the overrides.
struct StageOptions {
#if DISCERN_PIPELINE_HAS_STRUCTURE
  structure::StructureOptions structure;
#endif
#if DISCERN_PIPELINE_HAS_PLANES
  planes::TabletopOptions tabletop;
  planes::HoughMeanShiftOptions hough;
#endif
  recognition::RecognizeOptions recognize;
  objects::ObjectOptions objects;
};

absl::Status KeyError(const std::string& key, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat("parameters[\"", key,
                                                  "\"]: ", status.message()));
}

// The part of `name` after `prefix`, when it starts with it.
bool StripPrefix(std::string_view name, std::string_view prefix,
                 std::string_view* rest) {
  if (name.substr(0, prefix.size()) != prefix) return false;
  *rest = name.substr(prefix.size());
  return true;
}

absl::Status ApplyParameter(const std::string& key, double value,
                            StageOptions& stages) {
  const std::string_view name(key);
  std::string_view rest;
  if (StripPrefix(name, kRecognitionPrefix, &rest)) {
    if (rest == "ratio")
      rest = "ratio_threshold";  // the short name of Lowe's ratio
    absl::Status s =
        recognition::SetRecognizeOption(stages.recognize, rest, value);
    return s.ok() ? s : KeyError(key, s);
  }
  if (StripPrefix(name, kObjectsPrefix, &rest)) {
    absl::Status s = objects::SetObjectOption(stages.objects, rest, value);
    return s.ok() ? s : KeyError(key, s);
  }
#if DISCERN_PIPELINE_HAS_STRUCTURE
  if (StripPrefix(name, kStructurePrefix, &rest)) {
    absl::Status s =
        structure::SetStructureOption(stages.structure, rest, value);
    if (s.code() == absl::StatusCode::kNotFound)
      s = absl::InvalidArgumentError(s.message());
    return s.ok() ? s : KeyError(key, s);
  }
#endif
#if DISCERN_PIPELINE_HAS_PLANES
  if (StripPrefix(name, kTabletopPrefix, &rest)) {
    absl::Status s = planes::SetTabletopOption(stages.tabletop, rest, value);
    return s.ok() ? s : KeyError(key, s);
  }
  if (StripPrefix(name, kHoughPrefix, &rest)) {
    absl::Status s = planes::SetHoughMeanShiftOption(stages.hough, rest, value);
    return s.ok() ? s : KeyError(key, s);
  }
#endif
  return absl::InvalidArgumentError(absl::StrCat(
      "parameters[\"", key, "\"]: unknown parameter (names start with ",
      kStructurePrefix, ", ", kTabletopPrefix, ", ", kHoughPrefix, ", ",
      kObjectsPrefix, " or ", kRecognitionPrefix,
      "; GetServerInfo lists them all)"));
}

absl::StatusOr<StageOptions> StageOptionsFor(const PipelineOptions& options) {
  StageOptions stages;
  for (const auto& [key, value] : options.parameters)
    DISCERN_RETURN_IF_ERROR(ApplyParameter(key, value, stages));
  return stages;
}

double MsSince(absl::Time start) {
  return absl::ToDoubleMilliseconds(absl::Now() - start);
}

// One segmentation pipeline's output in common form.
struct Segmentation {
  std::vector<Structure> structures;  // ranked, rank 0 first
  std::vector<Plane> planes;
  cv::Mat labels;  // CV_32SC1, index into `structures`, -1 for none
  std::vector<StageTiming> timings;
};

// Whether `kind` needs range data: the plane pipelines fit planes to it;
// structure discovery runs image-only without it.
bool NeedsRange(PipelineKind kind) {
  return kind != PipelineKind::kStructureDiscovery;
}

// The inputs of PipelineNeeds, against the options in effect.
absl::Status CheckFrameInputs(const PipelineOptions& options,
                              [[maybe_unused]] const StageOptions& stages,
                              bool has_range, bool has_color,
                              const std::string& field) {
  if (!has_range && !has_color) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": has neither a colour image nor range data"));
  }
  if (!has_color) {
    if (options.recognition.value_or(false)) {
      return absl::FailedPreconditionError(absl::StrCat(
          field,
          ".color: recognition needs a colour image; the frame has "
          "range data only"));
    }
#if DISCERN_PIPELINE_HAS_STRUCTURE
    for (PipelineKind kind : options.pipelines) {
      if (kind == PipelineKind::kStructureDiscovery &&
          !stages.structure.use_range) {
        return absl::FailedPreconditionError(absl::StrCat(
            field, ".color: ", PipelineName(kind),
            " with structure.use_range = 0 needs a colour image; the frame "
            "has range data only"));
      }
    }
#endif
  }
  if (has_range) return absl::OkStatus();
  for (PipelineKind kind : options.pipelines) {
#if DISCERN_PIPELINE_HAS_STRUCTURE
    if (kind == PipelineKind::kStructureDiscovery &&
        !stages.structure.use_image) {
      return absl::FailedPreconditionError(absl::StrCat(
          field, ".range: ", PipelineName(kind),
          " with structure.use_image = 0 needs range data (a depth image or a "
          "point cloud); the frame has none"));
    }
#endif
    if (NeedsRange(kind)) {
      return absl::FailedPreconditionError(
          absl::StrCat(field, ".range: ", PipelineName(kind),
                       " needs range data (a depth image or a point cloud); "
                       "the frame has none"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Segmentation> RunSegmentation(PipelineKind kind,
                                             const RgbdFrame& frame,
                                             const StageOptions& stages) {
  switch (kind) {
#if DISCERN_PIPELINE_HAS_STRUCTURE
    case PipelineKind::kStructureDiscovery: {
      absl::StatusOr<structure::StructureResult> found =
          structure::DiscoverStructures(frame, stages.structure);
      if (!found.ok()) return found.status();
      return Segmentation{std::move(found->structures),
                          {},
                          std::move(found->scene_labels),
                          std::move(found->timings)};
    }
#endif
#if DISCERN_PIPELINE_HAS_PLANES
    case PipelineKind::kTabletop:
    case PipelineKind::kHoughMeanShift: {
      absl::StatusOr<planes::PlaneSegmentation> seg =
          kind == PipelineKind::kTabletop
              ? planes::SegmentTabletop(frame, stages.tabletop)
              : planes::SegmentHoughMeanShift(frame, stages.hough);
      if (!seg.ok()) return seg.status();
      return Segmentation{std::move(seg->clusters), std::move(seg->planes),
                          std::move(seg->labels), std::move(seg->timings)};
    }
#endif
    default:
      break;
  }
  return absl::UnavailableError(absl::StrCat("pipeline ", PipelineName(kind),
                                             " is not built into this server"));
}

}  // namespace

const char* PipelineName(PipelineKind kind) {
  switch (kind) {
    case PipelineKind::kStructureDiscovery:
      return "structure_discovery";
    case PipelineKind::kTabletop:
      return "tabletop";
    case PipelineKind::kHoughMeanShift:
      return "hough_mean_shift";
  }
  return "unknown";
}

std::vector<std::string> PipelineNeeds(PipelineKind kind) {
  if (NeedsRange(kind)) return {"range"};
  return {"color|range"};
}

absl::Status CheckFrameInputs(const PipelineOptions& options, bool has_range,
                              const std::string& field, bool has_color) {
  if (has_range && has_color) return absl::OkStatus();
  DISCERN_ASSIGN_OR_RETURN(StageOptions stages, StageOptionsFor(options));
  return CheckFrameInputs(options, stages, has_range, has_color, field);
}

absl::Status Validate(const PipelineOptions& options) {
  if (options.pipelines.empty())
    return absl::InvalidArgumentError("pipelines: empty (name at least one)");
  for (size_t i = 0; i < options.pipelines.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (options.pipelines[i] == options.pipelines[j]) {
        return absl::InvalidArgumentError(absl::StrCat(
            "pipelines[", i, "]: ", PipelineName(options.pipelines[i]),
            " is listed twice"));
      }
    }
  }
  if (options.top_n < 0)
    return absl::InvalidArgumentError(
        absl::StrCat("top_n: ", options.top_n, " must be >= 0"));
  return StageOptionsFor(options).status();
}

absl::StatusOr<std::unique_ptr<Pipeline>> Pipeline::Create(
    recognition::Recognizer* recognizer, store::ModelStore* store) {
  return std::unique_ptr<Pipeline>(new Pipeline(recognizer, store));
}

absl::StatusOr<SceneResult> Pipeline::Analyze(const RgbdFrame& frame,
                                              const PipelineOptions& options,
                                              const CancelToken* cancel) const {
  const absl::Time start = absl::Now();
  const ScopedCancel scope(cancel != nullptr ? cancel : CurrentCancelToken());
  DISCERN_RETURN_IF_ERROR(Validate(options));
  DISCERN_ASSIGN_OR_RETURN(StageOptions stages, StageOptionsFor(options));
  // By default recognition runs when models are registered and the frame has
  // a colour image (a range-only frame has nothing for SIFT).
  const bool recognize = options.recognition.value_or(
      recognizer_ != nullptr && recognizer_->ModelCount() > 0 &&
      frame.has_color);
  if (recognize && recognizer_ == nullptr) {
    return absl::FailedPreconditionError(
        "recognition: this pipeline has no recognizer (no model store open)");
  }
  const bool has_range = frame.range_kind != RangeKind::kNone;
  DISCERN_RETURN_IF_ERROR(
      CheckFrameInputs(options, stages, has_range, frame.has_color, "frame"));

  SceneResult result;
  result.frame_id = frame.frame_id;
  result.timestamp_ns = frame.timestamp_ns;
  result.image_width = frame.color.cols;
  result.image_height = frame.color.rows;
  size_t first_count =
      0;  // structures of the first pipeline (the recognition candidates)
  for (size_t p = 0; p < options.pipelines.size(); ++p) {
    const PipelineKind kind = options.pipelines[p];
    const char* name = PipelineName(kind);
    DISCERN_RETURN_IF_ERROR(CheckCancel(name));
    const absl::Time t0 = absl::Now();
    DISCERN_ASSIGN_OR_RETURN(Segmentation seg,
                             RunSegmentation(kind, frame, stages));
    // A stage whose inner loops saw the token stops early: what it returned
    // is not used.
    DISCERN_RETURN_IF_ERROR(CheckCancel(name));
    // Roles and the object segmentation, on the pipeline's own support
    // plane when it has one.
    std::optional<Eigen::Vector4f> support;
    for (const Plane& plane : seg.planes)
      if (plane.role == PlaneRole::kSupport) support = plane.coefficients;
    {
      std::vector<int> by_rank(seg.structures.size());
      for (size_t i = 0; i < by_rank.size(); ++i)
        by_rank[i] = static_cast<int>(i);
      std::stable_sort(by_rank.begin(), by_rank.end(), [&](int a, int b) {
        return seg.structures[a].rank < seg.structures[b].rank;
      });
      std::vector<int> position(by_rank.size());
      std::vector<Structure> ranked;
      ranked.reserve(by_rank.size());
      for (size_t i = 0; i < by_rank.size(); ++i) {
        position[by_rank[i]] = static_cast<int>(i);
        ranked.push_back(std::move(seg.structures[by_rank[i]]));
      }
      // The stages give their structures in rank order; only another order
      // needs the labels re-indexed.
      bool in_order = true;
      for (size_t i = 0; i < by_rank.size() && in_order; ++i)
        in_order = by_rank[i] == static_cast<int>(i);
      cv::Mat ranked_labels = seg.labels;
      if (!seg.labels.empty() && !in_order) {
        ranked_labels = cv::Mat(seg.labels.size(), CV_32SC1);
        for (int y = 0; y < seg.labels.rows; ++y) {
          const int32_t* in = seg.labels.ptr<int32_t>(y);
          int32_t* out = ranked_labels.ptr<int32_t>(y);
          for (int x = 0; x < seg.labels.cols; ++x)
            out[x] = in[x] >= 0 && in[x] < static_cast<int>(position.size())
                         ? position[in[x]]
                         : -1;
        }
      }
      DISCERN_ASSIGN_OR_RETURN(
          objects::ObjectSegmentation objs,
          objects::SegmentObjects(frame, std::move(ranked), ranked_labels,
                                  stages.objects, support));
      DISCERN_RETURN_IF_ERROR(CheckCancel("objects"));
      seg.structures = std::move(objs.structures);
      seg.labels = std::move(objs.labels);
      for (const StageTiming& t : objs.timings) seg.timings.push_back(t);
      if (p == 0) {
        result.object_count = objs.object_count;
        if (options.include_object_image)
          result.object_labels = LabelImage(objs.object_labels);
      }
    }
    result.timings.push_back({name, MsSince(t0)});
    for (const StageTiming& t : seg.timings)
      result.timings.push_back({absl::StrCat(name, ".", t.stage), t.ms});

    // Ranks are per pipeline; keep the structures of the asked roles, then
    // the best top_n.
    std::vector<int> order;
    for (size_t i = 0; i < seg.structures.size(); ++i) {
      if (options.roles.empty() ||
          std::find(options.roles.begin(), options.roles.end(),
                    seg.structures[i].role) != options.roles.end())
        order.push_back(static_cast<int>(i));
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return seg.structures[a].rank < seg.structures[b].rank;
    });
    if (options.top_n > 0 && static_cast<int>(order.size()) > options.top_n)
      order.resize(options.top_n);
    std::vector<int> new_rank(seg.structures.size(), -1);
    for (size_t i = 0; i < order.size(); ++i) {
      Structure s = std::move(seg.structures[order[i]]);
      new_rank[order[i]] = static_cast<int>(i);
      s.rank = static_cast<int>(i);
      s.detection = -1;
      result.structures.push_back(std::move(s));
      result.structure_pipelines.push_back(kind);
    }
    if (p == 0) {
      first_count = order.size();
      if (options.include_label_image && !seg.labels.empty()) {
        result.labels = LabelImage(seg.labels.size(), CV_32SC1);
        for (int y = 0; y < seg.labels.rows; ++y) {
          const int32_t* in = seg.labels.ptr<int32_t>(y);
          int32_t* out = result.labels.ptr<int32_t>(y);
          for (int x = 0; x < seg.labels.cols; ++x) {
            out[x] = in[x] >= 0 && in[x] < static_cast<int>(new_rank.size())
                         ? new_rank[in[x]]
                         : -1;
          }
        }
      }
    }
    for (Plane& plane : seg.planes) {
      result.planes.push_back(std::move(plane));
      result.plane_pipelines.push_back(kind);
    }
  }

  if (recognize) {
    DISCERN_RETURN_IF_ERROR(CheckCancel("recognition"));
    const absl::Time t0 = absl::Now();
    if (recognizer_->ModelCount() == 0)
      result.warnings.push_back("recognition: no models are registered");
    const std::vector<Structure> candidates(
        result.structures.begin(), result.structures.begin() + first_count);
    DISCERN_ASSIGN_OR_RETURN(
        result.detections,
        recognizer_->Recognize(frame, stages.recognize, &candidates));
    DISCERN_RETURN_IF_ERROR(CheckCancel("recognition"));
    // Detections come by decreasing confidence: each structure carries its most
    // confident one.
    for (size_t i = 0; i < result.detections.size(); ++i) {
      const int s = result.detections[i].structure;
      if (s < 0 || s >= static_cast<int>(first_count)) {
        result.detections[i].structure = -1;
        continue;
      }
      if (result.structures[s].detection < 0)
        result.structures[s].detection = static_cast<int>(i);
    }
    result.timings.push_back({"recognition", MsSince(t0)});
  }

  if (!has_range) {
    result.warnings.push_back(
        "objects: the frame has no range data, so no support plane is found: "
        "every structure's role is UNKNOWN and object_count is 0");
  }
  for (Structure& s : result.structures) {
    if (!options.include_masks) s.mask = cv::Mat();
    if (!options.include_features) s.features.clear();
  }
  result.timings.push_back({"total", MsSince(start)});
  return result;
}

std::vector<ParameterInfo> Pipeline::Parameters() {
  std::vector<ParameterInfo> out;
#if DISCERN_PIPELINE_HAS_STRUCTURE
  for (const structure::OptionInfo& o : structure::ListStructureOptions()) {
    out.push_back({absl::StrCat(kStructurePrefix, o.name), o.default_value,
                   absl::StrCat(o.doc, " Range: [", o.min_value, ", ",
                                o.max_value, "].")});
  }
#endif
#if DISCERN_PIPELINE_HAS_PLANES
  for (const planes::OptionInfo& o : planes::ListTabletopOptions()) {
    out.push_back({absl::StrCat(kTabletopPrefix, o.name), o.default_value,
                   absl::StrCat(o.doc, " Range: [", o.min_value, ", ",
                                o.max_value, "].")});
  }
  for (const planes::OptionInfo& o : planes::ListHoughMeanShiftOptions()) {
    out.push_back({absl::StrCat(kHoughPrefix, o.name), o.default_value,
                   absl::StrCat(o.doc, " Range: [", o.min_value, ", ",
                                o.max_value, "].")});
  }
#endif
  for (const OptionInfo& o : objects::ListObjectOptions()) {
    out.push_back({absl::StrCat(kObjectsPrefix, o.name), o.default_value,
                   absl::StrCat(o.doc, " Range: [", o.min_value, ", ",
                                o.max_value, "].")});
  }
  for (const OptionInfo& o : recognition::ListRecognizeOptions()) {
    out.push_back({absl::StrCat(kRecognitionPrefix, o.name), o.default_value,
                   absl::StrCat(o.doc, " Range: ", o.min_exclusive ? "(" : "[",
                                o.min_value, ", ", o.max_value, "].")});
  }
  std::sort(out.begin(), out.end(),
            [](const ParameterInfo& a, const ParameterInfo& b) {
              return a.name < b.name;
            });
  return out;
}

std::vector<PipelineKind> Pipeline::Available() {
  std::vector<PipelineKind> out;
#if DISCERN_PIPELINE_HAS_STRUCTURE
  out.push_back(PipelineKind::kStructureDiscovery);
#endif
#if DISCERN_PIPELINE_HAS_PLANES
  out.push_back(PipelineKind::kTabletop);
  out.push_back(PipelineKind::kHoughMeanShift);
#endif
  return out;
}

absl::StatusOr<int> Pipeline::LoadModels() const {
  if (store_ == nullptr || recognizer_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  DISCERN_ASSIGN_OR_RETURN(SyncReport report, SyncModels());
  if (!report.skipped.empty()) {
    // At start-up a model that cannot be read is an error, as before.
    return absl::DataLossError(report.skipped.front());
  }
  return report.added + report.replaced;
}

absl::StatusOr<SyncReport> Pipeline::SyncModels() const {
  if (store_ == nullptr || recognizer_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  absl::MutexLock lock(&sync_->mu);
  return SyncLocked();
}

absl::StatusOr<SyncReport> Pipeline::SyncLocked() const {
  DISCERN_ASSIGN_OR_RETURN(store::ModelListing listing,
                           store_->ListWithRevision());
  SyncReport report;
  report.revision = listing.revision;
  std::map<int64_t, Applied>& applied = sync_->applied;
  std::map<int64_t, const store::ModelSummary*> stored;
  for (const store::ModelSummary& m : listing.models) stored[m.id] = &m;
  const std::vector<int64_t> indexed_ids = recognizer_->ModelIds();
  std::set<int64_t> indexed(indexed_ids.begin(), indexed_ids.end());
  // Removed, and replaced (same id, another creation time).
  for (int64_t id : indexed_ids) {
    auto it = stored.find(id);
    bool replaced = false;
    if (it != stored.end()) {
      auto a = applied.find(id);
      replaced = a != applied.end() && a->second.created_unix_ms != 0 &&
                 a->second.created_unix_ms != it->second->created_unix_ms;
      if (!replaced) continue;
    }
    absl::Status s = recognizer_->RemoveModel(id);
    if (!s.ok() && s.code() != absl::StatusCode::kNotFound) return s;
    applied.erase(id);
    indexed.erase(id);
    if (replaced) {
      ++report.replaced;
    } else {
      ++report.removed;
    }
  }
  // Renamed, and what this process registered (creation time not known yet).
  std::vector<int64_t> to_add;
  for (const store::ModelSummary& m : listing.models) {
    if (!indexed.count(m.id)) {
      to_add.push_back(m.id);
      continue;
    }
    Applied& a = applied[m.id];
    if (a.created_unix_ms == 0) a.created_unix_ms = m.created_unix_ms;
    if (!a.label.empty() && a.label != m.label) {
      absl::Status s = recognizer_->RenameModel(m.id, m.label);
      if (!s.ok() && s.code() != absl::StatusCode::kNotFound) return s;
      ++report.renamed;
    }
    a.label = m.label;
  }
  // Added: read one by one (a big store does not sit in memory twice), indexed
  // together as one segment.
  std::vector<recognition::ObjectModel> models;
  for (int64_t id : to_add) {
    absl::StatusOr<recognition::ObjectModel> m = store_->Get(id);
    if (m.status().code() == absl::StatusCode::kNotFound) continue;  // deleted
    if (m.status().code() == absl::StatusCode::kDataLoss) {
      report.skipped.push_back(std::string(m.status().message()));
      continue;
    }
    if (!m.ok()) return m.status();
    models.push_back(*std::move(m));
  }
  auto record = [&](const recognition::ObjectModel& m) {
    const store::ModelSummary* summary = stored.at(m.id);
    applied[m.id] = {m.label, summary->created_unix_ms};
  };
  if (models.size() > 1 && recognizer_->AddModels(models).ok()) {
    for (const recognition::ObjectModel& m : models) record(m);
    report.added += static_cast<int>(models.size());
  } else {
    for (const recognition::ObjectModel& m : models) {
      absl::Status s = recognizer_->AddModel(m);
      if (s.ok() || s.code() == absl::StatusCode::kAlreadyExists) {
        record(m);
        if (s.ok()) ++report.added;
      } else {
        report.skipped.push_back(
            absl::StrCat("model ", m.id, " (\"", m.label, "\"): ", s.message()));
      }
    }
  }
  // What was skipped is retried by the next sync (the watcher's periodic full
  // one, at the latest).
  sync_->revision.store(listing.revision);
  return report;
}

absl::StatusOr<recognition::ObjectModel> Pipeline::StoreAndIndex(
    recognition::ObjectModel model) const {
  absl::MutexLock lock(&sync_->mu);
  DISCERN_ASSIGN_OR_RETURN(model.id, store_->Add(model));
  absl::Status indexed = recognizer_->AddModel(model);
  if (!indexed.ok()) {
    // Keep the store and the index in agreement: a model the recognizer refuses
    // is not kept.
    (void)store_->Delete(model.id);
    return indexed;
  }
  sync_->applied[model.id] = {model.label, 0};
  return model;
}

absl::StatusOr<recognition::ObjectModel> Pipeline::RegisterObject(
    const std::string& label,
    const std::vector<recognition::TrainingImage>& images) const {
  if (store_ == nullptr || recognizer_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  DISCERN_RETURN_IF_ERROR(store::ValidateLabel(label));
  DISCERN_ASSIGN_OR_RETURN(recognition::ObjectModel model,
                           recognition::BuildModel(label, images));
  return StoreAndIndex(std::move(model));
}

absl::StatusOr<recognition::ObjectModel> Pipeline::RegisterStructure(
    const std::string& label, const RgbdFrame& frame,
    const PipelineOptions& options, int structure_rank) const {
  if (store_ == nullptr || recognizer_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  DISCERN_RETURN_IF_ERROR(store::ValidateLabel(label));
  PipelineOptions analysis = options;
  analysis.pipelines.resize(std::min<size_t>(analysis.pipelines.size(), 1));
  analysis.recognition = false;
  analysis.include_masks = true;
  analysis.top_n = 0;
  DISCERN_ASSIGN_OR_RETURN(SceneResult scene, Analyze(frame, analysis));
  if (structure_rank < 0 ||
      structure_rank >= static_cast<int>(scene.structures.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("structure_rank: ", structure_rank, " but the frame has ",
                     scene.structures.size(), " structures"));
  }
  DISCERN_ASSIGN_OR_RETURN(recognition::ObjectModel model,
                           recognition::BuildModelFromStructure(
                               label, frame, scene.structures[structure_rank]));
  return StoreAndIndex(std::move(model));
}

absl::StatusOr<std::vector<store::ModelSummary>> Pipeline::ListObjects() const {
  if (store_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  return store_->List();
}

absl::StatusOr<recognition::ObjectModel> Pipeline::GetObject(int64_t id) const {
  if (store_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  return store_->Get(id);
}

absl::Status Pipeline::DeleteObject(int64_t id) const {
  if (store_ == nullptr)
    return absl::FailedPreconditionError("no model store is open");
  absl::MutexLock lock(&sync_->mu);
  DISCERN_RETURN_IF_ERROR(store_->Delete(id));
  if (recognizer_ != nullptr) {
    absl::Status s = recognizer_->RemoveModel(id);
    if (!s.ok() && s.code() != absl::StatusCode::kNotFound) return s;
  }
  sync_->applied.erase(id);
  return absl::OkStatus();
}

int Pipeline::ModelCount() const {
  return recognizer_ == nullptr ? 0 : recognizer_->ModelCount();
}

}  // namespace discern::pipeline
