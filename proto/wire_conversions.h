// File: proto/wire_conversions.h
//
// The conversions between the discern.v1 wire messages and the core types that
// both ends of the wire need: frames (the client sends them, the server decodes
// them), and structures, planes, detections, masks and the scene label image
// (the server sends them, the client and the tests decode them). The server
// adds its own (options, pipelines, whole results, object models) in
// server/proto_conversions.h; this library links core/common and core/io only,
// never the pipeline, so the client stays free of PCL.
//
// Decoding validates everything a peer can get wrong (sizes against data
// lengths, strides, NaN/Inf, focal lengths, singular or non-rigid transforms,
// unknown enums) and answers kInvalidArgument naming the field
// ("frame.color.raw.data", "frame.range_to_color.matrix", ...) and the reason.
// Encoded images go through core/io (DecodeColorImage, DecodeDepthImage,
// EncodePng), so this file never touches a codec itself.
//
//   DISCERN_ASSIGN_OR_RETURN(RgbdFrame frame, FrameFromProto(request.frame()));
//   DISCERN_ASSIGN_OR_RETURN(v1::Frame wire, FrameToProto(frame, {.encode_png =
//   true}));

#ifndef DISCERN_PROTO_WIRE_CONVERSIONS_H_
#define DISCERN_PROTO_WIRE_CONVERSIONS_H_

#include <string>
#include <string_view>
#include <vector>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/label_image.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "discern/v1/frame.pb.h"
#include "discern/v1/scene.pb.h"
#include "opencv2/core.hpp"

