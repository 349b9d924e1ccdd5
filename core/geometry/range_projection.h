// File: core/geometry/range_projection.h
//
// The range data of a frame as 3D points, and the links between range points and colour pixels:
// back-projection of depth images, transformation into the colour camera, projection into the colour image.
//
//   DISCERN_ASSIGN_OR_RETURN(PointCloud cloud, RangeInColorFrame(frame));   // colour-camera frame
//   std::vector<Eigen::Vector2f> uv = ProjectPoints(cloud, frame.color_intrinsics);

#ifndef DISCERN_CORE_GEOMETRY_RANGE_PROJECTION_H_
#define DISCERN_CORE_GEOMETRY_RANGE_PROJECTION_H_

#include <limits>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/point_cloud.h"
#include "core/common/rgbd_frame.h"
#include "opencv2/core.hpp"

namespace discern::geometry {

// Back-projects a CV_32FC1 depth image (metres, 0/NaN = no reading) into an organized cloud of the same size
// in the depth camera's frame. kInvalidArgument when the image is not CV_32FC1 or its size disagrees with
// `intrinsics`.
absl::StatusOr<PointCloud> BackProjectDepth(const cv::Mat& depth_m, const CameraIntrinsics& intrinsics);

// The frame's range data in the range sensor's own frame (a depth image is back-projected; a point set is
// returned as it is). kInvalidArgument for a frame without range data or with invalid range data.
absl::StatusOr<PointCloud> RangeInSensorFrame(const RgbdFrame& frame);

// The frame's range data mapped by range_to_color into the colour camera's frame; the layout of the range
// data is kept (organized stays organized). Errors as RangeInSensorFrame.
absl::StatusOr<PointCloud> RangeInColorFrame(const RgbdFrame& frame);

// The pixel each point projects to in `intrinsics` (distortion applied); NaN for invalid points and for
// points with z <= 0. Pixels may lie outside the image: test with CameraIntrinsics::Contains.
std::vector<Eigen::Vector2f> ProjectPoints(const PointCloud& cloud, const CameraIntrinsics& intrinsics);

// The pixel one point projects to, `distorted` = intrinsics.HasDistortion() (hoisted by the caller): element
// i of ProjectPoints is ProjectPoint(cloud.points[i], intrinsics, distorted), bit for bit (ProjectPoints calls
// it), for callers that project a cloud in parts or without keeping the pixels.
inline Eigen::Vector2f ProjectPoint(const Eigen::Vector3f& p, const CameraIntrinsics& intrinsics, bool distorted) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  if (!IsValidPoint(p) || p.z() <= 0.0f) return {kNaN, kNaN};
  if (distorted) return intrinsics.Project(p.cast<double>()).cast<float>();
  return {static_cast<float>(intrinsics.fx * p.x() / p.z() + intrinsics.cx),
          static_cast<float>(intrinsics.fy * p.y() / p.z() + intrinsics.cy)};
}

}  // namespace discern::geometry

#endif  // DISCERN_CORE_GEOMETRY_RANGE_PROJECTION_H_
