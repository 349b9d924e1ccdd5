// File: server/proto_conversions.h
//
// Every conversion between the discern.v1 wire messages and the core types,
// both ways. Decoding validates everything a client can get wrong (sizes
// against data lengths, strides, NaN/Inf, focal lengths, singular or non-rigid
// transforms, unknown enums) and answers kInvalidArgument naming the field
// ("frame.color.raw.data", "frame.range_to_color.matrix", ...) and the reason.
// Encoded images go through core/io (DecodeColorImage, DecodeDepthImage,
// EncodePng), so this file never touches a codec itself.
//
//   DISCERN_ASSIGN_OR_RETURN(RgbdFrame frame, FrameFromProto(request.frame()));
//   DISCERN_ASSIGN_OR_RETURN(pipeline::PipelineOptions options,
//   OptionsFromProto(request.options()));
//   DISCERN_RETURN_IF_ERROR(SceneResultToProto(scene,
//   response.mutable_result()));

#ifndef DISCERN_SERVER_PROTO_CONVERSIONS_H_
#define DISCERN_SERVER_PROTO_CONVERSIONS_H_

#include <string>
#include <vector>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/label_image.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "core/pipeline/pipeline.h"
#include "core/recognition/object_model.h"
#include "core/store/model_store.h"
#include "discern/v1/discern_service.pb.h"
#include "discern/v1/frame.pb.h"
#include "discern/v1/scene.pb.h"
#include "opencv2/core.hpp"

namespace discern::server {

// --- Frames
// ---------------------------------------------------------------------------------------------------

// The core frame of a wire frame (colour, range, intrinsics, transform, id,
// timestamp), validated with Validate(RgbdFrame) as well. `field` prefixes
// every error message.
absl::StatusOr<RgbdFrame> FrameFromProto(const v1::Frame& proto,
                                         const std::string& field = "frame");

// The wire form of a core frame: raw colour in its own format, raw FLOAT32
// depth (units_per_metre 1) or a packed point set, intrinsics, the transform as
// a 4x4 matrix. kInvalidArgument for a frame Validate rejects.
absl::Status FrameToProto(const RgbdFrame& frame, v1::Frame* proto);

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

// --- Options
// --------------------------------------------------------------------------------------------------

// Empty pipelines -> structure discovery; unset wrappers -> the documented
// defaults. Parameters are checked by pipeline::Validate (unknown names and
// out-of-range values are kInvalidArgument naming the key).
absl::StatusOr<pipeline::PipelineOptions> OptionsFromProto(
    const v1::AnalyzeOptions& proto);
void OptionsToProto(const pipeline::PipelineOptions& options,
                    v1::AnalyzeOptions* proto);

v1::Pipeline PipelineToProto(pipeline::PipelineKind kind);
absl::StatusOr<pipeline::PipelineKind> PipelineFromProto(
    v1::Pipeline proto, const std::string& field);

// --- Results
// --------------------------------------------------------------------------------------------------

// COCO uncompressed RLE of a structure's box-cropped mask placed in a width x
// height image (column-major, runs alternate starting with zeros). An empty
// mask gives one run of width * height zeros.
v1::RunLengthMask MaskToRle(const cv::Mat& box_mask, const PixelBox& box,
                            int width, int height);
// The full-image CV_8UC1 mask (255 inside) of an RLE. kInvalidArgument when the
// counts do not sum to height * width or the size is 0.
absl::StatusOr<cv::Mat> RleToMask(const v1::RunLengthMask& rle,
                                  const std::string& field);
// The box of a full-image mask's non-zero pixels and the mask cropped to it
// (empty box for an empty mask).
void CropMask(const cv::Mat& full_mask, PixelBox* box, cv::Mat* box_mask);

// The wire result. kInternal when the label image cannot be encoded.
absl::Status SceneResultToProto(const pipeline::SceneResult& scene,
                                v1::AnalyzeResult* proto);
// The core result of a wire result (masks decoded, label image decoded to ranks
// with -1 for none).
absl::StatusOr<pipeline::SceneResult> SceneResultFromProto(
    const v1::AnalyzeResult& proto);

void StructureToProto(const Structure& structure,
                      pipeline::PipelineKind pipeline, bool include_mask,
                      int width, int height, v1::Structure* proto);
absl::StatusOr<Structure> StructureFromProto(const v1::Structure& proto,
                                             const std::string& field);
void PlaneToProto(const Plane& plane, pipeline::PipelineKind pipeline,
                  v1::Plane* proto);
absl::StatusOr<Plane> PlaneFromProto(const v1::Plane& proto,
                                     const std::string& field);
void DetectionToProto(const Detection& detection, v1::Detection* proto);
Detection DetectionFromProto(const v1::Detection& proto);

// The scene label image (CV_32SC1, rank or -1) as a 16-bit PNG of 1 + rank (0 =
// none), and back.
absl::StatusOr<std::string> LabelImageToPng(const LabelImage& labels);
absl::StatusOr<LabelImage> LabelImageFromPng(const std::string& png);

// --- Object models
// --------------------------------------------------------------------------------------------

// A training view: colour (raw or encoded), optional mask (RLE of the image's
// size) or box, optional depth registered to the image with its intrinsics.
// `field` is e.g. "images[2]".
absl::StatusOr<recognition::TrainingImage> TrainingImageFromProto(
    const v1::TrainingImage& proto, const std::string& field);
void ObjectModelToProto(const recognition::ObjectModel& model,
                        int64_t created_unix_ms, bool include_views,
                        v1::ObjectModel* proto);
void ModelSummaryToProto(const store::ModelSummary& summary,
                         v1::ObjectModel* proto);
store::ModelSummary ModelSummaryFromProto(const v1::ObjectModel& proto);

}  // namespace discern::server

#endif  // DISCERN_SERVER_PROTO_CONVERSIONS_H_
