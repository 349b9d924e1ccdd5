// File: proto/wire_conversions.cc

#include "proto/wire_conversions.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "core/common/default_intrinsics.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "opencv2/imgproc.hpp"

namespace discern::wire {
namespace {

constexpr uint32_t kMaxSide = 16384;

absl::Status CheckSize(uint32_t width, uint32_t height,
                       const std::string& field) {
  if (width == 0 || height == 0) {
    return Invalid(field,
                   absl::StrCat("size ", width, "x", height,
                                " is empty (width and height must be > 0)"));
  }
  if (width > kMaxSide || height > kMaxSide) {
    return Invalid(field, absl::StrCat("size ", width, "x", height, " exceeds ",
                                       kMaxSide, " pixels per side"));
  }
  return absl::OkStatus();
}

// Checks stride and data length of a raw image; returns the effective stride in
// bytes.
absl::StatusOr<size_t> CheckRawLayout(uint32_t width, uint32_t height,
                                      uint32_t stride_bytes,
                                      size_t element_bytes, size_t data_bytes,
                                      const std::string& field) {
  DISCERN_RETURN_IF_ERROR(CheckSize(width, height, field));
  const size_t row = static_cast<size_t>(width) * element_bytes;
  const size_t stride = stride_bytes == 0 ? row : stride_bytes;
  if (stride < row) {
    return Invalid(
        field + ".stride_bytes",
        absl::StrCat(stride_bytes,
                     " is less than width * bytes per pixel = ", row));
  }
  const size_t needed = stride * (height - 1) + row;
  if (data_bytes < needed) {
    return Invalid(
        field + ".data",
        absl::StrCat("holds ", data_bytes, " bytes but ", width, "x", height,
                     " with stride ", stride, " needs ", needed));
  }
  if (data_bytes > stride * height) {
    return Invalid(
        field + ".data",
        absl::StrCat("holds ", data_bytes,
                     " bytes, more than stride * height = ", stride * height));
  }
  return stride;
}

int BytesPerPixel(v1::PixelFormat format) {
  return format == v1::PIXEL_FORMAT_MONO8 ? 1 : 3;
}

void ToProto(const Eigen::Vector3f& v, v1::Vector3* p) {
  p->set_x(v.x());
  p->set_y(v.y());
  p->set_z(v.z());
}

v1::Modality ModalityToProto(Modality m) {
  switch (m) {
    case Modality::kImage:
      return v1::MODALITY_IMAGE;
    case Modality::kRange:
      return v1::MODALITY_RANGE;
    case Modality::kMerged:
      return v1::MODALITY_MERGED;
    case Modality::kTabletop:
      return v1::MODALITY_TABLETOP;
    case Modality::kHoughMeanShift:
      return v1::MODALITY_HOUGH_MEAN_SHIFT;
    case Modality::kObject:
      return v1::MODALITY_OBJECT;
  }
  return v1::MODALITY_UNSPECIFIED;
}

absl::StatusOr<Modality> ModalityFromProto(v1::Modality m,
                                           const std::string& field) {
  switch (m) {
    case v1::MODALITY_IMAGE:
      return Modality::kImage;
    case v1::MODALITY_RANGE:
      return Modality::kRange;
    case v1::MODALITY_MERGED:
      return Modality::kMerged;
    case v1::MODALITY_TABLETOP:
      return Modality::kTabletop;
    case v1::MODALITY_HOUGH_MEAN_SHIFT:
      return Modality::kHoughMeanShift;
    case v1::MODALITY_OBJECT:
      return Modality::kObject;
    default:
      return Invalid(field,
                     absl::StrCat("unknown modality ", static_cast<int>(m)));
  }
}

v1::PlaneRole RoleToProto(PlaneRole r) {
  switch (r) {
    case PlaneRole::kSupport:
      return v1::PLANE_ROLE_SUPPORT;
    case PlaneRole::kBackground:
      return v1::PLANE_ROLE_BACKGROUND;
    case PlaneRole::kUnknown:
      break;
  }
  return v1::PLANE_ROLE_UNSPECIFIED;
}

}  // namespace

v1::StructureRole StructureRoleToProto(StructureRole r) {
  switch (r) {
    case StructureRole::kObject:
      return v1::STRUCTURE_ROLE_OBJECT;
    case StructureRole::kSupport:
      return v1::STRUCTURE_ROLE_SUPPORT;
    case StructureRole::kBackground:
      return v1::STRUCTURE_ROLE_BACKGROUND;
    case StructureRole::kUnknown:
      break;
  }
  return v1::STRUCTURE_ROLE_UNKNOWN;
}

absl::StatusOr<StructureRole> StructureRoleFromProto(v1::StructureRole r,
                                                     const std::string& field) {
  switch (r) {
    case v1::STRUCTURE_ROLE_UNKNOWN:
      return StructureRole::kUnknown;
    case v1::STRUCTURE_ROLE_OBJECT:
      return StructureRole::kObject;
    case v1::STRUCTURE_ROLE_SUPPORT:
      return StructureRole::kSupport;
    case v1::STRUCTURE_ROLE_BACKGROUND:
      return StructureRole::kBackground;
    default:
      break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": unknown structure role ", static_cast<int>(r)));
}

