#include "core/geometry/range_projection.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace discern::geometry {

absl::StatusOr<PointCloud> BackProjectDepth(const cv::Mat& depth_m, const CameraIntrinsics& intrinsics) {
  if (depth_m.type() != CV_32FC1) {
    return absl::InvalidArgumentError("depth: back-projection needs a CV_32FC1 image in metres");
  }
  if (depth_m.cols != intrinsics.width || depth_m.rows != intrinsics.height) {
    return absl::InvalidArgumentError(absl::StrCat("depth: image is ", depth_m.cols, "x", depth_m.rows,
                                                   " but its intrinsics say ", intrinsics.width, "x",
                                                   intrinsics.height));
  }
  PointCloud cloud = PointCloud::Organized(depth_m.cols, depth_m.rows);
  const bool distorted = intrinsics.HasDistortion();
  const double inv_fx = 1.0 / intrinsics.fx, inv_fy = 1.0 / intrinsics.fy;
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* row = depth_m.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const float z = row[x];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      if (distorted) {
        cloud.at(x, y) = intrinsics.BackProject({x, y}, z).cast<float>();
      } else {
        cloud.at(x, y) = {static_cast<float>((x - intrinsics.cx) * inv_fx * z),
                          static_cast<float>((y - intrinsics.cy) * inv_fy * z), z};
      }
    }
  }
  return cloud;
}

absl::StatusOr<PointCloud> RangeInSensorFrame(const RgbdFrame& frame) {
  switch (frame.range_kind) {
    case RangeKind::kNone:
      return absl::InvalidArgumentError("range: the frame has no range data (depth image or points)");
    case RangeKind::kDepthImage:
      return BackProjectDepth(frame.depth, frame.range_intrinsics);
    case RangeKind::kPoints:
      if (absl::Status s = Validate(frame.points); !s.ok()) return s;
      return frame.points;
  }
  return absl::InternalError("range: unknown range kind");
}

absl::StatusOr<PointCloud> RangeInColorFrame(const RgbdFrame& frame) {
  absl::StatusOr<PointCloud> cloud = RangeInSensorFrame(frame);
  if (!cloud.ok()) return cloud.status();
  if (frame.range_to_color.matrix().isIdentity(0.0)) return cloud;
  return Transformed(*cloud, frame.range_to_color);
}

std::vector<Eigen::Vector2f> ProjectPoints(const PointCloud& cloud, const CameraIntrinsics& intrinsics) {
  std::vector<Eigen::Vector2f> pixels(cloud.size());
  const bool distorted = intrinsics.HasDistortion();
  for (size_t i = 0; i < cloud.size(); ++i) pixels[i] = ProjectPoint(cloud.points[i], intrinsics, distorted);
  return pixels;
}

}  // namespace discern::geometry
