// File: core/common/point_cloud.h
//
// A set of 3D points in metres in one sensor's frame, optionally with colours. Invalid points (no reading) are
// NaN in all three coordinates and keep their slot, so that an organized cloud (height > 1) stays a
// width x height grid in row-major order, as PCL's organized clouds are. An unorganized cloud has height 1.
//
//   PointCloud cloud = PointCloud::Organized(640, 480);
//   cloud.at(x, y) = {0.1f, 0.2f, 1.0f};
//   if (IsValidPoint(cloud.points[i])) ...

#ifndef DISCERN_CORE_COMMON_POINT_CLOUD_H_
#define DISCERN_CORE_COMMON_POINT_CLOUD_H_

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "absl/status/status.h"

namespace discern {

struct Rgb8 {
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

inline bool IsValidPoint(const Eigen::Vector3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

inline Eigen::Vector3f InvalidPoint() {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  return {kNaN, kNaN, kNaN};
}

struct PointCloud {
  std::vector<Eigen::Vector3f> points;  // metres; NaN = invalid
  std::vector<Rgb8> colors;             // empty, or one per point
  int width = 0;                        // points per row (size() for unorganized clouds)
  int height = 1;                       // rows; > 1 means organized

  static PointCloud Organized(int width, int height);  // all points invalid, no colours
  static PointCloud Unorganized(std::vector<Eigen::Vector3f> points);

  bool IsOrganized() const { return height > 1; }
  bool HasColors() const { return !colors.empty(); }
  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  size_t CountValid() const;

  // Grid access for organized clouds; no bounds check.
  Eigen::Vector3f& at(int x, int y) { return points[static_cast<size_t>(y) * width + x]; }
  const Eigen::Vector3f& at(int x, int y) const { return points[static_cast<size_t>(y) * width + x]; }
};

// OK, or kInvalidArgument: width * height != number of points, colours of another count, or a point with
// some but not all coordinates finite (Inf counts as invalid data, not as "no reading").
absl::Status Validate(const PointCloud& cloud);

// The cloud with every valid point mapped by `transform` (invalid points stay NaN, layout kept).
PointCloud Transformed(const PointCloud& cloud, const Eigen::Isometry3d& transform);

// Visits the valid points of an organized cloud in the (2 radius + 1)^2 window around (x, y), clipped to the
// grid, including (x, y) itself: f(int nx, int ny, const Eigen::Vector3f& point).
template <typename F>
void ForEachGridNeighbor(const PointCloud& cloud, int x, int y, int radius, F&& f) {
  const int y0 = std::max(0, y - radius), y1 = std::min(cloud.height - 1, y + radius);
  const int x0 = std::max(0, x - radius), x1 = std::min(cloud.width - 1, x + radius);
  for (int ny = y0; ny <= y1; ++ny) {
    for (int nx = x0; nx <= x1; ++nx) {
      const Eigen::Vector3f& p = cloud.at(nx, ny);
      if (IsValidPoint(p)) f(nx, ny, p);
    }
  }
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_POINT_CLOUD_H_