namespace {

PlaneRole RoleFromProto(v1::PlaneRole r) {
  if (r == v1::PLANE_ROLE_SUPPORT) return PlaneRole::kSupport;
  if (r == v1::PLANE_ROLE_BACKGROUND) return PlaneRole::kBackground;
  return PlaneRole::kUnknown;
}

template <typename T>
T LoadLittleEndian(const char* p) {
  T v;
  std::memcpy(
      &v, p,
      sizeof(T));  // the supported targets (x86-64, aarch64) are little-endian
  return v;
}

absl::StatusOr<PointCloud> PointsFromProto(const v1::PointSet& proto,
                                           const std::string& field) {
  if (proto.xyz().size() % 12 != 0) {
    return Invalid(field + ".xyz",
                   absl::StrCat(proto.xyz().size(),
                                " bytes is not a multiple of 12 (3 float32)"));
  }
  const size_t count = proto.xyz().size() / 12;
  if (count == 0) return Invalid(field + ".xyz", "holds no points");
  PointCloud cloud;
  cloud.points.resize(count);
  const char* data = proto.xyz().data();
  for (size_t i = 0; i < count; ++i) {
    Eigen::Vector3f p(LoadLittleEndian<float>(data + 12 * i),
                      LoadLittleEndian<float>(data + 12 * i + 4),
                      LoadLittleEndian<float>(data + 12 * i + 8));
    const bool all_nan =
        std::isnan(p.x()) && std::isnan(p.y()) && std::isnan(p.z());
    if (!all_nan && !IsValidPoint(p)) {
      return Invalid(
          field + ".xyz",
          absl::StrCat("point ", i, " has Inf or only some NaN coordinates"));
    }
    cloud.points[i] = p;
  }
  if (proto.height() > 1) {
    if (static_cast<uint64_t>(proto.width()) * proto.height() != count) {
      return Invalid(
          field, absl::StrCat("organized size ", proto.width(), "x",
                              proto.height(), " != ", count, " points in xyz"));
    }
    cloud.width = static_cast<int>(proto.width());
    cloud.height = static_cast<int>(proto.height());
  } else {
    cloud.width = static_cast<int>(count);
    cloud.height = 1;
  }
  if (!proto.rgb().empty()) {
    if (proto.rgb().size() != 3 * count) {
      return Invalid(field + ".rgb",
                     absl::StrCat("holds ", proto.rgb().size(),
                                  " bytes, expected 3 * ", count));
    }
    cloud.colors.resize(count);
    const auto* c = reinterpret_cast<const uint8_t*>(proto.rgb().data());
    for (size_t i = 0; i < count; ++i)
      cloud.colors[i] = Rgb8{c[3 * i], c[3 * i + 1], c[3 * i + 2]};
  }
  return cloud;
}

// The pixels of `m` row by row without padding.
std::string MatBytes(const cv::Mat& m) {
  const size_t row = static_cast<size_t>(m.cols) * m.elemSize();
  std::string out(row * m.rows, '\0');
  for (int y = 0; y < m.rows; ++y)
    std::memcpy(out.data() + row * y, m.ptr(y), row);
  return out;
}

}  // namespace

// --- Field helpers
// ------------------------------------------------------------------------------------------

absl::Status Invalid(const std::string& field, const std::string& reason) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", reason));
}

absl::Status Prefixed(const absl::Status& status, const std::string& field) {
  if (status.ok()) return status;
  return absl::Status(status.code(),
                      absl::StrCat(field, ": ", status.message()));
}

absl::Status UnderField(const absl::Status& status, const std::string& parent) {
  if (status.ok()) return status;
  // A message that starts with a field path ("pipelines[1]: ...",
  // "parameters[\"x\"]: ...") gets the parent in front of the path.
  const absl::string_view m = status.message();
  size_t i = 0;
  while (i < m.size() &&
         (absl::ascii_isalnum(m[i]) || m[i] == '_' || m[i] == '.' ||
          m[i] == '[' || m[i] == ']' || m[i] == '"'))
    ++i;
  if (i > 0 && absl::ascii_isalpha(m[0]) && m.substr(i, 2) == ": ")
    return absl::Status(status.code(), absl::StrCat(parent, ".", m));
  return Prefixed(status, parent);
}

Eigen::Vector3d ToEigen(const v1::Vector3& v) { return {v.x(), v.y(), v.z()}; }

void ToProto(const PixelBox& b, v1::BoundingBox* p) {
  p->set_x_min(b.x_min);
  p->set_y_min(b.y_min);
  p->set_x_max(b.x_max);
  p->set_y_max(b.y_max);
}

PixelBox FromProto(const v1::BoundingBox& p) {
  return PixelBox{p.x_min(), p.y_min(), p.x_max(), p.y_max()};
}

// --- Frames
// ---------------------------------------------------------------------------------------------------

absl::StatusOr<CameraIntrinsics> IntrinsicsFromProto(
    const v1::CameraIntrinsics& proto, const std::string& field) {
  DISCERN_RETURN_IF_ERROR(CheckSize(proto.width(), proto.height(), field));
  if (proto.distortion_size() > 5) {
    return Invalid(field + ".distortion",
                   absl::StrCat(proto.distortion_size(),
                                " values; at most 5 (k1 k2 p1 p2 k3)"));
  }
  CameraIntrinsics k;
  k.width = static_cast<int>(proto.width());
  k.height = static_cast<int>(proto.height());
  k.fx = proto.fx();
  k.fy = proto.fy();
  k.cx = proto.cx();
  k.cy = proto.cy();
  for (int i = 0; i < proto.distortion_size(); ++i)
    k.distortion[i] = proto.distortion(i);
  if (!(std::isfinite(k.fx) && k.fx > 0.0))
    return Invalid(field + ".fx",
                   absl::StrCat(k.fx, " must be finite and > 0"));
  if (!(std::isfinite(k.fy) && k.fy > 0.0))
    return Invalid(field + ".fy",
                   absl::StrCat(k.fy, " must be finite and > 0"));
  DISCERN_RETURN_IF_ERROR(Prefixed(Validate(k), field));
  return k;
}

