// File: core/recognition/object_model.h
//
// Object models for keypoint recognition: one or more training views of an
// object, each with its SIFT keypoints and descriptors, the training image
// size, the object's outline in that image and, where a depth image came with
// it, the keypoints' 3D points. Built from training images (with an optional
// mask or box) or from a structure segmented in a frame.
//
//   TrainingImage view{.image = box_png};
//   DISCERN_ASSIGN_OR_RETURN(ObjectModel model, BuildModel("box", {view}, {}));
//   // model.views[0].keypoints.size() == model.views[0].descriptors.rows

#ifndef DISCERN_CORE_RECOGNITION_OBJECT_MODEL_H_
#define DISCERN_CORE_RECOGNITION_OBJECT_MODEL_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/label_image.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "core/recognition/sift_features.h"
#include "opencv2/core.hpp"

namespace discern::recognition {

struct TrainingView {
  std::vector<cv::KeyPoint> keypoints;  // see SiftFeatures: x, y, size in
                                        // pixels, angle in degrees, ...
  cv::Mat descriptors;                  // CV_32F, keypoints.size() x 128
  cv::Size image_size;  // the training image's width x height, pixels
  // The object's outline in the training image (pixels, a closed polygon of >=
  // 3 vertices): the mask's outer contour, the box's corners or the image's
  // corners.
  std::vector<Eigen::Vector2f> outline;
  // Empty, or one 3D point per keypoint in metres in the training camera's
  // frame (NaN where depth was missing).
  std::vector<Eigen::Vector3f> points_3d;
};

struct ObjectModel {
  int64_t id = 0;  // assigned by the model store; 0 = not stored yet
  std::string label;
  std::vector<TrainingView> views;

  int KeypointCount() const;
};

struct TrainingImage {
  cv::Mat image;  // CV_8UC1 grey, CV_8UC3 RGB or CV_8UC4 RGBA
  cv::Mat mask;   // empty, or CV_8UC1 of the image's size, non-zero = object
  std::optional<PixelBox>
      box;  // the object's box (inclusive pixels); ignored when a mask is given
  cv::Mat depth_m;  // empty, or CV_32FC1 of the image's size, metres, 0/NaN =
                    // no reading
  CameraIntrinsics intrinsics;  // of `image`; required with depth_m
};

struct ModelOptions {
  SiftOptions sift;
  int min_keypoints_per_view =
      8;  // a view with fewer keypoints is an error. Range: [1, 10000].
  int max_keypoints_per_view =
      3000;  // strongest by response; 0 = all. Range: [0, 100000].
  double outline_epsilon_px =
      2.0;  // polygon simplification of the mask's contour. Range: [0, 50].
};

absl::Status Validate(const ModelOptions& options);

// OK, or kInvalidArgument naming the view and field: descriptors not CV_32F N x
// 128 with N == keypoints, outline of < 3 vertices, empty image size, points_3d
// of another count. Also rejects an empty label or one longer than 256 bytes
// and a model without views.
absl::Status Validate(const ObjectModel& model);

// A model with one view per training image (id 0). kInvalidArgument naming the
// image index and field: empty label, no images, an image of unsupported type,
// a mask or depth of another size, a box outside the image, depth without valid
// intrinsics of the image's size, an empty mask, or fewer than
// min_keypoints_per_view keypoints in a view.
absl::StatusOr<ObjectModel> BuildModel(const std::string& label,
                                       const std::vector<TrainingImage>& images,
                                       const ModelOptions& options = {});

// A one-view model from a structure segmented in `frame`: the colour image
// cropped to the structure's box, its mask, and the frame's range data brought
// to colour resolution (where the frame has organized range data).
// kInvalidArgument for an invalid frame, a structure whose box leaves the image
// or whose mask disagrees with its box, and as BuildModel.
absl::StatusOr<ObjectModel> BuildModelFromStructure(
    const std::string& label, const RgbdFrame& frame,
    const Structure& structure, const ModelOptions& options = {});

}  // namespace discern::recognition

#endif  // DISCERN_CORE_RECOGNITION_OBJECT_MODEL_H_
