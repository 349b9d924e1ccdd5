#include "core/recognition/object_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/common/status_macros.h"
#include "core/geometry/range_projection.h"
#include "core/geometry/upsample.h"
#include "opencv2/imgproc.hpp"

namespace discern::recognition {
namespace {

std::vector<Eigen::Vector2f> BoxCorners(const PixelBox& b) {
  return {{static_cast<float>(b.x_min), static_cast<float>(b.y_min)},
          {static_cast<float>(b.x_max), static_cast<float>(b.y_min)},
          {static_cast<float>(b.x_max), static_cast<float>(b.y_max)},
          {static_cast<float>(b.x_min), static_cast<float>(b.y_max)}};
}

// The outer contour of the largest blob of `mask`, simplified; the blob's
// rotated rectangle when the simplification degenerates.
std::vector<Eigen::Vector2f> MaskOutline(const cv::Mat& mask,
                                         double epsilon_px) {
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat binary = mask != 0;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL,
                   cv::CHAIN_APPROX_SIMPLE);
  if (contours.empty()) return {};
  size_t best = 0;
  double best_area = -1.0;
  for (size_t i = 0; i < contours.size(); ++i) {
    const double a =
        cv::contourArea(contours[i]) + static_cast<double>(contours[i].size());
    if (a > best_area) {
      best_area = a;
      best = i;
    }
  }
  std::vector<cv::Point> poly;
  cv::approxPolyDP(contours[best], poly, epsilon_px, /*closed=*/true);
  std::vector<Eigen::Vector2f> out;
  if (poly.size() >= 3) {
    for (const cv::Point& p : poly)
      out.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
    return out;
  }
  cv::Point2f corners[4];
  cv::minAreaRect(contours[best]).points(corners);
  for (const cv::Point2f& p : corners) out.emplace_back(p.x, p.y);
  return out;
}

// Depth at (x, y): the pixel's own reading, or the median of the valid readings
// in its 3x3 neighbourhood.
float DepthAt(const cv::Mat& depth, float x, float y) {
  const int cx = static_cast<int>(std::lround(x)),
            cy = static_cast<int>(std::lround(y));
  auto valid = [](float d) { return std::isfinite(d) && d > 0.0f; };
  if (cx >= 0 && cy >= 0 && cx < depth.cols && cy < depth.rows &&
      valid(depth.at<float>(cy, cx))) {
    return depth.at<float>(cy, cx);
  }
  std::vector<float> values;
  for (int v = cy - 1; v <= cy + 1; ++v) {
    for (int u = cx - 1; u <= cx + 1; ++u) {
      if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
      if (valid(depth.at<float>(v, u))) values.push_back(depth.at<float>(v, u));
    }
  }
  if (values.empty()) return std::numeric_limits<float>::quiet_NaN();
  std::nth_element(values.begin(), values.begin() + values.size() / 2,
                   values.end());
  return values[values.size() / 2];
}

absl::StatusOr<TrainingView> BuildView(const TrainingImage& t, size_t index,
                                       const ModelOptions& options) {
  const std::string where = absl::StrCat("images[", index, "]");
  absl::StatusOr<cv::Mat> gray = ToGray(t.image);
  if (!gray.ok())
    return absl::InvalidArgumentError(
        absl::StrCat(where, ".", gray.status().message()));
  const cv::Size size = gray->size();
  TrainingView view;
  view.image_size = size;
  cv::Mat region;
  if (!t.mask.empty()) {
    if (t.mask.type() != CV_8UC1 || t.mask.size() != size) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".mask must be CV_8UC1 of the image's size"));
    }
    if (cv::countNonZero(t.mask) == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".mask is empty (no object pixel)"));
    }
    region = t.mask;
    view.outline = MaskOutline(t.mask, options.outline_epsilon_px);
  } else if (t.box.has_value()) {
    const PixelBox& b = *t.box;
    if (b.empty() || b.x_min < 0 || b.y_min < 0 || b.x_max >= size.width ||
        b.y_max >= size.height) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".box is empty or leaves the ", size.width, "x",
                       size.height, " image"));
    }
    region = cv::Mat::zeros(size, CV_8UC1);
    region(cv::Rect(b.x_min, b.y_min, b.width(), b.height())).setTo(255);
    view.outline = BoxCorners(*t.box);
  } else {
    view.outline = BoxCorners(PixelBox{0, 0, size.width - 1, size.height - 1});
  }
  if (!t.depth_m.empty()) {
    if (t.depth_m.type() != CV_32FC1 || t.depth_m.size() != size) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".depth_m must be CV_32FC1 of the image's size"));
    }
    if (absl::Status s = Validate(t.intrinsics); !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".intrinsics: ", s.message()));
    }
    if (t.intrinsics.width != size.width ||
        t.intrinsics.height != size.height) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".intrinsics are for ", t.intrinsics.width, "x",
                       t.intrinsics.height, ", the image is ", size.width, "x",
                       size.height));
    }
  }
  SiftOptions sift = options.sift;
  if (options.max_keypoints_per_view > 0 &&
      (sift.max_features == 0 ||
       sift.max_features > options.max_keypoints_per_view)) {
    sift.max_features = options.max_keypoints_per_view;
  }
  DISCERN_ASSIGN_OR_RETURN(SiftFeatures f, ExtractSift(*gray, region, sift));
  if (static_cast<int>(f.keypoints.size()) < options.min_keypoints_per_view) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, " has only ", f.keypoints.size(),
                     " SIFT keypoints (min_keypoints_per_view = ",
                     options.min_keypoints_per_view, "): too little texture"));
  }
  view.keypoints = std::move(f.keypoints);
  view.descriptors = f.descriptors;
  if (!t.depth_m.empty()) {
    view.points_3d.reserve(view.keypoints.size());
    for (const cv::KeyPoint& k : view.keypoints) {
      const float z = DepthAt(t.depth_m, k.pt.x, k.pt.y);
      if (!std::isfinite(z)) {
        view.points_3d.push_back(InvalidPoint());
      } else {
        view.points_3d.push_back(
            t.intrinsics.BackProject({k.pt.x, k.pt.y}, z).cast<float>());
      }
    }
  }
  return view;
}

