#include "core/common/point_cloud.h"

#include "absl/strings/str_cat.h"

namespace discern {

PointCloud PointCloud::Organized(int width, int height) {
  PointCloud cloud;
  cloud.width = width;
  cloud.height = height;
  cloud.points.assign(static_cast<size_t>(width) * height, InvalidPoint());
  return cloud;
}

PointCloud PointCloud::Unorganized(std::vector<Eigen::Vector3f> points) {
  PointCloud cloud;
  cloud.width = static_cast<int>(points.size());
  cloud.height = 1;
  cloud.points = std::move(points);
  return cloud;
}

size_t PointCloud::CountValid() const {
  size_t n = 0;
  for (const auto& p : points) n += IsValidPoint(p) ? 1 : 0;
  return n;
}

absl::Status Validate(const PointCloud& cloud) {
  if (cloud.width < 0 || cloud.height < 1 ||
      static_cast<size_t>(cloud.width) * static_cast<size_t>(cloud.height) != cloud.points.size()) {
    return absl::InvalidArgumentError(absl::StrCat("point cloud: width x height = ", cloud.width, "x",
                                                   cloud.height, " does not match its ", cloud.points.size(),
                                                   " points"));
  }
  if (!cloud.colors.empty() && cloud.colors.size() != cloud.points.size()) {
    return absl::InvalidArgumentError(absl::StrCat("point cloud: ", cloud.colors.size(), " colours for ",
                                                   cloud.points.size(), " points"));
  }
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    const int finite = std::isfinite(p.x()) + std::isfinite(p.y()) + std::isfinite(p.z());
    const int nan = std::isnan(p.x()) + std::isnan(p.y()) + std::isnan(p.z());
    if (finite != 3 && nan != 3) {
      return absl::InvalidArgumentError(absl::StrCat("point cloud: point ", i, " = (", p.x(), ", ", p.y(), ", ",
                                                     p.z(), ") mixes finite and non-finite coordinates or "
                                                     "holds Inf; invalid points must be NaN in x, y and z"));
    }
  }
  return absl::OkStatus();
}

PointCloud Transformed(const PointCloud& cloud, const Eigen::Isometry3d& transform) {
  PointCloud out = cloud;
  const Eigen::Isometry3f t = transform.cast<float>();
  for (auto& p : out.points) {
    if (IsValidPoint(p)) p = t * p;
  }
  return out;
}

}  // namespace discern
