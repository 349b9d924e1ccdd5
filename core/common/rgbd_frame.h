// File: core/common/rgbd_frame.h
//
// One RGB-D observation: a colour image of any size, range data from a second
// sensor with its own size and intrinsics (a depth image or a point set,
// organized or not), the rigid transform from the range sensor's frame to the
// colour camera's frame, a timestamp and a frame id. It covers the papers'
// three set-ups:
//   - registered Kinect: colour and depth 640x480, same intrinsics,
//   range_to_color = identity;
//   - range at a third of the colour resolution: depth 213x160 with
//   KinectIntrinsics().Scaled(1.0 / 3);
//   - a 176x144 time-of-flight camera beside a 1360x1024 colour camera,
//   range_to_color = [R | t].
// A frame may lack either: colour only (range_kind kNone), or range only
// (has_color false; the colour image is then a black placeholder on the range
// camera's grid, SetRangeOnlyColorGrid, so that every per-pixel result still
// has a grid, and the stages that need colour refuse the frame).
//
//   RgbdFrame frame = MakeRegisteredFrame(rgb, depth_m, KinectIntrinsics());
//   DISCERN_RETURN_IF_ERROR(Validate(frame));

#ifndef DISCERN_CORE_COMMON_RGBD_FRAME_H_
#define DISCERN_CORE_COMMON_RGBD_FRAME_H_

#include <cstdint>
#include <string>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/point_cloud.h"
#include "opencv2/core.hpp"

namespace discern {

enum class ColorFormat {
  kRgb8,   // CV_8UC3, R G B byte order
  kBgr8,   // CV_8UC3, B G R byte order (OpenCV's own)
  kMono8,  // CV_8UC1
};

enum class RangeKind {
  kNone,        // colour only
  kDepthImage,  // `depth` holds z in metres per range pixel
  kPoints,      // `points` holds 3D points in the range sensor frame
};

struct RgbdFrame {
  std::string frame_id;
  int64_t timestamp_ns = 0;  // sensor time, nanoseconds

  cv::Mat color;  // color_intrinsics.width x height, type per color_format
  ColorFormat color_format = ColorFormat::kRgb8;
  CameraIntrinsics color_intrinsics;
  // False for a range-only frame: `color` is a black placeholder of the grid
  // the results are given on.
  bool has_color = true;

  RangeKind range_kind = RangeKind::kNone;
  // kDepthImage: CV_32FC1 of range_intrinsics' size, z in metres, 0 or NaN = no
  // reading.
  cv::Mat depth;
  // kPoints: points in metres in the range sensor frame. Organized clouds may
  // come with range_intrinsics.
  PointCloud points;
  // Required for kDepthImage; for kPoints, optional (width 0 when absent).
  CameraIntrinsics range_intrinsics;

  // Maps range-sensor coordinates to colour-camera coordinates: p_color =
  // range_to_color * p_range.
  Eigen::Isometry3d range_to_color = Eigen::Isometry3d::Identity();
};

// OK, or kInvalidArgument naming the field and the reason: colour missing or of
// a type or size that disagrees with its format and intrinsics; intrinsics
// invalid; depth not CV_32FC1, of another size than range_intrinsics, or
// holding negative or infinite values; points invalid (see
// Validate(PointCloud)); a range_to_color whose rotation is not orthonormal
// with determinant +1, or that is not finite.
absl::Status Validate(const RgbdFrame& frame);

// OK, or kInvalidArgument when `transform` is not a finite rigid transform
// (|R^T R - I| > 1e-4, det R != 1).
absl::Status ValidateRigidTransform(const Eigen::Isometry3d& transform);

// The colour image as CV_8UC3 in RGB order (a copy only when conversion is
// needed).
cv::Mat ColorAsRgb(const RgbdFrame& frame);

// The colour image as CV_8UC1 grey.
cv::Mat ColorAsGray(const RgbdFrame& frame);

// A registered frame: colour (CV_8UC3 RGB) and depth (CV_32FC1 metres) share
// `intrinsics`.
RgbdFrame MakeRegisteredFrame(cv::Mat rgb, cv::Mat depth_m,
                              const CameraIntrinsics& intrinsics);

// A width x height pinhole camera at the cloud's origin looking along +z that
// sees every valid point: the principal point in the image's centre and the
// largest focal length (the same for both axes) that keeps all points inside.
// kInvalidArgument when the cloud has no valid point or a point is not in front
// of the origin (z <= 0: such a cloud, a 360-degree scan, has no such camera;
// give one with its intrinsics).
absl::StatusOr<CameraIntrinsics> VirtualCameraFor(const PointCloud& cloud,
                                                  int width, int height);

// Makes a frame with range data and no colour image a range-only frame
// (has_color false): the colour grid is the range camera's (range_intrinsics: a
// depth image's, an organized cloud's when given; an unorganized cloud, or an
// organized one without them, gets VirtualCameraFor's 640x480 camera), `color`
// a black RGB placeholder of its size, range_to_color the identity.
// kInvalidArgument for a frame without range data, and as VirtualCameraFor.
absl::Status SetRangeOnlyColorGrid(RgbdFrame& frame);

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_RGBD_FRAME_H_