void IntrinsicsToProto(const CameraIntrinsics& k, v1::CameraIntrinsics* proto) {
  proto->set_width(k.width);
  proto->set_height(k.height);
  proto->set_fx(k.fx);
  proto->set_fy(k.fy);
  proto->set_cx(k.cx);
  proto->set_cy(k.cy);
  proto->clear_distortion();
  if (k.HasDistortion()) {
    for (double d : k.distortion) proto->add_distortion(d);
  }
}

absl::StatusOr<Eigen::Isometry3d> TransformFromProto(
    const v1::RigidTransform& proto, const std::string& field) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  std::string sub = field;
  switch (proto.form_case()) {
    case v1::RigidTransform::FORM_NOT_SET:
      return Eigen::Isometry3d::Identity();
    case v1::RigidTransform::kMatrix: {
      sub = field + ".matrix.values";
      if (proto.matrix().values_size() != 16) {
        return Invalid(
            sub, absl::StrCat(proto.matrix().values_size(),
                              " values; a 4x4 row-major matrix needs 16"));
      }
      for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = proto.matrix().values(i);
      if (!m.allFinite()) return Invalid(sub, "has NaN or Inf entries");
      if (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 ||
          std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1.0) > 1e-9) {
        return Invalid(sub, "last row must be 0 0 0 1");
      }
      break;
    }
    case v1::RigidTransform::kRotationTranslation: {
      const v1::RotationTranslation& rt = proto.rotation_translation();
      if (rt.rotation_size() != 9) {
        return Invalid(
            field + ".rotation_translation.rotation",
            absl::StrCat(rt.rotation_size(),
                         " values; a 3x3 row-major rotation needs 9"));
      }
      if (rt.translation_m_size() != 3) {
        return Invalid(
            field + ".rotation_translation.translation_m",
            absl::StrCat(rt.translation_m_size(), " values; needs 3"));
      }
      for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = rt.rotation(i);
      for (int i = 0; i < 3; ++i) m(i, 3) = rt.translation_m(i);
      sub = field + ".rotation_translation";
      if (!m.allFinite()) return Invalid(sub, "has NaN or Inf entries");
      break;
    }
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double det = r.determinant();
  if (std::abs(det) < 1e-6)
    return Invalid(sub, "rotation is singular (determinant 0)");
  Eigen::Isometry3d t;
  t.matrix() = m;
  DISCERN_RETURN_IF_ERROR(Prefixed(ValidateRigidTransform(t), sub));
  return t;
}

void TransformToProto(const Eigen::Isometry3d& transform,
                      v1::RigidTransform* proto) {
  v1::Matrix4x4* m = proto->mutable_matrix();
  m->clear_values();
  for (int i = 0; i < 16; ++i) m->add_values(transform.matrix()(i / 4, i % 4));
}

absl::StatusOr<DecodedColor> ColorFromProto(const v1::ColorImage& proto,
                                            const std::string& field) {
  DecodedColor out;
  switch (proto.image_case()) {
    case v1::ColorImage::IMAGE_NOT_SET:
      return Invalid(field, "no image (set raw or encoded)");
    case v1::ColorImage::kRaw: {
      const v1::RawImage& raw = proto.raw();
      const std::string sub = field + ".raw";
      if (raw.format() != v1::PIXEL_FORMAT_RGB8 &&
          raw.format() != v1::PIXEL_FORMAT_BGR8 &&
          raw.format() != v1::PIXEL_FORMAT_MONO8) {
        return Invalid(sub + ".format",
                       absl::StrCat("unsupported pixel format ",
                                    static_cast<int>(raw.format()),
                                    " (RGB8, BGR8 or MONO8)"));
      }
      const int bpp = BytesPerPixel(raw.format());
      DISCERN_ASSIGN_OR_RETURN(
          size_t stride,
          CheckRawLayout(raw.width(), raw.height(), raw.stride_bytes(), bpp,
                         raw.data().size(), sub));
      const cv::Mat view(static_cast<int>(raw.height()),
                         static_cast<int>(raw.width()),
                         bpp == 1 ? CV_8UC1 : CV_8UC3,
                         const_cast<char*>(raw.data().data()), stride);
      out.image = view.clone();
      out.format =
          raw.format() == v1::PIXEL_FORMAT_MONO8
              ? ColorFormat::kMono8
              : (raw.format() == v1::PIXEL_FORMAT_BGR8 ? ColorFormat::kBgr8
                                                       : ColorFormat::kRgb8);
      return out;
    }
    case v1::ColorImage::kEncoded: {
      absl::StatusOr<cv::Mat> image =
          io::DecodeColorImage(proto.encoded().data(), {.keep_gray = true});
      if (!image.ok()) return Prefixed(image.status(), field + ".encoded.data");
      out.image = *std::move(image);
      out.format =
          out.image.channels() == 1 ? ColorFormat::kMono8 : ColorFormat::kRgb8;
      return out;
    }
  }
  return Invalid(field, "unknown image kind");
}

