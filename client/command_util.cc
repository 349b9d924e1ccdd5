#include "client/internal/command_util.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/result_json.h"

namespace discern::client {

absl::StatusOr<v1::AnalyzeOptions> ToAnalyzeOptions(
    const AnalysisSettings& settings) {
  v1::AnalyzeOptions options;
  std::vector<v1::Pipeline> seen;
  for (const std::string& name : settings.pipelines) {
    v1::Pipeline p = v1::PIPELINE_UNSPECIFIED;
    if (name == "structure_discovery" || name == "structure") {
      p = v1::PIPELINE_STRUCTURE_DISCOVERY;
    } else if (name == "tabletop") {
      p = v1::PIPELINE_TABLETOP;
    } else if (name == "hough_mean_shift" || name == "hough") {
      p = v1::PIPELINE_HOUGH_MEAN_SHIFT;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          "pipeline: unknown \"", name,
          "\"; use structure_discovery, tabletop or hough_mean_shift"));
    }
    if (std::find(seen.begin(), seen.end(), p) != seen.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("pipeline: \"", name, "\" given twice"));
    }
    seen.push_back(p);
    options.add_pipelines(p);
  }
  if (settings.top_n < 0)
    return absl::InvalidArgumentError("top_n: must be >= 0");
  options.set_top_n(static_cast<uint32_t>(settings.top_n));
  if (settings.recognition == "on") {
    options.mutable_recognition()->set_value(true);
  } else if (settings.recognition == "off") {
    options.mutable_recognition()->set_value(false);
  } else if (settings.recognition != "auto") {
    return absl::InvalidArgumentError(absl::StrCat(
        "recognition: \"", settings.recognition, "\"; use auto, on or off"));
  }
  options.mutable_include_masks()->set_value(settings.masks);
  options.mutable_include_features()->set_value(settings.features);
  options.mutable_include_label_image()->set_value(settings.label_image);
  options.mutable_include_object_image()->set_value(settings.object_image);
  for (const std::string& name : settings.roles) {
    v1::StructureRole role;
    if (name == "object") {
      role = v1::STRUCTURE_ROLE_OBJECT;
    } else if (name == "support") {
      role = v1::STRUCTURE_ROLE_SUPPORT;
    } else if (name == "background") {
      role = v1::STRUCTURE_ROLE_BACKGROUND;
    } else if (name == "unknown") {
      role = v1::STRUCTURE_ROLE_UNKNOWN;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          "roles: \"", name, "\"; use object, support, background or unknown"));
    }
    options.add_roles(role);
  }
  for (const auto& [name, value] : settings.parameters)
    (*options.mutable_parameters())[name] = value;
  return options;
}

namespace client_internal {

absl::StatusOr<std::unique_ptr<DiscernClient>> Connect(
    const CommandContext& context) {
  return DiscernClient::Create(context.connection);
}

v1::Pipeline FirstPipeline(const v1::AnalyzeOptions& options) {
  return options.pipelines_size() > 0 ? options.pipelines(0)
                                      : v1::PIPELINE_STRUCTURE_DISCOVERY;
}

absl::StatusOr<std::unique_ptr<OutputWriter>> MaybeWriter(
    const CommandContext& context) {
  const OutputSettings& o = context.output;
  if (o.dir.empty()) {
    if (o.labels || o.overlays || o.report) {
      return absl::InvalidArgumentError(
          "out: --labels, --overlays and --report need --out DIR");
    }
    return std::unique_ptr<OutputWriter>();
  }
  // A report shows the overlays, so --report implies them.
  return OutputWriter::Create(
      {.dir = o.dir, .labels = o.labels, .overlays = o.overlays || o.report});
}

absl::StatusOr<std::unique_ptr<FoxgloveWriter>> MaybeMcap(
    const CommandContext& context) {
  if (context.output.mcap.empty()) return std::unique_ptr<FoxgloveWriter>();
  return FoxgloveWriter::Create(context.output.mcap);
}

std::string ResultSummary(const FrameResult& result) {
  std::string out = absl::StrCat(result.structures.size(), " structures");
  const Structure* best = nullptr;
  for (const Structure& s : result.structures) {
    if (best == nullptr || s.rank < best->rank) best = &s;
  }
  if (best != nullptr) {
    absl::StrAppend(&out, absl::StrFormat(", best score %.3f", best->score));
    if (std::string label = StructureLabel(result, *best); !label.empty())
      absl::StrAppend(&out, " (", label, ")");
  }
  absl::StrAppend(&out, ", ", result.planes.size(), " planes, ",
                  result.detections.size(), " objects");
  for (const Detection& d : result.detections)
    absl::StrAppend(&out, absl::StrFormat(" [%s %.2f]", d.label, d.confidence));
  return out;
}

Table StructureTable(const FrameResult& result, int max_rows) {
  Table t{.header = {"rank", "score", "bbox", "pixels", "centroid_m", "label"},
          .rows = {}};
  std::vector<const Structure*> ranked;
  for (const Structure& s : result.structures) ranked.push_back(&s);
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](auto* a, auto* b) { return a->rank < b->rank; });
  for (const Structure* s : ranked) {
    if (static_cast<int>(t.rows.size()) >= max_rows) break;
    t.rows.push_back({absl::StrCat(s->rank), absl::StrFormat("%.3f", s->score),
                      absl::StrFormat("[%d,%d,%d,%d]", s->box.x_min,
                                      s->box.y_min, s->box.x_max, s->box.y_max),
                      absl::StrCat(s->pixel_count),
                      absl::StrFormat("(%.3f,%.3f,%.3f)", s->centroid.x(),
                                      s->centroid.y(), s->centroid.z()),
                      StructureLabel(result, *s)});
  }
  return t;
}

Table DetectionTable(const FrameResult& result) {
  Table t{.header = {"label", "confidence", "inliers", "pose", "translation_m",
                     "rotation_xyzw", "reproj_px", "pose_inliers"},
          .rows = {}};
  for (const Detection& d : result.detections) {
    std::vector<std::string> row = {d.label,
                                    absl::StrFormat("%.2f", d.confidence),
                                    absl::StrCat(d.inlier_count)};
    if (!d.pose.has_value()) {
      row.insert(row.end(), {"none", "-", "-", "-", "-"});
    } else {
      const ObjectPose& p = *d.pose;
      const Eigen::Quaternionf& q = p.rotation;
      row.insert(
          row.end(),
          {p.source == PoseSource::kFramePlane ? "frame_plane" : "model_points",
           absl::StrFormat("(%.3f,%.3f,%.3f)", p.translation_m.x(),
                           p.translation_m.y(), p.translation_m.z()),
           absl::StrFormat("(%.3f,%.3f,%.3f,%.3f)", q.x(), q.y(), q.z(), q.w()),
           absl::StrFormat("%.2f", p.reprojection_error_px),
           absl::StrCat(p.inlier_count)});
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

Table LatencyTable(const std::string& name, const LatencySummary& s) {
  return Table{
      .header = {"latency", "count", "mean_ms", "p50_ms", "p90_ms", "p95_ms",
                 "p99_ms", "max_ms"},
      .rows = {
          {name, absl::StrCat(s.count), absl::StrFormat("%.1f", s.mean_ms),
           absl::StrFormat("%.1f", s.p50_ms), absl::StrFormat("%.1f", s.p90_ms),
           absl::StrFormat("%.1f", s.p95_ms), absl::StrFormat("%.1f", s.p99_ms),
           absl::StrFormat("%.1f", s.max_ms)}}};
}

double MsBetween(std::chrono::steady_clock::time_point a,
                 std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace client_internal
}  // namespace discern::client