// The frame's range data as a CV_32FC1 depth image of the colour image's size
// (0 = no reading).
absl::StatusOr<cv::Mat> DepthAtColorResolution(const RgbdFrame& frame) {
  const cv::Size size(frame.color_intrinsics.width,
                      frame.color_intrinsics.height);
  const bool organized =
      frame.range_kind == RangeKind::kDepthImage ||
      (frame.range_kind == RangeKind::kPoints && frame.points.IsOrganized());
  if (organized) {
    DISCERN_ASSIGN_OR_RETURN(PointCloud dense,
                             geometry::UpsampleRangeToColor(frame));
    return geometry::DepthImageOf(dense);
  }
  DISCERN_ASSIGN_OR_RETURN(PointCloud cloud,
                           geometry::RangeInColorFrame(frame));
  const std::vector<Eigen::Vector2f> uv =
      geometry::ProjectPoints(cloud, frame.color_intrinsics);
  cv::Mat depth = cv::Mat::zeros(size, CV_32FC1);
  for (size_t i = 0; i < uv.size(); ++i) {
    if (!std::isfinite(uv[i].x())) continue;
    const int u = static_cast<int>(std::lround(uv[i].x())),
              v = static_cast<int>(std::lround(uv[i].y()));
    if (u < 0 || v < 0 || u >= size.width || v >= size.height) continue;
    float& d = depth.at<float>(v, u);
    if (d == 0.0f || cloud.points[i].z() < d) d = cloud.points[i].z();
  }
  return depth;
}

}  // namespace

int ObjectModel::KeypointCount() const {
  int n = 0;
  for (const TrainingView& v : views) n += static_cast<int>(v.keypoints.size());
  return n;
}

absl::Status Validate(const ModelOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options.sift));
  if (options.min_keypoints_per_view < 1 ||
      options.min_keypoints_per_view > 10000) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_keypoints_per_view must be in [1, 10000], got ",
                     options.min_keypoints_per_view));
  }
  if (options.max_keypoints_per_view < 0 ||
      options.max_keypoints_per_view > 100000) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_keypoints_per_view must be in [0, 100000], got ",
                     options.max_keypoints_per_view));
  }
  if (!(options.outline_epsilon_px >= 0.0 &&
        options.outline_epsilon_px <= 50.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("outline_epsilon_px must be in [0, 50], got ",
                     options.outline_epsilon_px));
  }
  return absl::OkStatus();
}