absl::StatusOr<cv::Mat> DepthFromProto(const v1::RangeData& proto,
                                       const std::string& field) {
  switch (proto.data_case()) {
    case v1::RangeData::kRawDepth: {
      const v1::RawDepth& raw = proto.raw_depth();
      const std::string sub = field + ".raw_depth";
      if (raw.format() != v1::DEPTH_FORMAT_UINT16 &&
          raw.format() != v1::DEPTH_FORMAT_FLOAT32) {
        return Invalid(sub + ".format",
                       absl::StrCat("unsupported depth format ",
                                    static_cast<int>(raw.format()),
                                    " (UINT16 or FLOAT32)"));
      }
      const bool u16 = raw.format() == v1::DEPTH_FORMAT_UINT16;
      double units = raw.units_per_metre();
      if (units == 0.0) units = u16 ? 1000.0 : 1.0;
      if (!std::isfinite(units) || units < 0.0) {
        return Invalid(
            sub + ".units_per_metre",
            absl::StrCat(raw.units_per_metre(), " must be finite and > 0"));
      }
      const size_t bytes = u16 ? 2 : 4;
      DISCERN_ASSIGN_OR_RETURN(
          size_t stride,
          CheckRawLayout(raw.width(), raw.height(), raw.stride_bytes(), bytes,
                         raw.data().size(), sub));
      const int w = static_cast<int>(raw.width()),
                h = static_cast<int>(raw.height());
      cv::Mat depth(h, w, CV_32FC1);
      const float scale = static_cast<float>(1.0 / units);
      for (int y = 0; y < h; ++y) {
        const char* row = raw.data().data() + stride * y;
        float* out = depth.ptr<float>(y);
        for (int x = 0; x < w; ++x) {
          if (u16) {
            out[x] =
                static_cast<float>(LoadLittleEndian<uint16_t>(row + 2 * x)) *
                scale;
          } else {
            const float v = LoadLittleEndian<float>(row + 4 * x);
            if (std::isnan(v)) {
              out[x] = 0.0f;
            } else if (!std::isfinite(v) || v < 0.0f) {
              return Invalid(
                  sub + ".data",
                  absl::StrCat(
                      "depth at (", x, ", ", y, ") is ", v,
                      "; must be >= 0 and finite (0 or NaN = no reading)"));
            } else {
              out[x] = v * scale;
            }
          }
        }
      }
      return depth;
    }
    case v1::RangeData::kDepthPng: {
      double units = proto.depth_png().units_per_metre();
      if (units == 0.0) units = 1000.0;
      if (!std::isfinite(units) || units < 0.0) {
        return Invalid(field + ".depth_png.units_per_metre",
                       absl::StrCat(proto.depth_png().units_per_metre(),
                                    " must be finite and > 0"));
      }
      absl::StatusOr<cv::Mat> depth =
          io::DecodeDepthImage(proto.depth_png().png(), units);
      if (!depth.ok())
        return Prefixed(depth.status(), field + ".depth_png.png");
      return *std::move(depth);
    }
    case v1::RangeData::kPoints:
      return Invalid(field,
                     "a point set is not accepted here (send a depth image)");
    case v1::RangeData::DATA_NOT_SET:
      break;
  }
  return Invalid(field, "no depth data (set raw_depth or depth_png)");
}

absl::Status CheckFrameId(std::string_view frame_id, const std::string& field) {
  if (frame_id.size() > kMaxFrameIdBytes) {
    return Invalid(field + ".frame_id",
                   absl::StrCat("must have at most ", kMaxFrameIdBytes,
                                " bytes, got ", frame_id.size()));
  }
  return absl::OkStatus();
}

namespace {

// The size an encoded image's header claims against its intrinsics, before
// anything is decoded: header errors name the data field, a size mismatch the
// intrinsics (as for raw images).
absl::Status CheckEncodedSize(std::string_view bytes,
                              const CameraIntrinsics& intrinsics,
                              const std::string& data_field,
                              const std::string& intrinsics_field) {
  absl::StatusOr<io::ImageHeader> header = io::ReadImageHeader(bytes);
  if (!header.ok()) return Prefixed(header.status(), data_field);
  if (header->width != intrinsics.width ||
      header->height != intrinsics.height) {
    return Invalid(
        intrinsics_field,
        absl::StrCat("size ", intrinsics.width, "x", intrinsics.height,
                     " differs from the ", io::FormatName(header->format),
                     " header's ", header->width, "x", header->height,
                     " (refused before decoding)"));
  }
  return absl::OkStatus();
}

// The size an image states before decoding: an encoded one's header, a raw
// one's fields; for intrinsics derived from it.
absl::StatusOr<cv::Size> StatedSize(bool encoded, const std::string& bytes,
                                    uint32_t raw_width, uint32_t raw_height,
                                    const std::string& bytes_field,
                                    const std::string& intrinsics_field,
                                    const char* what) {
  int width = static_cast<int>(std::min<uint32_t>(raw_width, 1u << 30));
  int height = static_cast<int>(std::min<uint32_t>(raw_height, 1u << 30));
  if (encoded) {
    absl::StatusOr<io::ImageHeader> header = io::ReadImageHeader(bytes);
    if (!header.ok()) return Prefixed(header.status(), bytes_field);
    width = header->width;
    height = header->height;
  }
  if (width <= 0 || height <= 0) {
    return Invalid(intrinsics_field,
                   absl::StrCat("missing, and the ", what,
                                " image has no size to derive them from"));
  }
  return cv::Size(width, height);
}

}  // namespace