namespace discern::wire {

// --- Field helpers
// ------------------------------------------------------------------------------------------

// kInvalidArgument "<field>: <reason>".
absl::Status Invalid(const std::string& field, const std::string& reason);
// `status` with "<field>: " in front of its message (OK stays OK).
absl::Status Prefixed(const absl::Status& status, const std::string& field);
// `status` under the message field `parent`: a message that starts with a field
// path ("pipelines[1]: ...") becomes "<parent>.pipelines[1]: ...", any other
// "<parent>: <message>" (OK stays OK).
absl::Status UnderField(const absl::Status& status, const std::string& parent);

Eigen::Vector3d ToEigen(const v1::Vector3& v);
void ToProto(const PixelBox& box, v1::BoundingBox* proto);
PixelBox FromProto(const v1::BoundingBox& proto);

// --- Frames
// ---------------------------------------------------------------------------------------------------

// The longest frame_id accepted, in bytes (as for model labels): ids are echoed
// in results and kept in a stream's dropped-frame report.
inline constexpr size_t kMaxFrameIdBytes = 256;

// OK, or kInvalidArgument "<field>.frame_id: must have at most 256 bytes, got
// N".
absl::Status CheckFrameId(std::string_view frame_id, const std::string& field);

// The core frame of a wire frame (colour, range, intrinsics, transform, id,
// timestamp), validated with Validate(RgbdFrame) as well. The frame_id is
// checked first (CheckFrameId), before any image is decoded. `field` prefixes
// every error message. Missing colour intrinsics are derived from the image's
// size (IntrinsicsFromFieldOfView, core/common/default_intrinsics.h); missing
// range intrinsics of a depth image are the colour ones when the sizes agree,
// else derived the same way; each derivation adds a line to `warnings` (when
// given) naming the field and the values.
absl::StatusOr<RgbdFrame> FrameFromProto(
    const v1::Frame& proto, const std::string& field = "frame",
    std::vector<std::string>* warnings = nullptr);

struct FrameEncoding {
  // false: raw colour bytes (RGB8/BGR8/MONO8 as the frame has them) and raw
  // float32 depth in metres. true: colour as PNG and depth as a 16-bit PNG in
  // millimetres (about a quarter of the bytes; costs encoding time). Point
  // sets are always raw float32.
  bool encode_png = false;
};

// The wire form of a core frame: colour and depth as `encoding` says or a
// packed point set, intrinsics, the transform as a 4x4 matrix. Errors: those of
// CheckFrameId and Validate(RgbdFrame); with encode_png, depths beyond 65.535
// m. The second form writes into an existing message (e.g.
// request.mutable_frame()).
absl::StatusOr<v1::Frame> FrameToProto(const RgbdFrame& frame,
                                       const FrameEncoding& encoding = {});
absl::Status FrameToProto(const RgbdFrame& frame, v1::Frame* proto,
                          const FrameEncoding& encoding = {});

absl::StatusOr<CameraIntrinsics> IntrinsicsFromProto(
    const v1::CameraIntrinsics& proto, const std::string& field);
void IntrinsicsToProto(const CameraIntrinsics& intrinsics,
                       v1::CameraIntrinsics* proto);

// Unset -> identity. A matrix needs 16 finite values with the last row 0 0 0 1;
// rotation_translation needs 9 + 3 finite values; both must be rigid
// (orthonormal rotation, determinant +1).
absl::StatusOr<Eigen::Isometry3d> TransformFromProto(
    const v1::RigidTransform& proto, const std::string& field);
void TransformToProto(const Eigen::Isometry3d& transform,
                      v1::RigidTransform* proto);

// A colour image (raw pixels or PNG/JPEG) -> CV_8UC3 / CV_8UC1 and its format.
// Encoded grey images stay mono.
struct DecodedColor {
  cv::Mat image;
  ColorFormat format = ColorFormat::kRgb8;
};
absl::StatusOr<DecodedColor> ColorFromProto(const v1::ColorImage& proto,
                                            const std::string& field);

// A depth image (raw or 16-bit PNG) -> CV_32FC1 metres. Point sets are rejected
// here (kInvalidArgument).
absl::StatusOr<cv::Mat> DepthFromProto(const v1::RangeData& proto,
                                       const std::string& field);

// --- Results
// --------------------------------------------------------------------------------------------------

// COCO uncompressed RLE of a structure's box-cropped mask placed in a width x
// height image (column-major, runs alternate starting with zeros). An empty
// mask gives one run of width * height zeros.
v1::RunLengthMask MaskToRle(const cv::Mat& box_mask, const PixelBox& box,
                            int width, int height);
// The full-image CV_8UC1 mask (255 inside) of an RLE. kInvalidArgument when the
// size is 0, over io::kMaxDecodedPixels or (with image_width > 0) not the
// image's, or when the counts do not sum to height * width; all checked before
// the mask is allocated.
absl::StatusOr<cv::Mat> RleToMask(const v1::RunLengthMask& rle,
                                  const std::string& field, int image_width = 0,
                                  int image_height = 0);
// The box of a full-image mask's non-zero pixels and the mask cropped to it
// (empty box for an empty mask).
void CropMask(const cv::Mat& full_mask, PixelBox* box, cv::Mat* box_mask);

// A structure (or plane) and the pipeline that produced it. The mask is sent
// as an RLE in a width x height image when include_mask and the structure has
// one; decoding crops it back to the structure's box.
void StructureToProto(const Structure& structure, v1::Pipeline pipeline,
                      bool include_mask, int width, int height,
                      v1::Structure* proto);
absl::StatusOr<Structure> StructureFromProto(const v1::Structure& proto,
                                             const std::string& field);
// Structure roles; kInvalidArgument naming `field` for a value this build does
// not know.
v1::StructureRole StructureRoleToProto(StructureRole role);
absl::StatusOr<StructureRole> StructureRoleFromProto(v1::StructureRole role,
                                                     const std::string& field);
void PlaneToProto(const Plane& plane, v1::Pipeline pipeline, v1::Plane* proto);
absl::StatusOr<Plane> PlaneFromProto(const v1::Plane& proto,
                                     const std::string& field);
void DetectionToProto(const Detection& detection, v1::Detection* proto);
Detection DetectionFromProto(const v1::Detection& proto);

// The scene label image (CV_32SC1, rank or -1) as a 16-bit PNG of 1 + rank (0 =
// none), and back.
absl::StatusOr<std::string> LabelImageToPng(const LabelImage& labels);
absl::StatusOr<LabelImage> LabelImageFromPng(const std::string& png);

}  // namespace discern::wire

#endif  // DISCERN_PROTO_WIRE_CONVERSIONS_H_
