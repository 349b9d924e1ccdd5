// File: core/common/camera_intrinsics.h
//
// Pinhole intrinsics of one sensor, with optional Brown-Conrady distortion in OpenCV's order. Pixel (0, 0) is
// the centre of the top-left pixel; x right, y down, z forward, metres.
//
//   CameraIntrinsics k = KinectIntrinsics();          // 640x480, f = 525, c = (319.5, 239.5)
//   Eigen::Vector2d uv = k.Project({0.1, 0.0, 1.0});  // (372, 239.5)
//   Eigen::Vector3d p = k.BackProject(uv, 1.0);       // (0.1, 0.0, 1.0)

#ifndef DISCERN_CORE_COMMON_CAMERA_INTRINSICS_H_
#define DISCERN_CORE_COMMON_CAMERA_INTRINSICS_H_

#include <array>

#include "Eigen/Core"
#include "absl/status/status.h"

namespace discern {

struct CameraIntrinsics {
  int width = 0;   // pixels, > 0
  int height = 0;  // pixels, > 0
  double fx = 0.0;  // focal lengths in pixels, > 0
  double fy = 0.0;
  double cx = 0.0;  // principal point in pixels
  double cy = 0.0;
  // k1, k2, p1, p2, k3 (OpenCV order). All zero means an ideal pinhole.
  std::array<double, 5> distortion = {0.0, 0.0, 0.0, 0.0, 0.0};

  bool HasDistortion() const;

  // The pixel a camera-frame point projects to (distortion applied). The point must have z > 0; the result is
  // not clipped to the image.
  Eigen::Vector2d Project(const Eigen::Vector3d& point) const;

  // The camera-frame point at `depth` metres (along z) seen at `pixel`; undoes distortion iteratively.
  Eigen::Vector3d BackProject(const Eigen::Vector2d& pixel, double depth) const;

  // True when `pixel` lies inside the image (half-pixel border included).
  bool Contains(const Eigen::Vector2d& pixel) const;

  // The same camera at another resolution: width and height are multiplied by `scale` (rounded), focal length
  // and principal point follow so that the field of view is kept (pixel-centre convention).
  CameraIntrinsics Scaled(double scale) const;
};

// OK, or kInvalidArgument naming the field: sizes <= 0 or above 16384, focal lengths <= 0 or not finite,
// principal point or distortion not finite.
absl::Status Validate(const CameraIntrinsics& intrinsics);

// The papers' and datasets' standard Kinect: 640x480, fx = fy = 525, c = (319.5, 239.5).
CameraIntrinsics KinectIntrinsics();

// The second paper's sensors: a SwissRanger SR3000 time-of-flight camera (176x144, 47.5 x 39.6 degrees) and
// a Prosilica GC1350C colour camera with a 14 mm lens (1360x1024, 28 degrees horizontal field of view).
CameraIntrinsics Sr3000Intrinsics();
CameraIntrinsics Gc1350Intrinsics();

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_CAMERA_INTRINSICS_H_