absl::StatusOr<RgbdFrame> FrameFromProto(const v1::Frame& proto,
                                         const std::string& field,
                                         std::vector<std::string>* warnings) {
  DISCERN_RETURN_IF_ERROR(CheckFrameId(proto.frame_id(), field));
  RgbdFrame frame;
  frame.frame_id = proto.frame_id();
  frame.timestamp_ns = proto.timestamp_ns();
  const bool has_color = proto.has_color();
  const bool has_range_data =
      proto.has_range() &&
      proto.range().data_case() != v1::RangeData::DATA_NOT_SET;
  if (!has_color && !has_range_data) {
    return Invalid(field + ".color",
                   "missing, and the frame has no range data either (a frame "
                   "needs a colour image, range data or both)");
  }
  auto warn = [&](const std::string& w) {
    if (warnings != nullptr) warnings->push_back(w);
  };
  if (has_color) {
    if (!proto.has_color_intrinsics() ||
        proto.color_intrinsics().width() == 0) {
      // Derived from the image's size: a raw image's stated size, an encoded
      // one's header (read, not decoded).
      DISCERN_ASSIGN_OR_RETURN(
          const cv::Size size,
          StatedSize(proto.color().has_encoded(),
                     proto.color().encoded().data(),
                     proto.color().raw().width(), proto.color().raw().height(),
                     field + ".color.encoded.data", field + ".color_intrinsics",
                     "colour"));
      frame.color_intrinsics =
          IntrinsicsFromFieldOfView(size.width, size.height);
      warn(absl::StrCat(field, ".color_intrinsics: missing; ",
                        DescribeDerivedIntrinsics(frame.color_intrinsics)));
    } else {
      DISCERN_ASSIGN_OR_RETURN(
          frame.color_intrinsics,
          IntrinsicsFromProto(proto.color_intrinsics(),
                              field + ".color_intrinsics"));
    }
    if (proto.color().has_encoded()) {
      DISCERN_RETURN_IF_ERROR(CheckEncodedSize(
          proto.color().encoded().data(), frame.color_intrinsics,
          field + ".color.encoded.data", field + ".color_intrinsics"));
    }
    DISCERN_ASSIGN_OR_RETURN(DecodedColor color,
                             ColorFromProto(proto.color(), field + ".color"));
    if (color.image.cols != frame.color_intrinsics.width ||
        color.image.rows != frame.color_intrinsics.height) {
      return Invalid(field + ".color_intrinsics",
                     absl::StrCat("size ", frame.color_intrinsics.width, "x",
                                  frame.color_intrinsics.height,
                                  " differs from the colour image's ",
                                  color.image.cols, "x", color.image.rows));
    }
    frame.color = std::move(color.image);
    frame.color_format = color.format;
  }
  const bool has_range_intrinsics =
      proto.has_range_intrinsics() && proto.range_intrinsics().width() != 0;
  if (has_range_intrinsics) {
    DISCERN_ASSIGN_OR_RETURN(frame.range_intrinsics,
                             IntrinsicsFromProto(proto.range_intrinsics(),
                                                 field + ".range_intrinsics"));
  }
  if (proto.has_range() &&
      proto.range().data_case() != v1::RangeData::DATA_NOT_SET) {
    if (proto.range().data_case() == v1::RangeData::kPoints) {
      DISCERN_ASSIGN_OR_RETURN(
          frame.points,
          PointsFromProto(proto.range().points(), field + ".range.points"));
      frame.range_kind = RangeKind::kPoints;
      if (has_range_intrinsics && frame.points.IsOrganized() &&
          (frame.points.width != frame.range_intrinsics.width ||
           frame.points.height != frame.range_intrinsics.height)) {
        return Invalid(
            field + ".range_intrinsics",
            absl::StrCat("size ", frame.range_intrinsics.width, "x",
                         frame.range_intrinsics.height,
                         " differs from the organized cloud's ",
                         frame.points.width, "x", frame.points.height));
      }
    } else {
      if (!has_range_intrinsics) {
        // A depth image of the colour image's size is taken as registered to
        // it; any other size gets intrinsics derived from its own.
        DISCERN_ASSIGN_OR_RETURN(
            const cv::Size size,
            StatedSize(proto.range().has_depth_png(),
                       proto.range().depth_png().png(),
                       proto.range().raw_depth().width(),
                       proto.range().raw_depth().height(),
                       field + ".range.depth_png.png",
                       field + ".range_intrinsics", "depth"));
        const int width = size.width, height = size.height;
        if (has_color && width == frame.color_intrinsics.width &&
            height == frame.color_intrinsics.height) {
          frame.range_intrinsics = frame.color_intrinsics;
          warn(absl::StrCat(field,
                            ".range_intrinsics: missing; the depth image has "
                            "the colour image's size and is taken as "
                            "registered to it (the colour intrinsics)"));
        } else {
          frame.range_intrinsics = IntrinsicsFromFieldOfView(width, height);
          warn(absl::StrCat(field, ".range_intrinsics: missing; ",
                            DescribeDerivedIntrinsics(frame.range_intrinsics)));
        }
      }
      if (proto.range().has_depth_png()) {
        DISCERN_RETURN_IF_ERROR(CheckEncodedSize(
            proto.range().depth_png().png(), frame.range_intrinsics,
            field + ".range.depth_png.png", field + ".range_intrinsics"));
      }
      DISCERN_ASSIGN_OR_RETURN(frame.depth,
                               DepthFromProto(proto.range(), field + ".range"));
      if (frame.depth.cols != frame.range_intrinsics.width ||
          frame.depth.rows != frame.range_intrinsics.height) {
        return Invalid(field + ".range_intrinsics",
                       absl::StrCat("size ", frame.range_intrinsics.width, "x",
                                    frame.range_intrinsics.height,
                                    " differs from the depth image's ",
                                    frame.depth.cols, "x", frame.depth.rows));
      }
      frame.range_kind = RangeKind::kDepthImage;
    }
  }
  DISCERN_ASSIGN_OR_RETURN(
      frame.range_to_color,
      TransformFromProto(proto.range_to_color(), field + ".range_to_color"));
  if (!has_color) {
    // A range-only frame: results come on the range camera's grid.
    if (!frame.range_to_color.isApprox(Eigen::Isometry3d::Identity())) {
      warn(absl::StrCat(field,
                        ".range_to_color: ignored; without a colour image the "
                        "results are in the range sensor's frame"));
    }
    DISCERN_RETURN_IF_ERROR(Prefixed(SetRangeOnlyColorGrid(frame), field));
    warn(absl::StrCat(
        field, ".color: missing; analysed range-only on the range camera's ",
        frame.color_intrinsics.width, "x", frame.color_intrinsics.height,
        " grid (no image segmentations, no colour cue, no recognition)"));
  }
  DISCERN_RETURN_IF_ERROR(Prefixed(Validate(frame), field));
  return frame;
}

