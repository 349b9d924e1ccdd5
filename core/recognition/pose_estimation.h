// File: core/recognition/pose_estimation.h
//
// 6-DoF poses of recognised objects from 2D-3D correspondences: PnP inside
// RANSAC (cv::solvePnPRansac), refined by Levenberg-Marquardt on the inliers
// (cv::solvePnPRefineLM). The 3D side is either the model view's own 3D points
// or, for a planar model without depth, the model's training-image
// coordinates made metric by a similarity (Umeyama, with scale) to the frame's
// back-projected range points at the inliers (docs/recognition.md, "Pose").
//
//   DISCERN_ASSIGN_OR_RETURN(std::optional<ObjectPose> pose,
//                            EstimatePosePnP(model_points, frame_px, k, {}));
//   // pose->rotation * p_model + pose->translation_m = p in the camera frame

#ifndef DISCERN_CORE_RECOGNITION_POSE_ESTIMATION_H_
#define DISCERN_CORE_RECOGNITION_POSE_ESTIMATION_H_

#include <optional>
#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/scene.h"

namespace discern::recognition {

struct PoseOptions {
  // PnP RANSAC inlier distance, pixels. Range: (0, 100].
  double ransac_reprojection_px = 3.0;
  int ransac_iterations = 200;  // Range: [10, 100000].
  // Correspondences with 3D points, and PnP inliers, a pose needs.
  // Range: [6, 10000].
  int min_inliers = 8;
  // Where an inlier's frame pixel has no range reading, the nearest reading
  // within this radius is used. Range: [0, 10].
  int depth_search_px = 2;
  // A planar fit whose RMS residual (after dropping outliers) is above this is
  // no plane: the model gets no pose. Metres; range: (0, 1].
  double max_plane_rms_m = 0.01;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const PoseOptions& options);

// The pose mapping `object_points` (model frame, metres) onto their images
// `image_points` (pixels of the camera `intrinsics`, distortion included).
// nullopt when fewer than min_inliers correspondences are finite, RANSAC finds
// no pose with min_inliers inliers, or the pose puts the inliers' centroid
// behind the camera. kInvalidArgument for invalid options or intrinsics, or
// vectors of different sizes. The result's source is kModelPoints.
absl::StatusOr<std::optional<ObjectPose>> EstimatePosePnP(
    const std::vector<Eigen::Vector3f>& object_points,
    const std::vector<Eigen::Vector2f>& image_points,
    const CameraIntrinsics& intrinsics, const PoseOptions& options = {});

// A similarity mapping model-plane coordinates onto camera points:
// camera = scale * rotation * (u, v, 0) + translation.
struct PlaneFit {
  double scale = 0.0;  // metres per model pixel, > 0
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double rms_m = 0.0;     // RMS residual over `kept`, metres
  std::vector<int> kept;  // indices of the points the fit kept
};

// Umeyama's least-squares similarity (with scale) from (u, v, 0) to the
// camera points, refitted twice without the points whose residual is above
// max(3 x the median residual, 5 mm) (range readings off the object at its
// edges). nullopt when fewer than `min_points` points remain, the points are
// degenerate (nearly collinear in the model image). Sizes must agree (an
// error otherwise).
absl::StatusOr<std::optional<PlaneFit>> FitModelPlane(
    const std::vector<Eigen::Vector2f>& model_px,
    const std::vector<Eigen::Vector3f>& camera_points, int min_points);

}  // namespace discern::recognition

#endif  // DISCERN_CORE_RECOGNITION_POSE_ESTIMATION_H_
