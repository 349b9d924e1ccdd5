#include "core/common/rgbd_frame.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "opencv2/imgproc.hpp"

namespace discern {
namespace {

const char* FormatName(ColorFormat f) {
  switch (f) {
    case ColorFormat::kRgb8:
      return "RGB8";
    case ColorFormat::kBgr8:
      return "BGR8";
    case ColorFormat::kMono8:
      return "MONO8";
  }
  return "?";
}

absl::Status Prefixed(const absl::Status& s, absl::string_view prefix) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(prefix, s.message()));
}

}  // namespace

absl::Status ValidateRigidTransform(const Eigen::Isometry3d& transform) {
  const Eigen::Matrix4d& m = transform.matrix();
  if (!m.allFinite())
    return absl::InvalidArgumentError(
        "range_to_color: transform has non-finite entries");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orthogonality =
      (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = r.determinant();
  if (orthogonality > 1e-4 || std::abs(det - 1.0) > 1e-4) {
    return absl::InvalidArgumentError(absl::StrCat(
        "range_to_color: rotation is not a proper rotation (|R^T R - I|max = ",
        orthogonality, ", det R = ", det, ")"));
  }
  if (m(3, 0) != 0.0 || m(3, 1) != 0.0 || m(3, 2) != 0.0 || m(3, 3) != 1.0) {
    return absl::InvalidArgumentError(
        "range_to_color: last row must be [0 0 0 1]");
  }
  return absl::OkStatus();
}

absl::Status Validate(const RgbdFrame& frame) {
  if (frame.color.empty())
    return absl::InvalidArgumentError("color: image is empty");
  if (absl::Status s = Validate(frame.color_intrinsics); !s.ok())
    return Prefixed(s, "color_");
  const int expected_type =
      frame.color_format == ColorFormat::kMono8 ? CV_8UC1 : CV_8UC3;
  if (frame.color.type() != expected_type) {
    return absl::InvalidArgumentError(absl::StrCat(
        "color: format ", FormatName(frame.color_format), " needs ",
        expected_type == CV_8UC1 ? "1" : "3", " 8-bit channels, image has ",
        frame.color.channels(), " channels of depth ", frame.color.depth()));
  }
  if (frame.color.cols != frame.color_intrinsics.width ||
      frame.color.rows != frame.color_intrinsics.height) {
    return absl::InvalidArgumentError(absl::StrCat(
        "color: image is ", frame.color.cols, "x", frame.color.rows,
        " but color_intrinsics say ", frame.color_intrinsics.width, "x",
        frame.color_intrinsics.height));
  }
  switch (frame.range_kind) {
    case RangeKind::kNone:
      break;
    case RangeKind::kDepthImage: {
      if (absl::Status s = Validate(frame.range_intrinsics); !s.ok())
        return Prefixed(s, "range_");
      if (frame.depth.empty() || frame.depth.type() != CV_32FC1) {
        return absl::InvalidArgumentError(
            "depth: must be a non-empty CV_32FC1 image in metres");
      }
      if (frame.depth.cols != frame.range_intrinsics.width ||
          frame.depth.rows != frame.range_intrinsics.height) {
        return absl::InvalidArgumentError(absl::StrCat(
            "depth: image is ", frame.depth.cols, "x", frame.depth.rows,
            " but range_intrinsics say ", frame.range_intrinsics.width, "x",
            frame.range_intrinsics.height));
      }
      for (int y = 0; y < frame.depth.rows; ++y) {
        const float* row = frame.depth.ptr<float>(y);
        for (int x = 0; x < frame.depth.cols; ++x) {
          const float z = row[x];
          if (std::isinf(z) || z < 0.0f) {
            return absl::InvalidArgumentError(
                absl::StrCat("depth: value ", z, " at (", x, ", ", y,
                             ") is negative or infinite; use 0 or NaN "
                             "for no reading"));
          }
        }
      }
      break;
    }
    case RangeKind::kPoints: {
      if (absl::Status s = Validate(frame.points); !s.ok()) return s;
      if (frame.range_intrinsics.width != 0) {
        if (absl::Status s = Validate(frame.range_intrinsics); !s.ok())
          return Prefixed(s, "range_");
        if (frame.points.IsOrganized() &&
            (frame.points.width != frame.range_intrinsics.width ||
             frame.points.height != frame.range_intrinsics.height)) {
          return absl::InvalidArgumentError(absl::StrCat(
              "points: organized cloud is ", frame.points.width, "x",
              frame.points.height, " but range_intrinsics say ",
              frame.range_intrinsics.width, "x",
              frame.range_intrinsics.height));
        }
      }
      break;
    }
  }
  return ValidateRigidTransform(frame.range_to_color);
}

cv::Mat ColorAsRgb(const RgbdFrame& frame) {
  cv::Mat out;
  switch (frame.color_format) {
    case ColorFormat::kRgb8:
      return frame.color;
    case ColorFormat::kBgr8:
      cv::cvtColor(frame.color, out, cv::COLOR_BGR2RGB);
      return out;
    case ColorFormat::kMono8:
      cv::cvtColor(frame.color, out, cv::COLOR_GRAY2RGB);
      return out;
  }
  return out;
}

cv::Mat ColorAsGray(const RgbdFrame& frame) {
  cv::Mat out;
  switch (frame.color_format) {
    case ColorFormat::kRgb8:
      cv::cvtColor(frame.color, out, cv::COLOR_RGB2GRAY);
      return out;
    case ColorFormat::kBgr8:
      cv::cvtColor(frame.color, out, cv::COLOR_BGR2GRAY);
      return out;
    case ColorFormat::kMono8:
      return frame.color;
  }
  return out;
}

RgbdFrame MakeRegisteredFrame(cv::Mat rgb, cv::Mat depth_m,
                              const CameraIntrinsics& intrinsics) {
  RgbdFrame frame;
  frame.color = std::move(rgb);
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = intrinsics;
  frame.range_kind = RangeKind::kDepthImage;
  frame.depth = std::move(depth_m);
  frame.range_intrinsics = intrinsics;
  return frame;
}

absl::StatusOr<CameraIntrinsics> VirtualCameraFor(const PointCloud& cloud,
                                                  int width, int height) {
  if (width < 2 || height < 2 || width > 16384 || height > 16384) {
    return absl::InvalidArgumentError(absl::StrCat(
        "virtual camera: size ", width, "x", height, " outside [2, 16384]"));
  }
  double max_tan_x = 0.0, max_tan_y = 0.0;
  size_t valid = 0, behind = 0;
  for (const Eigen::Vector3f& p : cloud.points) {
    if (!IsValidPoint(p)) continue;
    ++valid;
    if (!(p.z() > 0.0f)) {
      ++behind;
      continue;
    }
    max_tan_x =
        std::max(max_tan_x, std::abs(static_cast<double>(p.x()) / p.z()));
    max_tan_y =
        std::max(max_tan_y, std::abs(static_cast<double>(p.y()) / p.z()));
  }
  if (valid == 0)
    return absl::InvalidArgumentError("cloud: has no valid point");
  if (behind > 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cloud: ", behind, " of ", valid,
        " points are not in front of its origin (z <= 0), so no camera there "
        "sees them all; give the camera's intrinsics"));
  }
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.cx = (width - 1) / 2.0;
  k.cy = (height - 1) / 2.0;
  // The largest focal length keeping |f tan| <= c on both axes; a cloud on
  // the axis gets a 1-degree field of view.
  const double kMinTan = std::tan(0.5 * M_PI / 180.0);
  k.fx = k.fy = std::min(k.cx / std::max(max_tan_x, kMinTan),
                         k.cy / std::max(max_tan_y, kMinTan));
  return k;
}

absl::Status SetRangeOnlyColorGrid(RgbdFrame& frame) {
  CameraIntrinsics grid;
  switch (frame.range_kind) {
    case RangeKind::kNone:
      return absl::InvalidArgumentError(
          "frame: has neither a colour image nor range data");
    case RangeKind::kDepthImage:
      grid = frame.range_intrinsics;
      break;
    case RangeKind::kPoints:
      if (frame.points.IsOrganized() && frame.range_intrinsics.width != 0) {
        grid = frame.range_intrinsics;
      } else {
        absl::StatusOr<CameraIntrinsics> k =
            VirtualCameraFor(frame.points, 640, 480);
        if (!k.ok()) return k.status();
        grid = *k;
      }
      break;
  }
  if (absl::Status s = Validate(grid); !s.ok()) return Prefixed(s, "range_");
  frame.color_intrinsics = grid;
  frame.color = cv::Mat(grid.height, grid.width, CV_8UC3, cv::Scalar::all(0));
  frame.color_format = ColorFormat::kRgb8;
  frame.range_to_color = Eigen::Isometry3d::Identity();
  frame.has_color = false;
  return absl::OkStatus();
}

}  // namespace discern