absl::Status Validate(const ObjectModel& model) {
  if (model.label.empty() || model.label.size() > 256) {
    return absl::InvalidArgumentError(absl::StrCat(
        "label: must have 1 to 256 bytes, got ", model.label.size()));
  }
  if (model.views.empty())
    return absl::InvalidArgumentError(
        "views is empty: a model needs at least one view");
  for (size_t i = 0; i < model.views.size(); ++i) {
    const TrainingView& v = model.views[i];
    const std::string where = absl::StrCat("views[", i, "]");
    if (v.keypoints.empty())
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".keypoints is empty"));
    if (v.descriptors.type() != CV_32F || v.descriptors.cols != 128 ||
        v.descriptors.rows != static_cast<int>(v.keypoints.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat(where,
                       ".descriptors must be CV_32F with 128 columns and one "
                       "row per keypoint (",
                       v.keypoints.size(), "), got ", v.descriptors.rows, "x",
                       v.descriptors.cols, " type ", v.descriptors.type()));
    }
    if (v.image_size.width <= 0 || v.image_size.height <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".image_size is empty"));
    }
    if (v.outline.size() < 3) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ".outline needs >= 3 vertices, got ", v.outline.size()));
    }
    if (!v.points_3d.empty() && v.points_3d.size() != v.keypoints.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".points_3d must be empty or one per keypoint (",
                       v.keypoints.size(), "), got ", v.points_3d.size()));
    }
    for (const cv::KeyPoint& k : v.keypoints) {
      if (!std::isfinite(k.pt.x) || !std::isfinite(k.pt.y) ||
          !(k.size > 0.0f) || !std::isfinite(k.angle)) {
        return absl::InvalidArgumentError(
            absl::StrCat(where,
                         ".keypoints: a keypoint has a non-finite "
                         "position/angle or size <= 0"));
      }
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<ObjectModel> BuildModel(const std::string& label,
                                       const std::vector<TrainingImage>& images,
                                       const ModelOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  if (label.empty() || label.size() > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("label: must have 1 to 256 bytes, got ", label.size()));
  }
  if (images.empty())
    return absl::InvalidArgumentError(
        "images is empty: a model needs a training image");
  ObjectModel model;
  model.label = label;
  for (size_t i = 0; i < images.size(); ++i) {
    // A cancelled registration extracts no more images (each one is a single
    // SIFT call, bounded by sift.max_pixels).
    DISCERN_RETURN_IF_ERROR(CheckCancel("registration"));
    DISCERN_ASSIGN_OR_RETURN(TrainingView view,
                             BuildView(images[i], i, options));
    model.views.push_back(std::move(view));
  }
  return model;
}

absl::StatusOr<ObjectModel> BuildModelFromStructure(
    const std::string& label, const RgbdFrame& frame,
    const Structure& structure, const ModelOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(frame));
  const PixelBox& b = structure.box;
  const int w = frame.color_intrinsics.width, h = frame.color_intrinsics.height;
  if (b.empty() || b.x_min < 0 || b.y_min < 0 || b.x_max >= w || b.y_max >= h) {
    return absl::InvalidArgumentError(absl::StrCat(
        "structure.box is empty or leaves the ", w, "x", h, " image"));
  }
  if (!structure.mask.empty() &&
      (structure.mask.type() != CV_8UC1 || structure.mask.cols != b.width() ||
       structure.mask.rows != b.height())) {
    return absl::InvalidArgumentError(
        "structure.mask must be empty or CV_8UC1 of the box's size");
  }
  const cv::Rect rect(b.x_min, b.y_min, b.width(), b.height());
  TrainingImage t;
  t.image = ColorAsRgb(frame)(rect).clone();
  if (!structure.mask.empty()) t.mask = structure.mask.clone();
  if (frame.range_kind != RangeKind::kNone) {
    DISCERN_ASSIGN_OR_RETURN(cv::Mat depth, DepthAtColorResolution(frame));
    t.depth_m = depth(rect).clone();
    t.intrinsics = frame.color_intrinsics;
    t.intrinsics.width = rect.width;
    t.intrinsics.height = rect.height;
    t.intrinsics.cx -= rect.x;
    t.intrinsics.cy -= rect.y;
  }
  return BuildModel(label, {t}, options);
}

}  // namespace discern::recognition
