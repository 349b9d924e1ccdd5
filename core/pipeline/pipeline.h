// File: core/pipeline/pipeline.h
//
// The composition of the stages for one request, still pure (no gRPC, no I/O
// besides the model store it is given): the selected segmentation pipelines
// (structure discovery, tabletop, Hough + mean shift), then object recognition
// on the first pipeline's structures, detections attached to the structures
// they fall in, top-N and the output choices applied. Parameter overrides
// arrive by documented name ("structure.image_k_min",
// "tabletop.cluster_tolerance_m", "hough.<name>",
// "recognition.ratio_threshold", ...) and are handed to each stage's
// Set*Option. The CancelToken (a call's cancel and deadline, the server's
// shutdown) is installed on the calling thread (core/common/cancel.h): the
// stages poll it in their inner loops and stop within milliseconds.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<Pipeline> p,
//   Pipeline::Create(recognizer.get(), store.get()));
//   DISCERN_ASSIGN_OR_RETURN(SceneResult scene, p->Analyze(frame, {.top_n =
//   10}));
//
// Thread safety: Analyze, the model calls and Parameters may run concurrently
// (the recognizer and the store are thread-safe). The only state of its own is
// what SyncModels applied (the model ids, labels and creation times in the
// recognizer, and the store revision they came from), behind a mutex that also
// serializes the model calls' store-and-index steps with SyncModels; Analyze
// never takes it.

#ifndef DISCERN_CORE_PIPELINE_PIPELINE_H_
#define DISCERN_CORE_PIPELINE_PIPELINE_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/common/cancel.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "core/recognition/object_model.h"
#include "core/recognition/recognizer.h"
#include "core/store/model_store.h"

namespace discern::pipeline {

using ::discern::CancelToken;

enum class PipelineKind { kStructureDiscovery, kTabletop, kHoughMeanShift };

// "structure_discovery", "tabletop", "hough_mean_shift".
const char* PipelineName(PipelineKind kind);

// The inputs `kind` needs of a frame, by the wire message's field names:
// "range" (a depth image or a point cloud) for tabletop and hough_mean_shift;
// "color|range" (either or both) for structure discovery, which runs
// image-only on a colour-only frame and range-only on a range-only one.
// Recognition needs the colour image.
std::vector<std::string> PipelineNeeds(PipelineKind kind);

struct PipelineOptions {
  // The pipelines to run, in order, each at most once; not empty.
  std::vector<PipelineKind> pipelines = {PipelineKind::kStructureDiscovery};
  // Recognition on the first pipeline's structures. nullopt: on when the
  // recognizer holds a model.
  std::optional<bool> recognition;
  int top_n = 0;  // structures kept per pipeline (best ranked); 0 = all. >= 0
  bool include_masks = true;         // false: Structure::mask is left empty
  bool include_label_image = false;  // true: SceneResult::labels is filled
  bool include_features = true;      // false: Structure::features is left empty
  // true: SceneResult::object_labels is filled (the first pipeline's object
  // segmentation).
  bool include_object_image = false;
  // Only structures of these roles are returned (each pipeline's objects lead
  // its list); empty = every role. Applied before top_n.
  std::vector<StructureRole> roles;
  // Overrides by name ("<stage>.<option>", see Parameters()); applied in order.
  std::vector<std::pair<std::string, double>> parameters;
};

// OK, or kInvalidArgument naming the field: no pipeline, a pipeline listed
// twice, top_n < 0, or a parameter whose name is unknown (the message names the
// key) or whose value is out of the option's range.
absl::Status Validate(const PipelineOptions& options);

// OK when a frame with (`has_range`) or without range data, and with
// (`has_color`) or without a colour image, has what every stage of `options`
// needs; else kFailedPrecondition naming the input and the first stage that
// needs it: "<field>.range: tabletop needs range data (a depth image or a
// point cloud); the frame has none", "<field>.color: recognition needs a
// colour image; ..." (recognition only when asked for: by default a frame
// without colour is not searched). Structure discovery needs range data only
// with structure.use_image = 0 and colour only with structure.use_range = 0.
// kInvalidArgument for invalid options or a frame with neither.
absl::Status CheckFrameInputs(const PipelineOptions& options, bool has_range,
                              const std::string& field = "frame",
                              bool has_color = true);

struct SceneResult {
  std::string frame_id;
  int64_t timestamp_ns = 0;
  int image_width = 0;  // colour image, pixels
  int image_height = 0;
  // Every pipeline's structures, grouped in options.pipelines order; within a
  // group rank 0 first (ranks are per pipeline). Structure::detection indexes
  // `detections`.
  std::vector<Structure> structures;
  std::vector<PipelineKind> structure_pipelines;  // one per structure
  std::vector<Plane> planes;
  std::vector<PipelineKind> plane_pipelines;  // one per plane
  // Detection::structure indexes `structures` (-1 for none).
  std::vector<Detection> detections;
  // With include_label_image: CV_32SC1 of the colour image's size, the rank of
  // the structure of the first pipeline owning each pixel, -1 for none (or for
  // a structure cut by top_n).
  LabelImage labels;
  // With include_object_image: CV_32SC1 of the colour image's size, the index
  // among the first pipeline's objects (its structures of role OBJECT, which
  // lead its list) of the object owning each pixel, -1 for none. Each pixel
  // belongs to at most one object.
  LabelImage object_labels;
  int object_count = 0;              // objects of the first pipeline
  std::vector<StageTiming> timings;  // in order; "<pipeline>" totals,
                                     // "<pipeline>.<stage>" details, "total"
  std::vector<std::string> warnings;
};

// One accepted parameter name.
struct ParameterInfo {
  std::string name;  // "<stage>.<option>"
  double default_value = 0.0;
  std::string description;  // with unit and range
};

// What one SyncModels call changed in the recognizer.
struct SyncReport {
  int64_t revision = 0;  // the store revision now applied
  int added = 0;
  int removed = 0;
  int renamed = 0;
  int replaced = 0;  // same id, another model (a database restored from a
                     // backup): removed, then the stored one added
  // Models the store lists but that could not be read or indexed (a damaged
  // view, kDataLoss); they are left out and tried again by the next sync.
  std::vector<std::string> skipped;
  bool changed() const {
    return added + removed + renamed + replaced > 0 || !skipped.empty();
  }
};

class Pipeline {
 public:
  // `recognizer` and `store` may be null (recognition and model management are
  // then unavailable: kFailedPrecondition); they must outlive the Pipeline.
  static absl::StatusOr<std::unique_ptr<Pipeline>> Create(
      recognition::Recognizer* recognizer, store::ModelStore* store);

