// The `eval` subcommand: every scene of a labelled dataset (mOSD folder or
// synthetic scenes) through Analyze, scored against its ground truth with
// core/eval, aggregated overall and per category.

#include <algorithm>
#include <filesystem>
#include <functional>
#include <optional>

#include "absl/strings/cord.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/commands.h"
#include "client/foxglove_writer.h"
#include "client/internal/command_util.h"
#include "client/label_image.h"
#include "client/proto_convert.h"
#include "core/common/status_macros.h"
#include "core/eval/dataset_evaluation.h"
#include "core/eval/metrics.h"
#include "core/eval/uois_metrics.h"
#include "core/io/mosd.h"
#include "core/synth/clutter_generator.h"
#include "core/synth/scene_generator.h"

namespace discern::client {
namespace {

using Clock = std::chrono::steady_clock;

struct LabelledScene {
  RgbdFrame frame;
  eval::GroundTruth truth;
};

struct SceneEntry {
  std::string name;
  std::function<absl::StatusOr<LabelledScene>()> load;
};

absl::StatusOr<std::vector<SceneEntry>> ListScenes(const EvalCommand& c) {
  std::vector<SceneEntry> scenes;
  // The cluttered scenes (core/synth/clutter_generator.h) at Kinect noise, no
  // noise or strong noise; like "synthetic", N scenes from seed --seed on.
  struct ClutterSet {
    const char* name;
    synth::NoiseLevel noise;
    const char* category;
  };
  static constexpr ClutterSet kClutterSets[] = {
      {"synthetic-clutter", synth::NoiseLevel::kKinect, "clutter"},
      {"synthetic-clutter-clean", synth::NoiseLevel::kNone, "clutter-clean"},
      {"synthetic-clutter-strong", synth::NoiseLevel::kStrong,
       "clutter-strong"}};
  const ClutterSet* clutter = nullptr;
  for (const ClutterSet& set : kClutterSets) {
    if (c.dataset == set.name ||
        absl::StartsWith(c.dataset, absl::StrCat(set.name, ":")))
      clutter = &set;
  }
  if (clutter != nullptr) {
    const std::string name = clutter->name;
    int n = c.synthetic_scenes;
    if (c.dataset != name &&
        (!absl::SimpleAtoi(c.dataset.substr(name.size() + 1), &n) || n < 1 ||
         n > 100000)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "dataset: \"", c.dataset, "\": ", name, ":N needs N in 1..100000"));
    }
    for (int i = 0; i < n; ++i) {
      const uint64_t seed = c.seed + static_cast<uint64_t>(i);
      const synth::NoiseLevel noise = clutter->noise;
      const std::string category = clutter->category;
      scenes.push_back(
          {absl::StrCat("clutter_", seed),
           [seed, noise, category]() -> absl::StatusOr<LabelledScene> {
             absl::StatusOr<synth::SyntheticScene> s =
                 synth::GenerateClutterScene(
                     {.seed = seed, .noise_level = noise});
             if (!s.ok()) return s.status();
             s->frame.frame_id = absl::StrCat("clutter_", seed);
             return LabelledScene{std::move(s->frame),
                                  {.object_labels = s->instance_labels,
                                   .object_ids = {},
                                   .category = category}};
           }});
    }
  } else if (c.dataset == "synthetic" ||
             absl::StartsWith(c.dataset, "synthetic:")) {
    int n = c.synthetic_scenes;
    if (c.dataset != "synthetic" &&
        (!absl::SimpleAtoi(c.dataset.substr(10), &n) || n < 1 || n > 100000)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "dataset: \"", c.dataset, "\": synthetic:N needs N in 1..100000"));
    }
    for (int i = 0; i < n; ++i) {
      const uint64_t seed = c.seed + static_cast<uint64_t>(i);
      scenes.push_back({absl::StrCat("synthetic_", seed),
                        [seed]() -> absl::StatusOr<LabelledScene> {
                          absl::StatusOr<synth::SyntheticScene> s =
                              synth::GenerateScene({.seed = seed});
                          if (!s.ok()) return s.status();
                          s->frame.frame_id = absl::StrCat("synthetic_", seed);
                          return LabelledScene{
                              std::move(s->frame),
                              {.object_labels = s->instance_labels,
                               .object_ids = {},
                               .category = "synthetic"}};
                        }});
    }
  } else {
    const std::vector<std::string> paths = io::ListMosdScenes(c.dataset);
    if (paths.empty()) {
      return absl::NotFoundError(absl::StrCat(
          "dataset: no learnN.pcd / testN.pcd scenes in \"", c.dataset, "\""));
    }
    for (const std::string& path : paths) {
      scenes.push_back(
          {std::filesystem::path(path).stem().string(),
           [path]() -> absl::StatusOr<LabelledScene> {
             absl::StatusOr<io::MosdScene> s = io::ReadMosdScene(path);
             if (!s.ok()) return s.status();
             s->frame.frame_id = std::filesystem::path(path).stem().string();
             return LabelledScene{std::move(s->frame),
                                  {.object_labels = s->object_labels,
                                   .object_ids = {},
                                   .category = s->category}};
           }});
    }
  }
  if (c.limit > 0 && static_cast<int>(scenes.size()) > c.limit)
    scenes.resize(c.limit);
  return scenes;
}

