// File: core/io/intrinsics_io.h
//
// Camera intrinsics files, in three formats (detected from the content):
//   - OpenCV FileStorage YAML or XML, as written by OpenCV's calibration tools
//   and ROS camera_info:
//     camera_matrix (or K / cameraMatrix) 3x3, distortion_coefficients (or D /
//     dist_coeffs / distCoeffs; optional, k1 k2 p1 p2 [k3]), image_width /
//     image_height (or width / height). A matrix may be an
//     !!opencv-matrix, a {rows, cols, data} map or a plain list of 9 numbers.
//   - The PCL grabber XML (<rgb> and <depth> with focal_length_x/y,
//   principal_point_x/y; the depth part also
//     z_multiplication_factor). It stores no image size: pass one in the
//     options.
//   - JSON: {"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5,
//   "cy": 239.5,
//            "distortion": [k1, k2, p1, p2, k3]}  ("distortion" optional, up to
//            5 entries).
//
//   DISCERN_ASSIGN_OR_RETURN(CameraIntrinsics k,
//   io::ReadIntrinsics("camera.yaml"));

#ifndef DISCERN_CORE_IO_INTRINSICS_IO_H_
#define DISCERN_CORE_IO_INTRINSICS_IO_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"

namespace discern::io {

enum class IntrinsicsSensor {
  kColor,  // the <rgb> part of a PCL grabber XML
  kDepth,  // the <depth> part
};

struct ReadIntrinsicsOptions {
  // Image size for files that state none (the PCL grabber XML); 0 = the file
  // must state it. A size in the file always wins.
  int width = 0;
  int height = 0;
  IntrinsicsSensor sensor = IntrinsicsSensor::kColor;
};

// Reads an intrinsics file (any of the formats above). Errors: kNotFound for a
// missing file; kInvalidArgument naming the path and the field for a missing or
// malformed field (e.g. "missing field 'fy'"), a parse error, an unsupported
// distortion model (non-zero coefficients beyond k3), skew, and intrinsics that
// fail Validate(CameraIntrinsics) (fx <= 0, ...).
absl::StatusOr<CameraIntrinsics> ReadIntrinsics(
    const std::string& path, const ReadIntrinsicsOptions& options = {});

// The same from the text of a file (format detected from the content).
absl::StatusOr<CameraIntrinsics> ParseIntrinsics(
    std::string_view text, const ReadIntrinsicsOptions& options = {});

// Both sensors of a PCL grabber XML, and its depth scale (1 /
// z_multiplication_factor units per metre; the sample sequence stores
// millimetres, factor 0.001 -> 1000).
struct PclGrabberCalibration {
  CameraIntrinsics color;
  CameraIntrinsics depth;
  double depth_units_per_metre = 1000.0;
};
absl::StatusOr<PclGrabberCalibration> ReadPclGrabberCalibration(
    const std::string& path, int width, int height);

// The JSON form above (distortion written only when non-zero); errors for
// invalid intrinsics.
absl::StatusOr<std::string> IntrinsicsToJson(
    const CameraIntrinsics& intrinsics);
absl::Status WriteIntrinsicsJson(const std::string& path,
                                 const CameraIntrinsics& intrinsics);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_INTRINSICS_IO_H_
