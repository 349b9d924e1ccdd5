#include "client/proto_convert.h"

#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"

namespace discern::client {

absl::StatusOr<FrameResult> FrameResultFromProto(
    const v1::AnalyzeResult& result, const ResultOptions& options) {
  FrameResult out;
  out.frame_id = result.frame_id();
  out.timestamp_ns = result.timestamp_ns();
  out.image_width = static_cast<int>(result.image_width());
  out.image_height = static_cast<int>(result.image_height());
  if (out.image_width <= 0 || out.image_height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("result.image_width/image_height: must be positive, got ",
                     out.image_width, "x", out.image_height));
  }
  for (const v1::StageTiming& t : result.timings())
    out.timings.push_back({t.stage(), t.ms()});
  out.warnings.assign(result.warnings().begin(), result.warnings().end());
  out.dropped_frames = static_cast<int>(result.dropped_frames_before());

  v1::Pipeline pipeline = options.pipeline;
  if (pipeline == v1::PIPELINE_UNSPECIFIED && result.structures_size() > 0)
    pipeline = result.structures(0).pipeline();
  std::vector<int> kept_index(result.structures_size(), -1);
  for (int i = 0; i < result.structures_size(); ++i) {
    const v1::Structure& in = result.structures(i);
    if (in.pipeline() != pipeline) continue;
    const std::string field = absl::StrCat("result.structures[", i, "]");
    if (in.has_mask() &&
        (static_cast<int>(in.mask().width()) != out.image_width ||
         static_cast<int>(in.mask().height()) != out.image_height)) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ".mask: size ", in.mask().width(), "x", in.mask().height(),
          " is not the image's ", out.image_width, "x", out.image_height));
    }
    absl::StatusOr<Structure> s = wire::StructureFromProto(in, field);
    if (!s.ok()) return s.status();
    if (s->detection >= result.detections_size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ".detection_index: ", s->detection, " but there are ",
          result.detections_size(), " detections"));
    }
    if (!in.has_mask() && !s->box.empty()) {
      s->mask = cv::Mat(s->box.height(), s->box.width(), CV_8UC1,
                        cv::Scalar(255));  // no mask asked: the box
    }
    kept_index[i] = static_cast<int>(out.structures.size());
    out.structures.push_back(*std::move(s));
  }
  for (int i = 0; i < result.planes_size(); ++i) {
    absl::StatusOr<Plane> p = wire::PlaneFromProto(
        result.planes(i), absl::StrCat("result.planes[", i, "]"));
    if (!p.ok()) return p.status();
    out.planes.push_back(*std::move(p));
  }
  for (int i = 0; i < result.detections_size(); ++i) {
    const v1::Detection& in = result.detections(i);
    Detection d = wire::DetectionFromProto(in);
    if (in.structure_index() >= result.structures_size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.detections[", i, "].structure_index: ", in.structure_index(),
          " out of range"));
    }
    if (in.has_pose()) {
      const v1::Quaternion& q = in.pose().rotation();
      const double norm = std::sqrt(q.x() * q.x() + q.y() * q.y() +
                                    q.z() * q.z() + q.w() * q.w());
      if (!(std::abs(norm - 1.0) < 1e-3)) {
        return absl::InvalidArgumentError(
            absl::StrCat("result.detections[", i, "].pose.rotation: norm ",
                         norm, ", not a unit quaternion"));
      }
    }
    d.structure =
        in.structure_index() >= 0 ? kept_index[in.structure_index()] : -1;
    out.detections.push_back(std::move(d));
  }
  if (!result.label_image_png().empty()) {
    absl::StatusOr<LabelImage> ranks =
        wire::LabelImageFromPng(result.label_image_png());
    if (!ranks.ok()) return wire::Prefixed(ranks.status(), "result");
    if (ranks->cols != out.image_width || ranks->rows != out.image_height) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.label_image_png: ", ranks->cols, "x", ranks->rows,
          " is not the image's ", out.image_width, "x", out.image_height));
    }
    ranks->convertTo(out.label_image, CV_16UC1, 1.0, 1.0);  // 1 + rank, 0 none
  }
  if (!result.object_image_png().empty()) {
    absl::StatusOr<LabelImage> objects =
        wire::LabelImageFromPng(result.object_image_png());
    if (!objects.ok()) return wire::Prefixed(objects.status(), "result");
    if (objects->cols != out.image_width || objects->rows != out.image_height) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.object_image_png: ", objects->cols, "x", objects->rows,
          " is not the image's ", out.image_width, "x", out.image_height));
    }
    objects->convertTo(out.object_image, CV_16UC1, 1.0, 1.0);
  }
  out.object_count = static_cast<int>(result.object_count());
  return out;
}

absl::Status FromFrameError(const v1::FrameError& error) {
  if (error.code() == 0) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(error.code()),
                      error.message());
}

}  // namespace discern::client
