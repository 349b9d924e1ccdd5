// File: core/io/ros_messages.h
//
// The ROS messages an RGB-D recording carries, decoded from their serialized
// bytes, and turned into discern's types.
//
// Serializations:
//   MessageEncoding::kCdr   ROS 2: a 4-byte encapsulation header (0x00 0x00
//                           CDR big endian, 0x00 0x01 CDR little endian, 0x00
//                           0x06 / 0x00 0x07 plain XCDR2 big / little endian,
//                           two option bytes), then the fields, each primitive
//                           aligned to its size counted from the end of the
//                           header (XCDR2: to at most 4 bytes); strings are a
//                           uint32 length that counts a terminating NUL, the
//                           bytes and the NUL; sequences a uint32 count.
//   MessageEncoding::kRos1  ROS 1: little endian, packed (no alignment),
//                           strings without a NUL, Header with its uint32 seq.
// Every length is checked against the bytes left before it is used; a message
// shorter than its schema, a string without its NUL, or a sequence longer than
// the message is kInvalidArgument naming the field.
//
// Messages: sensor_msgs/Image, sensor_msgs/CompressedImage,
// sensor_msgs/CameraInfo, sensor_msgs/PointCloud2, tf2_msgs/TFMessage.
// Views of the payload (data) point into the caller's bytes, which must
// outlive them.
//
//   DISCERN_ASSIGN_OR_RETURN(RosImage img, DecodeImage(bytes,
//   MessageEncoding::kCdr)); DISCERN_ASSIGN_OR_RETURN(cv::Mat depth_m,
//   DepthFromImage(img, 1000.0));

#ifndef DISCERN_CORE_IO_ROS_MESSAGES_H_
#define DISCERN_CORE_IO_ROS_MESSAGES_H_

#include <array>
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
#include "core/io/recording.h"
#include "opencv2/core.hpp"

namespace discern::io {

struct RosHeader {
  int64_t stamp_ns = 0;  // sec * 1e9 + nanosec
  std::string frame_id;
};

struct RosImage {
  RosHeader header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::string encoding;  // "rgb8", "16UC1", ...
  bool is_bigendian = false;
  uint32_t step = 0;      // bytes per row
  std::string_view data;  // step * height bytes (at least)
};

struct RosCompressedImage {
  RosHeader header;
  std::string format;  // "jpeg", "png", "bgr8; jpeg compressed bgr8",
                       // "16UC1; compressedDepth png", ...
  std::string_view data;
};

struct RosCameraInfo {
  RosHeader header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::string distortion_model;  // "plumb_bob", "rational_polynomial", ...
  std::vector<double> d;
  std::array<double, 9> k{};  // row-major 3x3
  std::array<double, 9> r{};
  std::array<double, 12> p{};
};

struct RosPointField {
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;  // 1 INT8 .. 8 FLOAT64 (sensor_msgs/PointField)
  uint32_t count = 0;
};

struct RosPointCloud2 {
  RosHeader header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::vector<RosPointField> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0;
  uint32_t row_step = 0;
  std::string_view data;
  bool is_dense = false;
};

struct RosTransform {
  RosHeader header;  // header.frame_id: the parent frame
  std::string child_frame_id;
  Eigen::Isometry3d parent_from_child = Eigen::Isometry3d::Identity();
};

// The largest element count of any sequence or string, and the largest image
// or cloud side, that the decoders accept.
inline constexpr uint32_t kMaxRosImageSide = 16384;

absl::StatusOr<RosHeader> DecodeHeader(std::string_view bytes,
                                       MessageEncoding encoding);
absl::StatusOr<RosImage> DecodeImage(std::string_view bytes,
                                     MessageEncoding encoding);
absl::StatusOr<RosCompressedImage> DecodeCompressedImage(
    std::string_view bytes, MessageEncoding encoding);
absl::StatusOr<RosCameraInfo> DecodeCameraInfo(std::string_view bytes,
                                               MessageEncoding encoding);
absl::StatusOr<RosPointCloud2> DecodePointCloud2(std::string_view bytes,
                                                 MessageEncoding encoding);
absl::StatusOr<std::vector<RosTransform>> DecodeTfMessage(
    std::string_view bytes, MessageEncoding encoding);

struct DecodedColor {
  cv::Mat image;  // CV_8UC3 (format kRgb8 or kBgr8) or CV_8UC1 (kMono8)
  ColorFormat format = ColorFormat::kRgb8;
};

// Colour from an Image: rgb8, bgr8, rgba8, bgra8 (alpha dropped), mono8.
// kInvalidArgument for any other encoding (named), a step shorter than a row,
// or data shorter than step * height.
absl::StatusOr<DecodedColor> ColorFromImage(const RosImage& image);

// Colour from a CompressedImage (JPEG or PNG, whatever the format string
// says): CV_8UC3 RGB, or CV_8UC1 for a grey image.
absl::StatusOr<DecodedColor> ColorFromCompressedImage(
    const RosCompressedImage& image);

// Depth in metres (CV_32FC1, 0 = no reading) from an Image: 16UC1 or mono16
// (value / units_per_metre; ROS's convention is millimetres, 1000) or 32FC1
// (metres; NaN and +-Inf become 0, negative values are an error).
absl::StatusOr<cv::Mat> DepthFromImage(const RosImage& image,
                                       double units_per_metre);

// Depth from a CompressedImage in compressed_depth_image_transport's layout
// ("16UC1; compressedDepth png" or "32FC1; compressedDepth png"): a 12-byte
// header (int32 format, float32 depth quantisation A and B) and a 16-bit PNG
// holding millimetres (16UC1, divided by units_per_metre) or quantised inverse
// depth (32FC1: z = A / (v - B), v = 0 no reading). Other formats ("rvl") are
// kInvalidArgument naming them.
absl::StatusOr<cv::Mat> DepthFromCompressedImage(
    const RosCompressedImage& image, double units_per_metre);

// Intrinsics from K, width, height and D. D is taken for plumb_bob and
// rational_polynomial (k1 k2 p1 p2 k3, OpenCV's order; rational_polynomial's
// k4..k6 must be 0) and must be all zero for any other model. Errors name the
// field (a zero focal length, a size of 0, ...).
absl::StatusOr<CameraIntrinsics> IntrinsicsFromCameraInfo(
    const RosCameraInfo& info);

// A PointCloud2 as points (x, y, z as FLOAT32 or FLOAT64) with colours when it
// has an "rgb" or "rgba" field (packed 0x00RRGGBB in a FLOAT32 or UINT32, any
// byte order), any field order and padding. Organized (height > 1) clouds keep
// their grid. Errors: no x/y/z field, fields that overlap the point's end,
// data shorter than row_step * height, a row_step shorter than a row.
absl::StatusOr<PointCloud> CloudFromPointCloud2(const RosPointCloud2& cloud);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_ROS_MESSAGES_H_