absl::StatusOr<v1::Frame> FrameToProto(const RgbdFrame& frame,
                                       const FrameEncoding& encoding) {
  v1::Frame proto;
  DISCERN_RETURN_IF_ERROR(FrameToProto(frame, &proto, encoding));
  return proto;
}

absl::Status FrameToProto(const RgbdFrame& frame, v1::Frame* out,
                          const FrameEncoding& encoding) {
  DISCERN_RETURN_IF_ERROR(CheckFrameId(frame.frame_id, "frame"));
  DISCERN_RETURN_IF_ERROR(Validate(frame));
  v1::Frame proto;
  proto.set_frame_id(frame.frame_id);
  proto.set_timestamp_ns(frame.timestamp_ns);
  // A range-only frame sends no colour image (its placeholder is the
  // server's to make again).
  if (!frame.has_color) {
  } else if (encoding.encode_png) {
    IntrinsicsToProto(frame.color_intrinsics, proto.mutable_color_intrinsics());
    DISCERN_ASSIGN_OR_RETURN(
        std::string png, io::EncodePng(frame.color_format == ColorFormat::kBgr8
                                           ? ColorAsRgb(frame)
                                           : frame.color));
    proto.mutable_color()->mutable_encoded()->set_encoding(
        v1::IMAGE_ENCODING_PNG);
    proto.mutable_color()->mutable_encoded()->set_data(std::move(png));
  } else {
    IntrinsicsToProto(frame.color_intrinsics, proto.mutable_color_intrinsics());
    v1::RawImage* raw = proto.mutable_color()->mutable_raw();
    raw->set_width(frame.color.cols);
    raw->set_height(frame.color.rows);
    raw->set_format(frame.color_format == ColorFormat::kMono8
                        ? v1::PIXEL_FORMAT_MONO8
                        : (frame.color_format == ColorFormat::kBgr8
                               ? v1::PIXEL_FORMAT_BGR8
                               : v1::PIXEL_FORMAT_RGB8));
    raw->set_data(MatBytes(frame.color));
  }
  if (frame.range_kind == RangeKind::kDepthImage) {
    IntrinsicsToProto(frame.range_intrinsics, proto.mutable_range_intrinsics());
    if (encoding.encode_png) {
      DISCERN_ASSIGN_OR_RETURN(
          std::string png,
          io::EncodeDepthPng(frame.depth, io::kMillimetreDepthUnitsPerMetre));
      v1::EncodedDepth* d = proto.mutable_range()->mutable_depth_png();
      d->set_png(std::move(png));
      d->set_units_per_metre(io::kMillimetreDepthUnitsPerMetre);
    } else {
      v1::RawDepth* d = proto.mutable_range()->mutable_raw_depth();
      d->set_width(frame.depth.cols);
      d->set_height(frame.depth.rows);
      d->set_format(v1::DEPTH_FORMAT_FLOAT32);
      d->set_units_per_metre(1.0);
      d->set_data(MatBytes(frame.depth));  // the wire is little-endian, as the
                                           // supported hosts are
    }
  } else if (frame.range_kind == RangeKind::kPoints) {
    v1::PointSet* p = proto.mutable_range()->mutable_points();
    std::string* xyz = p->mutable_xyz();
    xyz->resize(frame.points.size() * 12);
    for (size_t i = 0; i < frame.points.size(); ++i)
      std::memcpy(xyz->data() + 12 * i, frame.points.points[i].data(), 12);
    p->set_width(frame.points.width);
    p->set_height(frame.points.height);
    if (frame.points.HasColors()) {
      std::string* rgb = p->mutable_rgb();
      rgb->resize(frame.points.size() * 3);
      for (size_t i = 0; i < frame.points.size(); ++i) {
        (*rgb)[3 * i] = static_cast<char>(frame.points.colors[i].r);
        (*rgb)[3 * i + 1] = static_cast<char>(frame.points.colors[i].g);
        (*rgb)[3 * i + 2] = static_cast<char>(frame.points.colors[i].b);
      }
    }
    if (frame.range_intrinsics.width > 0)
      IntrinsicsToProto(frame.range_intrinsics,
                        proto.mutable_range_intrinsics());
  }
  // Unset means identity, so the common registered case costs no bytes.
  if (!frame.range_to_color.matrix().isIdentity(0.0))
    TransformToProto(frame.range_to_color, proto.mutable_range_to_color());
  *out = std::move(proto);
  return absl::OkStatus();
}

// --- Results
// --------------------------------------------------------------------------------------------------

v1::RunLengthMask MaskToRle(const cv::Mat& box_mask, const PixelBox& box,
                            int width, int height) {
  v1::RunLengthMask rle;
  rle.set_height(height);
  rle.set_width(width);
  bool current = false;
  uint64_t run = 0;
  auto push = [&](bool value, uint64_t n) {
    if (n == 0) return;
    if (value != current) {
      rle.add_counts(static_cast<uint32_t>(run));
      current = value;
      run = 0;
    }
    run += n;
  };
  const bool usable = !box.empty() && box_mask.type() == CV_8UC1 &&
                      box_mask.cols == box.width() &&
                      box_mask.rows == box.height();
  for (int x = 0; x < width; ++x) {
    if (!usable || x < box.x_min || x > box.x_max) {
      push(false, height);
      continue;
    }
    const int y0 = std::clamp(box.y_min, 0, height),
              y1 = std::clamp(box.y_max + 1, 0, height);
    push(false, y0);
    for (int y = y0; y < y1; ++y)
      push(box_mask.at<uint8_t>(y - box.y_min, x - box.x_min) != 0, 1);
    push(false, height - y1);
  }
  rle.add_counts(static_cast<uint32_t>(run));
  return rle;
}

