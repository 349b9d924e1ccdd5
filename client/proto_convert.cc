#include "client/proto_convert.h"

#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/rle.h"
#include "core/io/image_io.h"
#include "opencv2/imgcodecs.hpp"

namespace discern::client {
namespace {

Eigen::Vector3f FromProto(const v1::Vector3& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()),
          static_cast<float>(v.z())};
}

PixelBox FromProto(const v1::BoundingBox& b) {
  return {b.x_min(), b.y_min(), b.x_max(), b.y_max()};
}

std::vector<Eigen::Vector2f> FromProto(
    const google::protobuf::RepeatedPtrField<v1::Point2>& points) {
  std::vector<Eigen::Vector2f> out;
  out.reserve(points.size());
  for (const v1::Point2& p : points) out.emplace_back(p.x(), p.y());
  return out;
}

Modality FromProto(v1::Modality m) {
  switch (m) {
    case v1::MODALITY_RANGE:
      return Modality::kRange;
    case v1::MODALITY_MERGED:
      return Modality::kMerged;
    case v1::MODALITY_TABLETOP:
      return Modality::kTabletop;
    case v1::MODALITY_HOUGH_MEAN_SHIFT:
      return Modality::kHoughMeanShift;
    default:
      return Modality::kImage;
  }
}

PlaneRole FromProto(v1::PlaneRole r) {
  switch (r) {
    case v1::PLANE_ROLE_SUPPORT:
      return PlaneRole::kSupport;
    case v1::PLANE_ROLE_BACKGROUND:
      return PlaneRole::kBackground;
    default:
      return PlaneRole::kUnknown;
  }
}

v1::PixelFormat ToProto(ColorFormat f) {
  switch (f) {
    case ColorFormat::kRgb8:
      return v1::PIXEL_FORMAT_RGB8;
    case ColorFormat::kBgr8:
      return v1::PIXEL_FORMAT_BGR8;
    case ColorFormat::kMono8:
      return v1::PIXEL_FORMAT_MONO8;
  }
  return v1::PIXEL_FORMAT_UNSPECIFIED;
}

std::string MatBytes(const cv::Mat& m) {
  const size_t row = m.cols * m.elemSize();
  std::string out(row * m.rows, '\0');
  for (int y = 0; y < m.rows; ++y)
    std::memcpy(out.data() + row * y, m.ptr(y), row);
  return out;
}

}  // namespace

v1::CameraIntrinsics IntrinsicsToProto(const CameraIntrinsics& k) {
  v1::CameraIntrinsics out;
  out.set_width(k.width);
  out.set_height(k.height);
  out.set_fx(k.fx);
  out.set_fy(k.fy);
  out.set_cx(k.cx);
  out.set_cy(k.cy);
  if (k.HasDistortion()) {
    for (double d : k.distortion) out.add_distortion(d);
  }
  return out;
}

