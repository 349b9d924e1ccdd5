#include "core/regionlets/frame_data.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/geometry/range_projection.h"

namespace discern::regionlets {

absl::Status Validate(const FrameDataOptions& o) {
  if (o.range_target_width < 0 || o.range_target_width > 16384) {
    return absl::InvalidArgumentError(
        absl::StrCat("range_target_width: must be in [0, 16384], got ",
                     o.range_target_width));
  }
  if (!(o.visibility_relative_jump > 0.0f &&
        o.visibility_relative_jump <= 1.0f)) {
    return absl::InvalidArgumentError(
        absl::StrCat("visibility_relative_jump: must be in (0, 1], got ",
                     o.visibility_relative_jump));
  }
  const auto& p = o.paint;
  if (!(p.spacing_factor > 0.0f && p.spacing_factor <= 4.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "paint.spacing_factor: must be in (0, 4], got ", p.spacing_factor));
  }
  if (!(p.min_radius_px >= 0.0f) || !(p.max_radius_px >= p.min_radius_px) ||
      !std::isfinite(p.max_radius_px)) {
    return absl::InvalidArgumentError(
        "paint: needs 0 <= min_radius_px <= max_radius_px (finite)");
  }
  if (!(p.max_relative_jump > 0.0f && p.max_relative_jump <= 1.0f)) {
    return absl::InvalidArgumentError(
        "paint.max_relative_jump: must be in (0, 1]");
  }
  return absl::OkStatus();
}

absl::StatusOr<FrameData> PrepareFrame(const RgbdFrame& frame,
                                       const FrameDataOptions& o) {
  if (absl::Status s = Validate(o); !s.ok()) return s;
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  FrameData data;
  data.image_size = frame.color.size();
  data.rgb = ColorAsRgb(frame);
  data.focal_px = 0.5 * (frame.color_intrinsics.fx + frame.color_intrinsics.fy);
  data.has_color = frame.has_color;
  if (frame.range_kind == RangeKind::kNone) {
    data.has_range = false;
    data.owner = cv::Mat(data.image_size, CV_32SC1, cv::Scalar(-1));
    return data;
  }
  absl::StatusOr<PointCloud> full = geometry::RangeInColorFrame(frame);
  if (!full.ok()) return full.status();
  int stride = 1;
  if (full->IsOrganized() && o.range_target_width > 0 &&
      full->width > o.range_target_width) {
    stride = full->width / o.range_target_width;
  }
  data.range_stride = stride;
  if (stride > 1) {
    const int w = (full->width + stride - 1) / stride,
              h = (full->height + stride - 1) / stride;
    data.cloud = PointCloud::Organized(w, h);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x)
        data.cloud.at(x, y) = full->at(x * stride, y * stride);
    }
    data.frame_cloud = std::move(*full);
    data.frame_cloud.colors.clear();
  } else {
    data.cloud = std::move(*full);
    data.cloud.colors.clear();
  }
  data.pixels = geometry::ProjectPoints(data.cloud, frame.color_intrinsics);
  const std::vector<float> radii =
      geometry::EstimatePaintRadii(data.cloud, data.pixels, o.paint);
  // Painting writes up to (2 floor(r) + 3)^2 pixels a point: wide discs over
  // many points are refused before they are painted (about a second of one
  // core at the limit; a 640x480 frame at the defaults paints about 1e7).
  constexpr double kMaxPaintedPixels = 3e8;
  double painted = 0.0;
  for (float r : radii) {
    const double side = 2.0 * std::floor(std::max(0.0f, r)) + 3.0;
    painted += side * side;
  }
  if (painted > kMaxPaintedPixels) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "paint_max_radius_px: painting ", data.cloud.size(),
        " range points with discs of up to ", o.paint.max_radius_px,
        " px writes ", painted, " pixels, over the limit of ",
        kMaxPaintedPixels, "; lower paint_max_radius_px"));
  }
  data.owner = geometry::PaintPointIndices(data.pixels, data.cloud, radii,
                                           data.image_size);
  const int width = data.image_size.width, height = data.image_size.height;
  data.pixel_of_point.assign(data.cloud.size(), -1);
  for (size_t i = 0; i < data.cloud.size(); ++i) {
    const Eigen::Vector2f& uv = data.pixels[i];
    if (!std::isfinite(uv.x())) continue;
    const int x = static_cast<int>(std::lround(uv.x())),
              y = static_cast<int>(std::lround(uv.y()));
    if (x < 0 || y < 0 || x >= width || y >= height) continue;
    const int owner = data.owner.at<int32_t>(y, x);
    if (owner < 0) continue;
    const float z = data.cloud.points[i].z(), zo = data.cloud.points[owner].z();
    if (static_cast<size_t>(owner) == i ||
        z - zo <= o.visibility_relative_jump * z) {
      data.pixel_of_point[i] = y * width + x;
    }
  }
  return data;
}

}  // namespace discern::regionlets