absl::StatusOr<cv::Mat> RleToMask(const v1::RunLengthMask& rle,
                                  const std::string& field, int image_width,
                                  int image_height) {
  DISCERN_RETURN_IF_ERROR(CheckSize(rle.width(), rle.height(), field));
  if (image_width > 0 &&
      (rle.width() != static_cast<uint32_t>(image_width) ||
       rle.height() != static_cast<uint32_t>(image_height))) {
    return Invalid(field, absl::StrCat("size ", rle.width(), "x", rle.height(),
                                       " differs from the image's ",
                                       image_width, "x", image_height));
  }
  const uint64_t total = static_cast<uint64_t>(rle.width()) * rle.height();
  if (total > static_cast<uint64_t>(io::kMaxDecodedPixels)) {
    return Invalid(field,
                   absl::StrCat("size ", rle.width(), "x", rle.height(),
                                " exceeds ", io::kMaxDecodedPixels, " pixels"));
  }
  uint64_t sum = 0;
  for (uint32_t c : rle.counts()) sum += c;
  if (sum != total) {
    return Invalid(
        field + ".counts",
        absl::StrCat("sum to ", sum, ", expected height * width = ", total));
  }
  cv::Mat mask(static_cast<int>(rle.height()), static_cast<int>(rle.width()),
               CV_8UC1, cv::Scalar(0));
  uint64_t index = 0;
  const int h = mask.rows;
  for (int i = 0; i < rle.counts_size(); ++i) {
    const uint64_t n = rle.counts(i);
    if (i % 2 == 1) {
      for (uint64_t j = index; j < index + n; ++j)
        mask.at<uint8_t>(static_cast<int>(j % h), static_cast<int>(j / h)) =
            255;
    }
    index += n;
  }
  return mask;
}

void CropMask(const cv::Mat& full_mask, PixelBox* box, cv::Mat* box_mask) {
  *box = PixelBox{};
  *box_mask = cv::Mat();
  if (full_mask.empty()) return;
  const cv::Rect r = cv::boundingRect(full_mask);
  if (r.area() == 0) return;
  *box = PixelBox{r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
  *box_mask = full_mask(r).clone();
}

absl::StatusOr<std::string> LabelImageToPng(const LabelImage& labels) {
  if (labels.empty() || labels.type() != CV_32SC1) {
    return absl::InternalError(
        "label image: must be a non-empty CV_32SC1 image");
  }
  cv::Mat out(labels.size(), CV_16UC1);
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* in = labels.ptr<int32_t>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < labels.cols; ++x)
      o[x] = in[x] < 0 ? 0 : static_cast<uint16_t>(std::min(in[x] + 1, 65535));
  }
  absl::StatusOr<std::string> png = io::EncodePng(out);
  if (!png.ok())
    return absl::InternalError(
        absl::StrCat("label image: ", png.status().message()));
  return png;
}

absl::StatusOr<LabelImage> LabelImageFromPng(const std::string& png) {
  // A 16-bit PNG decodes through DecodeDepthImage with 1 unit per metre to its
  // raw values.
  absl::StatusOr<cv::Mat> values = io::DecodeDepthImage(png, 1.0);
  if (!values.ok()) return Prefixed(values.status(), "label_image_png");
  LabelImage labels(values->size(), CV_32SC1);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x)
      labels.at<int32_t>(y, x) =
          static_cast<int32_t>(values->at<float>(y, x)) - 1;
  }
  return labels;
}

void StructureToProto(const Structure& s, v1::Pipeline pipeline,
                      bool include_mask, int width, int height,
                      v1::Structure* proto) {
  proto->set_pipeline(pipeline);
  proto->set_rank(static_cast<uint32_t>(std::max(0, s.rank)));
  proto->set_score(s.score);
  for (const auto& [name, value] : s.features)
    (*proto->mutable_features())[name] = value;
  ToProto(s.box, proto->mutable_box());
  if (include_mask && !s.mask.empty())
    *proto->mutable_mask() = MaskToRle(s.mask, s.box, width, height);
  proto->set_pixel_count(static_cast<uint32_t>(std::max(0, s.pixel_count)));
  proto->set_point_count(static_cast<uint32_t>(std::max(0, s.point_count)));
  ToProto(s.centroid, proto->mutable_centroid());
  v1::OrientedBox* b = proto->mutable_box_3d();
  ToProto(s.box3d.center, b->mutable_center());
  for (int i = 0; i < 3; ++i)
    ToProto(Eigen::Vector3f(s.box3d.axes.col(i)), b->add_axes());
  ToProto(s.box3d.extent, b->mutable_extent_m());
  proto->set_modality(ModalityToProto(s.modality));
  proto->set_role(StructureRoleToProto(s.role));
  proto->set_k(s.threshold_k);
  proto->set_detection_index(s.detection);
}