absl::StatusOr<v1::Frame> FrameToProto(const RgbdFrame& frame,
                                       const WireOptions& options) {
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  v1::Frame out;
  out.set_frame_id(frame.frame_id);
  out.set_timestamp_ns(frame.timestamp_ns);
  *out.mutable_color_intrinsics() = IntrinsicsToProto(frame.color_intrinsics);
  if (options.encode_png) {
    absl::StatusOr<std::string> png = io::EncodePng(
        frame.color_format == ColorFormat::kBgr8 ? ColorAsRgb(frame)
                                                 : frame.color);
    if (!png.ok()) return png.status();
    out.mutable_color()->mutable_encoded()->set_encoding(
        v1::IMAGE_ENCODING_PNG);
    out.mutable_color()->mutable_encoded()->set_data(*std::move(png));
  } else {
    v1::RawImage* raw = out.mutable_color()->mutable_raw();
    raw->set_width(frame.color.cols);
    raw->set_height(frame.color.rows);
    raw->set_format(ToProto(frame.color_format));
    raw->set_data(MatBytes(frame.color));
  }
  switch (frame.range_kind) {
    case RangeKind::kNone:
      break;
    case RangeKind::kDepthImage: {
      *out.mutable_range_intrinsics() =
          IntrinsicsToProto(frame.range_intrinsics);
      if (options.encode_png) {
        absl::StatusOr<std::string> png =
            io::EncodeDepthPng(frame.depth, io::kMillimetreDepthUnitsPerMetre);
        if (!png.ok()) return png.status();
        out.mutable_range()->mutable_depth_png()->set_png(*std::move(png));
        out.mutable_range()->mutable_depth_png()->set_units_per_metre(
            io::kMillimetreDepthUnitsPerMetre);
      } else {
        v1::RawDepth* raw = out.mutable_range()->mutable_raw_depth();
        raw->set_width(frame.depth.cols);
        raw->set_height(frame.depth.rows);
        raw->set_format(v1::DEPTH_FORMAT_FLOAT32);
        raw->set_units_per_metre(1.0);
        raw->set_data(MatBytes(frame.depth));  // x86 and ARM hosts are
                                               // little-endian, as the wire is
      }
      break;
    }
    case RangeKind::kPoints: {
      const PointCloud& cloud = frame.points;
      v1::PointSet* points = out.mutable_range()->mutable_points();
      std::string xyz(cloud.size() * 12, '\0');
      for (size_t i = 0; i < cloud.size(); ++i)
        std::memcpy(xyz.data() + 12 * i, cloud.points[i].data(), 12);
      points->set_xyz(std::move(xyz));
      points->set_width(cloud.width);
      points->set_height(cloud.height);
      if (cloud.HasColors()) {
        std::string rgb(cloud.size() * 3, '\0');
        for (size_t i = 0; i < cloud.size(); ++i) {
          rgb[3 * i] = static_cast<char>(cloud.colors[i].r);
          rgb[3 * i + 1] = static_cast<char>(cloud.colors[i].g);
          rgb[3 * i + 2] = static_cast<char>(cloud.colors[i].b);
        }
        points->set_rgb(std::move(rgb));
      }
      if (frame.range_intrinsics.width > 0)
        *out.mutable_range_intrinsics() =
            IntrinsicsToProto(frame.range_intrinsics);
      break;
    }
  }
  if (!frame.range_to_color.isApprox(Eigen::Isometry3d::Identity())) {
    v1::Matrix4x4* m = out.mutable_range_to_color()->mutable_matrix();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c)
        m->add_values(frame.range_to_color.matrix()(r, c));
    }
  }
  return out;
}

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
    Structure s;
    s.rank = static_cast<int>(in.rank());
    s.score = in.score();
    s.modality = FromProto(in.modality());
    s.threshold_k = in.k();
    for (const auto& [name, value] : in.features())
      s.features.emplace_back(name, value);
    std::sort(
        s.features.begin(),
        s.features.end());  // map order is unspecified; keep output stable
    s.box = FromProto(in.box());
    s.pixel_count = static_cast<int>(in.pixel_count());
    s.point_count = static_cast<int>(in.point_count());
    s.centroid = FromProto(in.centroid());
    s.box3d.center = FromProto(in.box_3d().center());
    for (int a = 0; a < in.box_3d().axes_size() && a < 3; ++a)
      s.box3d.axes.col(a) = FromProto(in.box_3d().axes(a));
    s.box3d.extent = FromProto(in.box_3d().extent_m());
    s.detection = in.detection_index();
    if (s.detection >= result.detections_size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.structures[", i, "].detection_index: ", s.detection,
          " but there are ", result.detections_size(), " detections"));
    }
    if (in.has_mask()) {
      const CocoRle rle{
          .height = static_cast<int>(in.mask().height()),
          .width = static_cast<int>(in.mask().width()),
          .counts = {in.mask().counts().begin(), in.mask().counts().end()}};
      if (rle.height != out.image_height || rle.width != out.image_width) {
        return absl::InvalidArgumentError(
            absl::StrCat("result.structures[", i, "].mask: size ", rle.width,
                         "x", rle.height, " is not the image's ",
                         out.image_width, "x", out.image_height));
      }
      absl::StatusOr<cv::Mat> full = DecodeRle(rle);
      if (!full.ok()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "result.structures[", i, "].mask: ", full.status().message()));
      }
      // The box is the mask's own bounding box, so the crop loses nothing.
      s.box = RleBoundingBox(rle);
      if (!s.box.empty())
        s.mask = (*full)(cv::Rect(s.box.x_min, s.box.y_min, s.box.width(),
                                  s.box.height()))
                     .clone();
    } else if (!s.box.empty()) {
      s.mask = cv::Mat(s.box.height(), s.box.width(), CV_8UC1,
                       cv::Scalar(255));  // no mask asked: the box
    }
    kept_index[i] = static_cast<int>(out.structures.size());
    out.structures.push_back(std::move(s));
  }
  for (int i = 0; i < result.planes_size(); ++i) {
    const v1::Plane& in = result.planes(i);
    Plane p;
    for (int c = 0; c < in.coefficients_size() && c < 4; ++c)
      p.coefficients[c] = static_cast<float>(in.coefficients(c));
    p.inlier_count = static_cast<int>(in.inlier_count());
    p.role = FromProto(in.role());
    p.outline = FromProto(in.outline());
    out.planes.push_back(std::move(p));
  }
  for (int i = 0; i < result.detections_size(); ++i) {
    const v1::Detection& in = result.detections(i);
    Detection d;
    d.label = in.label();
    d.model_id = in.model_id();
    d.confidence = in.confidence();
    d.inlier_count = static_cast<int>(in.inlier_count());
    d.quad = FromProto(in.quad());
    d.box = FromProto(in.box());
    d.has_3d = in.has_3d();
    d.centroid = FromProto(in.centroid());
    d.extent = FromProto(in.extent_m());
    if (in.structure_index() >= result.structures_size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.detections[", i, "].structure_index: ", in.structure_index(),
          " out of range"));
    }
    d.structure =
        in.structure_index() >= 0 ? kept_index[in.structure_index()] : -1;
    out.detections.push_back(std::move(d));
  }
  if (!result.label_image_png().empty()) {
    const std::string& png = result.label_image_png();
    cv::Mat labels;
    try {
      labels = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1,
                                    const_cast<char*>(png.data())),
                            cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      return absl::InvalidArgumentError(
          absl::StrCat("result.label_image_png: ", e.what()));
    }
    if (labels.type() != CV_16UC1 || labels.cols != out.image_width ||
        labels.rows != out.image_height) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result.label_image_png: must be a 16-bit one-channel PNG of ",
          out.image_width, "x", out.image_height));
    }
    out.label_image = labels;
  }
  return out;
}

absl::Status FromFrameError(const v1::FrameError& error) {
  if (error.code() == 0) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(error.code()),
                      error.message());
}

}  // namespace discern::client
