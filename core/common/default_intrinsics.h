// File: core/common/default_intrinsics.h
//
// Intrinsics for an image that came without any: a pinhole camera with the
// stated horizontal field of view, square pixels and the principal point in
// the middle (pixel-centre convention), no distortion. The server derives a
// frame's missing intrinsics this way and says so in the result's warnings;
// 60 degrees is a typical webcam or phone camera (a Kinect's is 62.7).
//
//   CameraIntrinsics k = IntrinsicsFromFieldOfView(800, 640);  // fx = fy =
//   692.8

#ifndef DISCERN_CORE_COMMON_DEFAULT_INTRINSICS_H_
#define DISCERN_CORE_COMMON_DEFAULT_INTRINSICS_H_

#include <cmath>
#include <numbers>
#include <string>

#include "absl/strings/str_format.h"
#include "core/common/camera_intrinsics.h"

namespace discern {

inline constexpr double kDefaultHorizontalFovDeg = 60.0;

// `width` x `height` (each > 0) with `horizontal_fov_deg` in (0, 180).
inline CameraIntrinsics IntrinsicsFromFieldOfView(
    int width, int height,
    double horizontal_fov_deg = kDefaultHorizontalFovDeg) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width /
                std::tan(0.5 * horizontal_fov_deg * std::numbers::pi / 180.0);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

// "derived from the 800x640 image with a 60-degree horizontal field of view
// (fx = fy = 692.8, centre 399.5, 319.5)", for warnings.
inline std::string DescribeDerivedIntrinsics(const CameraIntrinsics& k) {
  return absl::StrFormat(
      "derived from the %dx%d image with a %g-degree horizontal field of view "
      "(fx = fy = %.1f, centre %.1f, %.1f)",
      k.width, k.height, kDefaultHorizontalFovDeg, k.fx, k.cx, k.cy);
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_DEFAULT_INTRINSICS_H_