  // The analysis of `frame`. kInvalidArgument for an invalid frame or options
  // (named), kCancelled / kDeadlineExceeded as soon as `cancel` says so (it is
  // installed on this thread for the stages' inner loops, and any token the
  // caller installed already stays in force), kFailedPrecondition when
  // recognition is asked for without a recognizer or when a pipeline needs
  // range data the frame lacks (CheckFrameInputs), and the stages' own
  // errors. On a colour-only frame the object roles cannot be found (they need
  // a support plane): every structure is UNKNOWN, object_count is 0 and
  // `warnings` says so.
  absl::StatusOr<SceneResult> Analyze(
      const RgbdFrame& frame, const PipelineOptions& options = {},
      const CancelToken* cancel = nullptr) const;

  // Every accepted parameter name with its default, sorted by name.
  static std::vector<ParameterInfo> Parameters();

  // The pipelines this build can run.
  static std::vector<PipelineKind> Available();

  // Loads every model of the store into the recognizer (start-up; SyncModels
  // on an empty recognizer). Returns the number loaded.
  absl::StatusOr<int> LoadModels() const;

  // Brings the recognizer in line with the store (live reload of other
  // processes' changes): the store's models the recognizer lacks are read and
  // added, models the store no longer holds are removed, changed labels are
  // renamed, and a model whose creation time differs under the same id (a
  // restored backup) is replaced. The recognizer is updated model by model
  // while analyses go on (each analysis sees the index as it was when it
  // started). Serialized with RegisterObject / RegisterStructure /
  // DeleteObject, so that a deletion that returned is never undone by a sync
  // that read the store before it.
  absl::StatusOr<SyncReport> SyncModels() const;

  // The store revision the last SyncModels (or LoadModels) applied; -1 before
  // the first.
  int64_t AppliedRevision() const { return sync_->revision.load(); }

  // Builds a model from training images, stores it (durable once this returns)
  // and adds it to the recognizer.
  absl::StatusOr<recognition::ObjectModel> RegisterObject(
      const std::string& label,
      const std::vector<recognition::TrainingImage>& images) const;

  // Analyzes `frame` with `options` and registers the structure of rank
  // `structure_rank` of the first pipeline. kInvalidArgument when there is no
  // structure of that rank.
  absl::StatusOr<recognition::ObjectModel> RegisterStructure(
      const std::string& label, const RgbdFrame& frame,
      const PipelineOptions& options, int structure_rank) const;

  absl::StatusOr<std::vector<store::ModelSummary>> ListObjects() const;
  absl::StatusOr<recognition::ObjectModel> GetObject(int64_t id) const;
  // Deletes from the store, then from the recognizer. kNotFound for an unknown
  // id.
  absl::Status DeleteObject(int64_t id) const;
  int ModelCount() const;

 private:
  struct Applied {
    std::string label;
    int64_t created_unix_ms = 0;  // 0: not known yet (registered here)
  };
  struct SyncState {
    absl::Mutex mu;  // serializes SyncModels and the store-and-index steps
    std::map<int64_t, Applied> applied ABSL_GUARDED_BY(mu);
    std::atomic<int64_t> revision{-1};
  };

  Pipeline(recognition::Recognizer* recognizer, store::ModelStore* store)
      : recognizer_(recognizer),
        store_(store),
        sync_(std::make_unique<SyncState>()) {}

  absl::StatusOr<recognition::ObjectModel> StoreAndIndex(
      recognition::ObjectModel model) const;
  absl::StatusOr<SyncReport> SyncLocked() const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(sync_->mu);

  recognition::Recognizer* const recognizer_;
  store::ModelStore* const store_;
  const std::unique_ptr<SyncState> sync_;
};

}  // namespace discern::pipeline

#endif  // DISCERN_CORE_PIPELINE_PIPELINE_H_
