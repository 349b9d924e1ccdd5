// File: core/common/scene.h
//
// The results every pipeline produces, in core types (the server converts them
// to discern.v1 messages): ranked structures (segments that correspond to
// physical things), planes, recognised objects, the scene segmentation and
// per-stage timings. All pixel coordinates are in the colour image; all 3D
// quantities are in metres in the colour camera's frame.

#ifndef DISCERN_CORE_COMMON_SCENE_H_
#define DISCERN_CORE_COMMON_SCENE_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "core/common/label_image.h"
#include "opencv2/core.hpp"

namespace discern {

// An oriented 3D box: centre, orientation (columns = box axes, longest first)
// and full side lengths.
struct OrientedBox {
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  Eigen::Matrix3f axes = Eigen::Matrix3f::Identity();
  Eigen::Vector3f extent = Eigen::Vector3f::Zero();  // metres, >= 0
};

// Where a structure came from: which pipeline, and for structure discovery
// which segmentation. kObject: an object instance of the object segmentation
// (core/objects), the union of the parts of one or more structures.
enum class Modality {
  kImage,
  kRange,
  kMerged,
  kTabletop,
  kHoughMeanShift,
  kObject
};

// What a structure is in the scene (core/objects decides it from the frame's
// geometry): an object (standing on the support, object-sized), the support
// surface (table, shelf), background (walls, floor, far or large surfaces,
// regions below or beside the support), or unknown.
enum class StructureRole { kUnknown, kObject, kSupport, kBackground };

// "object", "support", "background", "unknown".
inline const char* StructureRoleName(StructureRole role) {
  switch (role) {
    case StructureRole::kObject:
      return "object";
    case StructureRole::kSupport:
      return "support";
    case StructureRole::kBackground:
      return "background";
    case StructureRole::kUnknown:
      break;
  }
  return "unknown";
}

struct Structure {
  int rank = 0;        // 0 is best
  double score = 0.0;  // log structure-ness (structure discovery) or a
                       // pipeline-specific score; higher is better
  Modality modality = Modality::kImage;
  double threshold_k = 0.0;  // the graph-segmentation threshold k it came from
                             // (structure discovery)
  // Every feature value that went into the score, by name ("appearance",
  // "self_continuity", ...), so that users can see why a structure ranked where
  // it did.
  std::vector<std::pair<std::string, double>> features;
  PixelBox box;  // inclusive, colour image
  // CV_8UC1 of the box's size (box.width() x box.height()), 255 inside; pixel
  // (x, y) of the image is mask(y - box.y_min, x - box.x_min).
  cv::Mat mask;
  int pixel_count = 0;
  int point_count = 0;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // mean of its 3D points
  OrientedBox box3d;
  // Set when an object was recognised in it (index into
  // SceneResult::detections), else -1.
  int detection = -1;
  StructureRole role = StructureRole::kUnknown;
};

enum class PlaneRole { kUnknown, kSupport, kBackground };

struct Plane {
  // n . x + d = 0 with |n| = 1, n oriented towards the camera (d > 0 for planes
  // in front of it).
  Eigen::Vector4f coefficients = Eigen::Vector4f::Zero();
  int inlier_count = 0;
  PlaneRole role = PlaneRole::kUnknown;
  // The convex hull of the inliers' projections into the colour image (pixels),
  // for drawing.
  std::vector<Eigen::Vector2f> outline;
};

// Where a detection's pose came from.
enum class PoseSource {
  // The model view's own 3D points (TrainingView::points_3d): the model frame
  // has the training camera's axes, its origin at the centroid of the view's
  // valid 3D points.
  kModelPoints,
  // A planar model without depth, made metric from the frame's range data at
  // the inliers: the model frame's origin is the centre of the model outline's
  // box, x along the training image's columns, y along its rows, z = x cross y
  // (the plane normal pointing away from the side the image shows).
  kFramePlane,
};

// A detected model's 6-DoF pose in the colour camera frame: p_camera =
// rotation * p_model + translation_m (model frames: PoseSource).
struct ObjectPose {
  Eigen::Quaternionf rotation = Eigen::Quaternionf::Identity();  // unit
  Eigen::Vector3f translation_m = Eigen::Vector3f::Zero();
  double reprojection_error_px = 0.0;  // RMS over the PnP inliers, pixels
  int inlier_count = 0;                // PnP RANSAC inliers
  PoseSource source = PoseSource::kModelPoints;
  // kFramePlane: metres per training image pixel (the model's scale); 0 for
  // kModelPoints.
  double model_scale_m_per_px = 0.0;
};

struct Detection {
  std::string label;
  int64_t model_id = 0;
  double confidence = 0.0;  // [0, 1]
  int inlier_count = 0;
  // The model outline (its training image's corners, or its mask's outline)
  // mapped into the frame.
  std::vector<Eigen::Vector2f> quad;
  PixelBox box;
  bool has_3d = false;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Eigen::Vector3f extent = Eigen::Vector3f::Zero();
  int structure =
      -1;  // index into SceneResult::structures it falls in, -1 for none
  // Set when the model view or the frame had depth at enough inliers
  // (docs/recognition.md, "Pose").
  std::optional<ObjectPose> pose;
};

struct StageTiming {
  std::string stage;  // "image_segmentation", "regionlets", ...
  double ms = 0.0;
};

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_SCENE_H_