absl::StatusOr<Structure> StructureFromProto(const v1::Structure& proto,
                                             const std::string& field) {
  Structure s;
  s.rank = static_cast<int>(proto.rank());
  s.score = proto.score();
  std::vector<std::pair<std::string, double>> features(proto.features().begin(),
                                                       proto.features().end());
  std::sort(features.begin(), features.end());
  s.features = std::move(features);
  s.box = FromProto(proto.box());
  if (proto.has_mask()) {
    DISCERN_ASSIGN_OR_RETURN(cv::Mat full,
                             RleToMask(proto.mask(), field + ".mask"));
    PixelBox mask_box;
    CropMask(full, &mask_box, &s.mask);
    if (!proto.has_box()) {
      s.box = mask_box;  // no box sent: the mask's own
    } else if (!s.mask.empty()) {
      // Re-crop to the stated box so that mask and box agree (the box may be
      // larger than the mask's extent).
      cv::Mat boxed(s.box.height(), s.box.width(), CV_8UC1, cv::Scalar(0));
      const cv::Rect target(s.box.x_min, s.box.y_min, s.box.width(),
                            s.box.height());
      const cv::Rect inside = target & cv::Rect(0, 0, full.cols, full.rows);
      if (inside.area() > 0) full(inside).copyTo(boxed(inside - target.tl()));
      s.mask = boxed;
    }
  }
  s.pixel_count = static_cast<int>(proto.pixel_count());
  s.point_count = static_cast<int>(proto.point_count());
  s.centroid = ToEigen(proto.centroid()).cast<float>();
  s.box3d.center = ToEigen(proto.box_3d().center()).cast<float>();
  if (proto.box_3d().axes_size() == 3) {
    for (int i = 0; i < 3; ++i)
      s.box3d.axes.col(i) = ToEigen(proto.box_3d().axes(i)).cast<float>();
  }
  s.box3d.extent = ToEigen(proto.box_3d().extent_m()).cast<float>();
  DISCERN_ASSIGN_OR_RETURN(
      s.modality, ModalityFromProto(proto.modality(), field + ".modality"));
  DISCERN_ASSIGN_OR_RETURN(
      s.role, StructureRoleFromProto(proto.role(), field + ".role"));
  s.threshold_k = proto.k();
  s.detection = proto.detection_index();
  return s;
}

void PlaneToProto(const Plane& plane, v1::Pipeline pipeline, v1::Plane* proto) {
  proto->set_pipeline(pipeline);
  for (int i = 0; i < 4; ++i) proto->add_coefficients(plane.coefficients[i]);
  proto->set_inlier_count(
      static_cast<uint32_t>(std::max(0, plane.inlier_count)));
  proto->set_role(RoleToProto(plane.role));
  for (const Eigen::Vector2f& p : plane.outline) {
    v1::Point2* q = proto->add_outline();
    q->set_x(p.x());
    q->set_y(p.y());
  }
}

absl::StatusOr<Plane> PlaneFromProto(const v1::Plane& proto,
                                     const std::string& field) {
  if (proto.coefficients_size() != 4) {
    return Invalid(field + ".coefficients",
                   absl::StrCat(proto.coefficients_size(), " values; needs 4"));
  }
  Plane plane;
  for (int i = 0; i < 4; ++i)
    plane.coefficients[i] = static_cast<float>(proto.coefficients(i));
  plane.inlier_count = static_cast<int>(proto.inlier_count());
  plane.role = RoleFromProto(proto.role());
  for (const v1::Point2& p : proto.outline())
    plane.outline.emplace_back(p.x(), p.y());
  return plane;
}

void DetectionToProto(const Detection& d, v1::Detection* proto) {
  proto->set_label(d.label);
  proto->set_model_id(d.model_id);
  proto->set_confidence(d.confidence);
  proto->set_inlier_count(static_cast<uint32_t>(std::max(0, d.inlier_count)));
  for (const Eigen::Vector2f& p : d.quad) {
    v1::Point2* q = proto->add_quad();
    q->set_x(p.x());
    q->set_y(p.y());
  }
  ToProto(d.box, proto->mutable_box());
  proto->set_has_3d(d.has_3d);
  if (d.has_3d) {
    ToProto(d.centroid, proto->mutable_centroid());
    ToProto(d.extent, proto->mutable_extent_m());
  }
  proto->set_structure_index(d.structure);
  if (d.pose.has_value()) {
    const ObjectPose& pose = *d.pose;
    v1::Pose* out = proto->mutable_pose();
    ToProto(pose.translation_m, out->mutable_translation_m());
    const Eigen::Quaternionf q = pose.rotation.normalized();
    out->mutable_rotation()->set_x(q.x());
    out->mutable_rotation()->set_y(q.y());
    out->mutable_rotation()->set_z(q.z());
    out->mutable_rotation()->set_w(q.w());
    out->set_reprojection_error_px(pose.reprojection_error_px);
    out->set_inliers(static_cast<uint32_t>(std::max(0, pose.inlier_count)));
    out->set_source(pose.source == PoseSource::kFramePlane
                        ? v1::POSE_SOURCE_FRAME_PLANE
                        : v1::POSE_SOURCE_MODEL_POINTS);
    out->set_model_scale_m_per_px(pose.model_scale_m_per_px);
  }
}

Detection DetectionFromProto(const v1::Detection& proto) {
  Detection d;
  d.label = proto.label();
  d.model_id = proto.model_id();
  d.confidence = proto.confidence();
  d.inlier_count = static_cast<int>(proto.inlier_count());
  for (const v1::Point2& p : proto.quad()) d.quad.emplace_back(p.x(), p.y());
  d.box = FromProto(proto.box());
  d.has_3d = proto.has_3d();
  d.centroid = ToEigen(proto.centroid()).cast<float>();
  d.extent = ToEigen(proto.extent_m()).cast<float>();
  d.structure = proto.structure_index();
  if (proto.has_pose()) {
    const v1::Pose& in = proto.pose();
    ObjectPose pose;
    pose.translation_m = ToEigen(in.translation_m()).cast<float>();
    const Eigen::Quaterniond q(in.rotation().w(), in.rotation().x(),
                               in.rotation().y(), in.rotation().z());
    // A zero or non-finite quaternion on the wire is no rotation; keep the
    // identity rather than dividing by zero.
    if (q.coeffs().allFinite() && q.norm() > 1e-9)
      pose.rotation = q.normalized().cast<float>();
    pose.reprojection_error_px = in.reprojection_error_px();
    pose.inlier_count = static_cast<int>(in.inliers());
    pose.source = in.source() == v1::POSE_SOURCE_FRAME_PLANE
                      ? PoseSource::kFramePlane
                      : PoseSource::kModelPoints;
    pose.model_scale_m_per_px = in.model_scale_m_per_px();
    d.pose = pose;
  }
  return d;
}

}  // namespace discern::wire
