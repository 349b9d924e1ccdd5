// File: client/result_json.h
//
// The `<frame_id>.json` object of the output contract (docs/client.md):
//   {"frame_id": str, "timestamp": seconds, "timings_ms": {stage: ms},
//    "structures": [{"rank", "score", "bbox": [x_min, y_min, x_max, y_max]
//    (inclusive, colour image),
//                    "mask": COCO RLE {"size": [h, w], "counts": [...]},
//                    "centroid": [x, y, z] (m, colour camera), "features":
//                    {name: value}, "label" (only when an object was recognised
//                    in it)}],
//    "planes": [{"coefficients": [a, b, c, d], "inlier_count", "role",
//    "outline": [[x, y], ...]}], "objects": [{"label", "model_id",
//    "confidence", "inlier_count", "quad": [[x, y], ...],
//                 "bbox", "structure_rank" (or null), "centroid" (m, or null
//                 without 3D), "pose" (null without depth, else
//                 {"translation_m": [x, y, z], "rotation_xyzw": [x, y, z, w],
//                 "reprojection_error_px", "inliers", "source":
//                 "model_points"|"frame_plane", "model_scale_m_per_px"})}]}
//
//   DISCERN_ASSIGN_OR_RETURN(nlohmann::json j, FrameResultToJson(result));

#ifndef DISCERN_CLIENT_RESULT_JSON_H_
#define DISCERN_CLIENT_RESULT_JSON_H_

#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "nlohmann/json.hpp"

namespace discern::client {

// The contract's JSON object of `result`, structures in rank order. Errors
// (kInvalidArgument): the colour image size is not positive, a structure's mask
// is not CV_8UC1 of its box's size.
absl::StatusOr<nlohmann::json> FrameResultToJson(const FrameResult& result);

// The role names used in "planes": "unknown", "support", "background".
const char* PlaneRoleName(PlaneRole role);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_RESULT_JSON_H_
