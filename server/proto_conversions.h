// File: server/proto_conversions.h
//
// The server's conversions between the discern.v1 wire messages and the core
// types, both ways: options, pipelines, whole results and object models, on top
// // of the frame and result conversions of proto/wire_conversions.h. Decoding
// answers kInvalidArgument naming the field and the reason.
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
#include "proto/wire_conversions.h"

namespace discern::server {

// The frame and result conversions both ends share (proto/wire_conversions.h),
// under their familiar names here.
using wire::ColorFromProto;
using wire::CropMask;
using wire::DecodedColor;
using wire::DepthFromProto;
using wire::DetectionFromProto;
using wire::DetectionToProto;
using wire::FrameFromProto;
using wire::FrameToProto;
using wire::IntrinsicsFromProto;
using wire::IntrinsicsToProto;
using wire::LabelImageFromPng;
using wire::LabelImageToPng;
using wire::MaskToRle;
using wire::PlaneFromProto;
using wire::PlaneToProto;
using wire::RleToMask;
using wire::StructureFromProto;
using wire::StructureToProto;
using wire::TransformFromProto;
using wire::TransformToProto;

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

// The wire result. kInternal when the label image cannot be encoded.
absl::Status SceneResultToProto(const pipeline::SceneResult& scene,
                                v1::AnalyzeResult* proto);
// The core result of a wire result (masks decoded, label image decoded to ranks
// with -1 for none).
absl::StatusOr<pipeline::SceneResult> SceneResultFromProto(
    const v1::AnalyzeResult& proto);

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
