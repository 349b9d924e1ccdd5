// File: core/geometry/upsample.h
//
// Linear up-sampling of low-resolution range data into the colour camera (the second paper's Section 2: a
// 176x144 time-of-flight image, moved by R,t into a 1360x1024 colour camera). The range grid is split into
// triangles, each triangle is transformed into the colour frame and rasterized with a depth test, and every
// colour pixel it covers gets the 3D point interpolated linearly (barycentric, perspective-correct) from the
// triangle's corners. Triangles that span a depth edge are skipped, so objects do not bleed into the
// background.
//
//   DISCERN_ASSIGN_OR_RETURN(PointCloud dense, UpsampleRangeToColor(frame, {}));
//   // dense.width == frame.color_intrinsics.width; dense.at(u, v) is the point seen at pixel (u, v).

#ifndef DISCERN_CORE_GEOMETRY_UPSAMPLE_H_
#define DISCERN_CORE_GEOMETRY_UPSAMPLE_H_

#include "absl/status/statusor.h"
#include "core/common/point_cloud.h"
#include "core/common/rgbd_frame.h"
#include "opencv2/core.hpp"

namespace discern::geometry {

struct UpsampleOptions {
  // A triangle is skipped when its corners' depths differ by more than this fraction of the nearest corner's
  // depth (a depth edge). Range: (0, 1].
  float max_relative_jump = 0.05f;
};

// An organized cloud of the colour image's size in the colour camera's frame: the interpolated point seen at
// each colour pixel, NaN where no range data covers it. Needs organized range data (a depth image or an
// organized point set): kInvalidArgument otherwise, or when the frame is invalid.
absl::StatusOr<PointCloud> UpsampleRangeToColor(const RgbdFrame& frame, const UpsampleOptions& options = {});

// The z of each point of an organized colour-resolution cloud as a CV_32FC1 depth image (0 = no data).
cv::Mat DepthImageOf(const PointCloud& organized);

}  // namespace discern::geometry

#endif  // DISCERN_CORE_GEOMETRY_UPSAMPLE_H_
