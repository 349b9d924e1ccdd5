// File: core/io/pcd_io.h
//
// PCD files (PCL's point cloud format) through PCL: ascii, binary and
// binary_compressed; organized (height > 1) and unorganized; fields x y z (F4
// or F8) with optional rgb (float-packed, F4) or rgba (U4, 0xAARRGGBB) and
// label. Points without a reading are NaN and keep their grid slot in organized
// clouds. PCL stays inside the .cc file: callers see discern::PointCloud only.
//
//   DISCERN_ASSIGN_OR_RETURN(PointCloud cloud, io::ReadPcd("scene.pcd"));
//   DISCERN_ASSIGN_OR_RETURN(RgbdFrame frame, io::ReadPcdFrame("learn0.pcd",
//   {}));

#ifndef DISCERN_CORE_IO_PCD_IO_H_
#define DISCERN_CORE_IO_PCD_IO_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/point_cloud.h"
#include "core/common/rgbd_frame.h"

namespace discern::io {

enum class PcdDataFormat { kAscii, kBinary, kBinaryCompressed };

// Everything a PCD file holds that the project uses.
struct PcdContents {
  PointCloud cloud;  // points (metres), colours when the file has rgb or rgba
  std::vector<int32_t>
      labels;  // one per point when the file has a "label" field, else empty
  PcdDataFormat data_format = PcdDataFormat::kBinary;
  // VIEWPOINT: the sensor pose in the cloud's frame (identity for nearly every
  // file).
  Eigen::Isometry3d sensor_pose = Eigen::Isometry3d::Identity();
};

// Reads a PCD file. Errors: kNotFound for a missing file; kInvalidArgument
// naming the header entry or field for a malformed header
// (FIELDS/SIZE/TYPE/COUNT disagree, WIDTH x HEIGHT != POINTS, a DATA format not
// spelled exactly ascii / binary / binary_compressed, a line of blanks, a
// repeated line, FIELDS SIZE TYPE COUNT POINTS out of this order, no POINTS, a
// point over 1 MiB, or any header PCL would read differently), a missing x, y
// or z field, a field of the wrong size or type (x/y/z must be F4 or F8,
// rgb/rgba 4 bytes), a file shorter than its header promises (truncated) or
// whose compressed body does not decompress (corrupt), and a point with an
// infinite coordinate. A point with any NaN coordinate becomes fully NaN
// (invalid) and keeps its slot.
absl::StatusOr<PcdContents> ReadPcdContents(const std::string& path);

// The same from the bytes of a PCD file in memory (e.g. received over the
// network).
absl::StatusOr<PcdContents> DecodePcd(std::string_view bytes);

// ReadPcdContents(path).cloud.
absl::StatusOr<PointCloud> ReadPcd(const std::string& path);

struct ReadPcdFrameOptions {
  // Intrinsics of the organized cloud's grid, used as both the colour and the
  // range intrinsics. Their size must equal the cloud's; the default is the
  // Kinect's (640x480, f = 525, c = (319.5, 239.5)).
  CameraIntrinsics intrinsics = KinectIntrinsics();
  // An unorganized cloud is seen through the camera of `intrinsics` when true
  // (the camera it was taken with: an mOSD scene's Kinect, or intrinsics the
  // user gives), and otherwise through a virtual camera of virtual_width x
  // virtual_height that sees all its points (VirtualCameraFor, rgbd_frame.h).
  bool unorganized_in_intrinsics = false;
  int virtual_width = 640;
  int virtual_height = 480;
  int64_t timestamp_ns = 0;
};

// A coloured PCD as a registered frame: colour = the points' colours as a
// CV_8UC3 RGB image of the cloud's size (colours are kept at NaN points, as
// mOSD and PCL's grabbers store them), range = kPoints with the organized
// cloud, range and colour intrinsics = options.intrinsics, range_to_color =
// identity, frame_id = the file stem. An unorganized cloud is first seen
// through a camera (FrameFromUnorganizedCloud; options say which). Errors:
// those of ReadPcd and of the From*Cloud functions.
absl::StatusOr<RgbdFrame> ReadPcdFrame(const std::string& path,
                                       const ReadPcdFrameOptions& options = {});

// What ReadPcdFrame does after reading, for a cloud already loaded (a file of
// a PCD folder, sequence.h): the frame of an organized cloud on its grid, or
// of an unorganized one through options' camera or the virtual camera, as
// ReadPcdFrame says. frame_id and timestamp_ns are left to the caller.
// Errors: those of the From*Cloud functions and VirtualCameraFor.
absl::StatusOr<RgbdFrame> FrameFromCloud(PointCloud cloud,
                                         const ReadPcdFrameOptions& options);

// The frame of an already loaded organized coloured cloud. Errors: an
// unorganized cloud, a cloud without colours, intrinsics of another size than
// the cloud.
absl::StatusOr<RgbdFrame> FrameFromOrganizedCloud(
    PointCloud cloud, const CameraIntrinsics& intrinsics);

// An unorganized coloured cloud seen through a pinhole camera at its origin
// looking along +z (`intrinsics`; distortion is not applied): each point is
// projected to its nearest pixel and the nearest point (smallest z; ties to
// the lower index) owns it, giving the organized cloud of the camera's grid
// (invalid where no point falls) and its colour image (black there), as
// FrameFromOrganizedCloud makes a frame of. `owner`, when given, gets per
// pixel the index of the point that owns it (CV_32SC1, -1 none), so that
// per-point data such as labels maps to pixels. Points outside the image are
// not in the frame. Errors: an organized cloud or one without colours,
// invalid intrinsics, and no point inside the image.
absl::StatusOr<RgbdFrame> FrameFromUnorganizedCloud(
    const PointCloud& cloud, const CameraIntrinsics& intrinsics,
    cv::Mat* owner = nullptr);

struct WritePcdOptions {
  PcdDataFormat data_format = PcdDataFormat::kBinaryCompressed;
  // Write colours as "rgba" (U4) rather than float-packed "rgb" (F4).
  bool rgba = false;
};

// Writes `cloud` (with its colours and, when non-empty, one label per point) as
// PCD v0.7 through PCL. Errors: an invalid cloud (Validate), labels of another
// count, an unwritable path.
absl::Status WritePcd(const std::string& path, const PointCloud& cloud,
                      const WritePcdOptions& options = {},
                      const std::vector<int32_t>& labels = {});

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_PCD_IO_H_
