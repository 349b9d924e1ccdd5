// File: server/proto_conversions.cc

#include "server/proto_conversions.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "opencv2/imgproc.hpp"

namespace discern::server {
namespace {

using wire::FromProto;
using wire::Invalid;
using wire::Prefixed;
using wire::StructureRoleFromProto;
using wire::StructureRoleToProto;
using wire::ToEigen;
using wire::ToProto;

}  // namespace

// --- Options
// --------------------------------------------------------------------------------------------------

v1::Pipeline PipelineToProto(pipeline::PipelineKind kind) {
  switch (kind) {
    case pipeline::PipelineKind::kStructureDiscovery:
      return v1::PIPELINE_STRUCTURE_DISCOVERY;
    case pipeline::PipelineKind::kTabletop:
      return v1::PIPELINE_TABLETOP;
    case pipeline::PipelineKind::kHoughMeanShift:
      return v1::PIPELINE_HOUGH_MEAN_SHIFT;
  }
  return v1::PIPELINE_UNSPECIFIED;
}

absl::StatusOr<pipeline::PipelineKind> PipelineFromProto(
    v1::Pipeline proto, const std::string& field) {
  switch (proto) {
    case v1::PIPELINE_STRUCTURE_DISCOVERY:
      return pipeline::PipelineKind::kStructureDiscovery;
    case v1::PIPELINE_TABLETOP:
      return pipeline::PipelineKind::kTabletop;
    case v1::PIPELINE_HOUGH_MEAN_SHIFT:
      return pipeline::PipelineKind::kHoughMeanShift;
    default:
      return Invalid(
          field, absl::StrCat("unknown pipeline ", static_cast<int>(proto)));
  }
}

absl::StatusOr<pipeline::PipelineOptions> OptionsFromProto(
    const v1::AnalyzeOptions& proto) {
  pipeline::PipelineOptions options;
  if (proto.pipelines_size() > 0) {
    options.pipelines.clear();
    for (int i = 0; i < proto.pipelines_size(); ++i) {
      DISCERN_ASSIGN_OR_RETURN(
          pipeline::PipelineKind kind,
          PipelineFromProto(proto.pipelines(i),
                            absl::StrCat("options.pipelines[", i, "]")));
      options.pipelines.push_back(kind);
    }
  }
  if (proto.has_recognition())
    options.recognition = proto.recognition().value();
  if (proto.top_n() > static_cast<uint32_t>(std::numeric_limits<int>::max())) {
    return Invalid("options.top_n", "too large");
  }
  options.top_n = static_cast<int>(proto.top_n());
  if (proto.has_include_masks())
    options.include_masks = proto.include_masks().value();
  if (proto.has_include_label_image())
    options.include_label_image = proto.include_label_image().value();
  if (proto.has_include_features())
    options.include_features = proto.include_features().value();
  if (proto.has_include_object_image())
    options.include_object_image = proto.include_object_image().value();
  for (int i = 0; i < proto.roles_size(); ++i) {
    DISCERN_ASSIGN_OR_RETURN(
        StructureRole role,
        StructureRoleFromProto(static_cast<v1::StructureRole>(proto.roles(i)),
                               absl::StrCat("options.roles[", i, "]")));
    if (std::find(options.roles.begin(), options.roles.end(), role) ==
        options.roles.end())
      options.roles.push_back(role);
  }
  // Sorted by name, so that the same map always applies in the same order.
  std::vector<std::pair<std::string, double>> params(proto.parameters().begin(),
                                                     proto.parameters().end());
  std::sort(params.begin(), params.end());
  options.parameters = std::move(params);
  absl::Status valid = pipeline::Validate(options);
  if (!valid.ok()) return wire::UnderField(valid, "options");
  return options;
}

void OptionsToProto(const pipeline::PipelineOptions& options,
                    v1::AnalyzeOptions* proto) {
  proto->clear_pipelines();
  for (pipeline::PipelineKind kind : options.pipelines)
    proto->add_pipelines(PipelineToProto(kind));
  if (options.recognition.has_value()) {
    proto->mutable_recognition()->set_value(*options.recognition);
  } else {
    proto->clear_recognition();
  }
  proto->set_top_n(static_cast<uint32_t>(std::max(0, options.top_n)));
  proto->mutable_include_masks()->set_value(options.include_masks);
  proto->mutable_include_label_image()->set_value(options.include_label_image);
  proto->mutable_include_features()->set_value(options.include_features);
  proto->mutable_include_object_image()->set_value(
      options.include_object_image);
  proto->clear_roles();
  for (StructureRole role : options.roles)
    proto->add_roles(StructureRoleToProto(role));
  proto->clear_parameters();
  for (const auto& [name, value] : options.parameters)
    (*proto->mutable_parameters())[name] = value;
}

// --- Results
// --------------------------------------------------------------------------------------------------

absl::Status SceneResultToProto(const pipeline::SceneResult& scene,
                                v1::AnalyzeResult* proto) {
  proto->set_frame_id(scene.frame_id);
  proto->set_timestamp_ns(scene.timestamp_ns);
  proto->set_image_width(scene.image_width);
  proto->set_image_height(scene.image_height);
  for (size_t i = 0; i < scene.structures.size(); ++i) {
    const Structure& s = scene.structures[i];
    const pipeline::PipelineKind kind =
        i < scene.structure_pipelines.size()
            ? scene.structure_pipelines[i]
            : pipeline::PipelineKind::kStructureDiscovery;
    v1::Structure* out = proto->add_structures();
    StructureToProto(s, PipelineToProto(kind), /*include_mask=*/true,
                     scene.image_width, scene.image_height, out);
    if (s.detection >= 0 &&
        s.detection < static_cast<int>(scene.detections.size())) {
      out->set_label(scene.detections[s.detection].label);
    }
  }
  for (size_t i = 0; i < scene.planes.size(); ++i) {
    PlaneToProto(scene.planes[i],
                 PipelineToProto(i < scene.plane_pipelines.size()
                                     ? scene.plane_pipelines[i]
                                     : pipeline::PipelineKind::kTabletop),
                 proto->add_planes());
  }
  for (const Detection& d : scene.detections)
    DetectionToProto(d, proto->add_detections());
  if (!scene.labels.empty()) {
    DISCERN_ASSIGN_OR_RETURN(*proto->mutable_label_image_png(),
                             LabelImageToPng(scene.labels));
  }
  if (!scene.object_labels.empty()) {
    DISCERN_ASSIGN_OR_RETURN(*proto->mutable_object_image_png(),
                             LabelImageToPng(scene.object_labels));
  }
  proto->set_object_count(static_cast<uint32_t>(scene.object_count));
  for (const StageTiming& t : scene.timings) {
    v1::StageTiming* out = proto->add_timings();
    out->set_stage(t.stage);
    out->set_ms(t.ms);
  }
  for (const std::string& w : scene.warnings) proto->add_warnings(w);
  return absl::OkStatus();
}

absl::StatusOr<pipeline::SceneResult> SceneResultFromProto(
    const v1::AnalyzeResult& proto) {
  pipeline::SceneResult scene;
  scene.frame_id = proto.frame_id();
  scene.timestamp_ns = proto.timestamp_ns();
  scene.image_width = static_cast<int>(proto.image_width());
  scene.image_height = static_cast<int>(proto.image_height());
  for (int i = 0; i < proto.structures_size(); ++i) {
    DISCERN_ASSIGN_OR_RETURN(
        Structure s, StructureFromProto(proto.structures(i),
                                        absl::StrCat("structures[", i, "]")));
    scene.structures.push_back(std::move(s));
    DISCERN_ASSIGN_OR_RETURN(
        pipeline::PipelineKind kind,
        PipelineFromProto(proto.structures(i).pipeline(),
                          absl::StrCat("structures[", i, "].pipeline")));
    scene.structure_pipelines.push_back(kind);
  }
  for (int i = 0; i < proto.planes_size(); ++i) {
    DISCERN_ASSIGN_OR_RETURN(
        Plane p,
        PlaneFromProto(proto.planes(i), absl::StrCat("planes[", i, "]")));
    scene.planes.push_back(std::move(p));
    DISCERN_ASSIGN_OR_RETURN(
        pipeline::PipelineKind kind,
        PipelineFromProto(proto.planes(i).pipeline(),
                          absl::StrCat("planes[", i, "].pipeline")));
    scene.plane_pipelines.push_back(kind);
  }
  for (const v1::Detection& d : proto.detections())
    scene.detections.push_back(DetectionFromProto(d));
  if (!proto.label_image_png().empty()) {
    DISCERN_ASSIGN_OR_RETURN(scene.labels,
                             LabelImageFromPng(proto.label_image_png()));
  }
  if (!proto.object_image_png().empty()) {
    DISCERN_ASSIGN_OR_RETURN(scene.object_labels,
                             LabelImageFromPng(proto.object_image_png()));
  }
  scene.object_count = static_cast<int>(proto.object_count());
  for (const v1::StageTiming& t : proto.timings())
    scene.timings.push_back(StageTiming{t.stage(), t.ms()});
  for (const std::string& w : proto.warnings()) scene.warnings.push_back(w);
  return scene;
}

// --- Object models
// --------------------------------------------------------------------------------------------

absl::StatusOr<recognition::TrainingImage> TrainingImageFromProto(
    const v1::TrainingImage& proto, const std::string& field) {
  recognition::TrainingImage out;
  if (!proto.has_image()) return Invalid(field + ".image", "missing");
  DISCERN_ASSIGN_OR_RETURN(DecodedColor color,
                           ColorFromProto(proto.image(), field + ".image"));
  if (color.format == ColorFormat::kBgr8) {
    cv::Mat rgb;
    cv::cvtColor(color.image, rgb, cv::COLOR_BGR2RGB);
    color.image = rgb;
  }
  out.image = color.image;
  switch (proto.region().region_case()) {
    case v1::ImageRegion::kMask: {
      DISCERN_ASSIGN_OR_RETURN(
          out.mask, RleToMask(proto.region().mask(), field + ".region.mask",
                              out.image.cols, out.image.rows));
      if (out.mask.size() != out.image.size()) {
        return Invalid(field + ".region.mask",
                       absl::StrCat("size ", out.mask.cols, "x", out.mask.rows,
                                    " differs from the image's ",
                                    out.image.cols, "x", out.image.rows));
      }
      break;
    }
    case v1::ImageRegion::kBox: {
      out.box = FromProto(proto.region().box());
      const PixelBox& b = *out.box;
      if (b.empty() || b.x_min < 0 || b.y_min < 0 ||
          b.x_max >= out.image.cols || b.y_max >= out.image.rows) {
        return Invalid(
            field + ".region.box",
            absl::StrCat("[", b.x_min, ", ", b.y_min, ", ", b.x_max, ", ",
                         b.y_max, "] is empty or leaves the ", out.image.cols,
                         "x", out.image.rows, " image"));
      }
      break;
    }
    case v1::ImageRegion::REGION_NOT_SET:
      break;
  }
  if (proto.has_depth() &&
      proto.depth().data_case() != v1::RangeData::DATA_NOT_SET) {
    DISCERN_ASSIGN_OR_RETURN(out.depth_m,
                             DepthFromProto(proto.depth(), field + ".depth"));
    if (!proto.has_intrinsics())
      return Invalid(field + ".intrinsics", "missing (required with depth)");
    DISCERN_ASSIGN_OR_RETURN(
        out.intrinsics,
        IntrinsicsFromProto(proto.intrinsics(), field + ".intrinsics"));
    if (out.depth_m.size() != out.image.size()) {
      return Invalid(
          field + ".depth",
          absl::StrCat("size ", out.depth_m.cols, "x", out.depth_m.rows,
                       " differs from the image's ", out.image.cols, "x",
                       out.image.rows));
    }
  } else if (proto.has_intrinsics()) {
    DISCERN_ASSIGN_OR_RETURN(
        out.intrinsics,
        IntrinsicsFromProto(proto.intrinsics(), field + ".intrinsics"));
  }
  return out;
}

void ObjectModelToProto(const recognition::ObjectModel& model,
                        int64_t created_unix_ms, bool include_views,
                        v1::ObjectModel* proto) {
  proto->set_model_id(model.id);
  proto->set_label(model.label);
  proto->set_view_count(static_cast<uint32_t>(model.views.size()));
  proto->set_keypoint_count(static_cast<uint32_t>(model.KeypointCount()));
  bool has_3d = false;
  for (const recognition::TrainingView& v : model.views)
    has_3d = has_3d || !v.points_3d.empty();
  proto->set_has_3d(has_3d);
  proto->set_created_unix_ms(created_unix_ms);
  if (!include_views) return;
  for (const recognition::TrainingView& v : model.views) {
    v1::ModelView* out = proto->add_views();
    out->set_width(v.image_size.width);
    out->set_height(v.image_size.height);
    out->set_keypoint_count(static_cast<uint32_t>(v.keypoints.size()));
    for (const Eigen::Vector2f& p : v.outline) {
      v1::Point2* q = out->add_outline();
      q->set_x(p.x());
      q->set_y(p.y());
    }
  }
}

void ModelSummaryToProto(const store::ModelSummary& summary,
                         v1::ObjectModel* proto) {
  proto->set_model_id(summary.id);
  proto->set_label(summary.label);
  proto->set_view_count(static_cast<uint32_t>(std::max(0, summary.view_count)));
  proto->set_keypoint_count(
      static_cast<uint32_t>(std::max(0, summary.keypoint_count)));
  proto->set_created_unix_ms(summary.created_unix_ms);
}

store::ModelSummary ModelSummaryFromProto(const v1::ObjectModel& proto) {
  return store::ModelSummary{
      .id = proto.model_id(),
      .label = proto.label(),
      .view_count = static_cast<int>(proto.view_count()),
      .keypoint_count = static_cast<int>(proto.keypoint_count()),
      .created_unix_ms = proto.created_unix_ms()};
}

}  // namespace discern::server