// The frame's object segmentation (CV_16UC1 of the colour image's size, 0 none,
// 1 + object index), or an empty Mat when the server sent none.
cv::Mat ObjectLabelImage(const FrameResult& result) {
  return result.object_image;
}

// The UOIS metrics (core/eval/uois_metrics.h) of a predicted object label
// image against the scene's ground truth: every ground-truth label >= 2 is an
// object, as in the reference evaluation (object_ids and min_object_pixels do
// not apply). nullopt for an empty image. Errors: those of EvaluateUois (an
// image of another size or type).
absl::StatusOr<std::optional<eval::UoisMetrics>> UoisFromObjectLabels(
    const eval::GroundTruth& truth, const cv::Mat& object_labels) {
  if (object_labels.empty()) return std::nullopt;
  absl::StatusOr<eval::UoisMetrics> m =
      eval::EvaluateUois(truth.object_labels, object_labels);
  if (!m.ok()) return m.status();
  return *m;
}

std::string Rate(double r) { return absl::StrFormat("%.3f", r); }

Table SummaryTable(const eval::EvalSummary& summary) {
  Table t{.header = {"category", "frames", "objects", "found_mask", "found_box",
                     "found_mask_any", "found_box_any"},
          .rows = {}};
  for (const auto& [k, rate] : summary.overall.recall_at_k_mask)
    t.header.push_back(absl::StrCat("recall@", k));
  t.header.insert(t.header.end(), {"precision", "median_ms", "p95_ms"});
  const bool uois = summary.overall.uois_frames > 0;
  if (uois) {
    t.header.insert(
        t.header.end(),
        {"uois_overlap_p", "uois_overlap_r", "uois_overlap_f",
         "uois_boundary_p", "uois_boundary_r", "uois_boundary_f", "uois_075"});
  }
  std::vector<const eval::EvalSummaryRow*> rows{&summary.overall};
  for (const eval::EvalSummaryRow& r : summary.categories) rows.push_back(&r);
  for (const eval::EvalSummaryRow* r : rows) {
    std::vector<std::string> row{r->category,
                                 absl::StrCat(r->frames),
                                 absl::StrCat(r->objects),
                                 Rate(r->found_mask_rate),
                                 Rate(r->found_box_rate),
                                 Rate(r->found_mask_rate_structures),
                                 Rate(r->found_box_rate_structures)};
    for (size_t i = 0; i < summary.overall.recall_at_k_mask.size(); ++i) {
      row.push_back(i < r->recall_at_k_mask.size()
                        ? Rate(r->recall_at_k_mask[i].second)
                        : "");
    }
    row.insert(row.end(), {Rate(r->structure_precision),
                           absl::StrFormat("%.1f", r->median_ms),
                           absl::StrFormat("%.1f", r->p95_ms)});
    if (uois) {
      for (double mean :
           {r->uois_overlap_precision, r->uois_overlap_recall,
            r->uois_overlap_f, r->uois_boundary_precision,
            r->uois_boundary_recall, r->uois_boundary_f, r->uois_075})
        row.push_back(r->uois_frames > 0 ? Rate(mean) : "");
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace

absl::Status RunEval(const CommandContext& context,
                     const EvalCommand& command) {
  if (command.dataset.empty())
    return absl::InvalidArgumentError(
        "dataset: required (an mOSD folder or \"synthetic\")");
  if (command.limit < 0)
    return absl::InvalidArgumentError("limit: must be >= 0");
  absl::StatusOr<std::vector<SceneEntry>> scenes = ListScenes(command);
  if (!scenes.ok()) return scenes.status();
  AnalysisSettings settings = context.analysis;
  settings.label_image =
      true;  // the scene segmentation feeds the segmentation metrics
  settings.object_image = true;  // the object segmentation feeds UOIS
  absl::StatusOr<v1::AnalyzeOptions> options = ToAnalyzeOptions(settings);
  if (!options.ok()) return options.status();
  absl::StatusOr<std::unique_ptr<OutputWriter>> writer =
      client_internal::MaybeWriter(context);
  if (!writer.ok()) return writer.status();
  // --mcap: every scene's result on its own second of the file's time line
  // (labelled scenes have no recorded time), in the order evaluated.
  absl::StatusOr<std::unique_ptr<FoxgloveWriter>> mcap_or =
      client_internal::MaybeMcap(context);
  if (!mcap_or.ok()) return mcap_or.status();
  std::unique_ptr<FoxgloveWriter> mcap = *std::move(mcap_or);
  int64_t mcap_scenes = 0;
  absl::StatusOr<std::unique_ptr<DiscernClient>> client =
      client_internal::Connect(context);
  if (!client.ok()) return client.status();
  std::ostream& out = *context.out;
  // With --json, stdout carries only the JSON document; progress goes to
  // stderr.
  std::ostream& log = command.json ? std::cerr : out;

  eval::DatasetEvaluation dataset;
  // A scene that fails is reported with its error and the run goes on; a
  // scene whose ground truth was read counts as found-nothing (no structures,
  // no objects). The count of failed scenes is the exit status.
  std::vector<std::string> failures;
  auto fail = [&](const std::string& name, const absl::Status& s) {
    failures.push_back(absl::StrCat(name, ": ", s.ToString()));
    log << "scene " << name << " FAILED: " << s.ToString() << "\n"
        << std::flush;
  };
  for (const SceneEntry& entry : *scenes) {
    absl::StatusOr<LabelledScene> scene = entry.load();
    if (!scene.ok()) {
      fail(entry.name, scene.status());
      continue;
    }
    // Found nothing: the scene's objects count, none of them found.
    auto count_as_empty = [&](const absl::Status& why) {
      fail(entry.name, why);
      absl::StatusOr<eval::FrameEvaluation> e = eval::EvaluateFrame(
          scene->truth, {},
          cv::Mat(scene->truth.object_labels.size(), CV_32SC1, cv::Scalar(-1)));
      if (!e.ok()) return;
      absl::StatusOr<std::optional<eval::UoisMetrics>> uois =
          UoisFromObjectLabels(
              scene->truth,
              cv::Mat::zeros(scene->truth.object_labels.size(), CV_16UC1));
      if (uois.ok()) e->uois = *uois;
      dataset.Add(*e, 0.0);
    };
    absl::StatusOr<v1::Frame> wire =
        FrameToProto(scene->frame, {.encode_png = settings.encode_png});
    if (!wire.ok()) {
      count_as_empty(wire.status());
      continue;
    }
    v1::AnalyzeRequest request;
    *request.mutable_frame() = *std::move(wire);
    *request.mutable_options() = *options;
    const Clock::time_point start = Clock::now();
    absl::StatusOr<v1::AnalyzeResponse> response = (*client)->Analyze(request);
    const double ms = client_internal::MsBetween(start, Clock::now());
    if (!response.ok()) {
      // The server gone is the end of the run, not one scene's failure.
      if (response.status().code() == absl::StatusCode::kUnavailable)
        return absl::Status(response.status().code(),
                            absl::StrCat(entry.name, ": Analyze: ",
                                         response.status().message()));
      count_as_empty(response.status());
      continue;
    }
    absl::StatusOr<FrameResult> result = FrameResultFromProto(
        response->result(),
        {.pipeline = client_internal::FirstPipeline(*options)});
    if (!result.ok()) {
      count_as_empty(result.status());
      continue;
    }
    result->latency_ms = ms;
    std::vector<Structure> ranked = result->structures;
    std::stable_sort(
        ranked.begin(), ranked.end(),
        [](const Structure& a, const Structure& b) { return a.rank < b.rank; });
    absl::StatusOr<cv::Mat> labels = SceneLabels(*result);
    if (!labels.ok()) {
      count_as_empty(labels.status());
      continue;
    }
    cv::Mat segmentation;
    labels->convertTo(segmentation, CV_32SC1);
    segmentation -= 1;  // 0 (none) -> -1 (unassigned), 1 + rank -> rank
    absl::StatusOr<eval::FrameEvaluation> e =
        eval::EvaluateFrame(scene->truth, ranked, segmentation);
    if (!e.ok()) {
      count_as_empty(e.status());
      continue;
    }
    absl::StatusOr<std::optional<eval::UoisMetrics>> uois =
        UoisFromObjectLabels(scene->truth, ObjectLabelImage(*result));
    if (!uois.ok()) {
      count_as_empty(uois.status());
      continue;
    }
    e->uois = *uois;
    dataset.Add(*e, ms);
    std::string uois_text;
    if (e->uois.has_value()) {
      uois_text = absl::StrFormat(
          "; UOIS overlap P/R/F %.3f/%.3f/%.3f, boundary P/R/F "
          "%.3f/%.3f/%.3f, %%75 %.3f (%d predicted objects)",
          e->uois->overlap_precision, e->uois->overlap_recall,
          e->uois->overlap_f, e->uois->boundary_precision,
          e->uois->boundary_recall, e->uois->boundary_f,
          e->uois->objects_detected_075, e->uois->predicted_objects);
    }
    log << absl::StrFormat(
               "scene %s (%s): %d objects, found %d by mask, %d by box; %d "
               "structures%s; %.0f ms\n",
               entry.name, e->category.empty() ? "-" : e->category,
               e->objects.size(), e->found_mask, e->found_box, ranked.size(),
               uois_text, ms)
        << std::flush;
    if (*writer != nullptr) {
      if (absl::Status s = (*writer)->Write(*result, ColorAsRgb(scene->frame));
          !s.ok())
        return s;
    }
    if (mcap != nullptr) {
      DISCERN_RETURN_IF_ERROR(mcap->Write(
          ++mcap_scenes * 1'000'000'000LL, *result, response->result(),
          ColorAsRgb(scene->frame), scene->frame.color_intrinsics));
    }
  }
  if (mcap != nullptr) {
    DISCERN_RETURN_IF_ERROR(mcap->Close());
    log << "mcap: " << mcap->path() << "\n";
  }
  const eval::EvalSummary summary = eval::Summarize(dataset);
  if (command.json) {
    out << eval::ToJson(summary) << "\n";
  } else {
    out << eval::FormatTable(dataset);
  }
  if (*writer != nullptr && context.output.report) {
    Report report{
        .title = absl::StrCat("discern eval: ", command.dataset),
        .summary = {{"server", context.connection.servers},
                    {"scenes", absl::StrCat(scenes->size())},
                    {"found_mask / found_box",
                     "scene segmentation segment with mask / box IoU >= 0.5"},
                    {"*_any, recall@K",
                     "any of the (top K) ranked structures with IoU >= 0.5"},
                    {"time", "client round trip per frame"}},
        .tables = {{"Metrics", SummaryTable(summary)}},
        .frames = {}};
    if (summary.overall.uois_frames > 0) {
      report.summary.push_back(
          {"uois_*",
           "object label image against the ground truth objects: overlap and "
           "boundary P / R / F and %75, means per image (docs/metrics.md)"});
    }
    if (absl::Status s = (*writer)->WriteReport(std::move(report)); !s.ok())
      return s;
    log << "overlays: " << (*writer)->overlay_dir()
        << "\nreport: " << (*writer)->report_path() << "\n";
  }
  if (!failures.empty()) {
    absl::Status failed = absl::AbortedError(
        absl::StrCat(failures.size(), " of ", scenes->size(),
                     " scenes failed (", absl::StrJoin(failures, "; "), ")"));
    failed.SetPayload(kExitStatusPayload,
                      absl::Cord(absl::StrCat(std::min<size_t>(
                          failures.size(), kMaxFailureExitStatus))));
    return failed;
  }
  return absl::OkStatus();
}

}  // namespace discern::client
