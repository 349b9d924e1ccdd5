// File: core/recognition/sift_features.h
//
// SIFT keypoints and descriptors (Lowe 2004, OpenCV's implementation in
// features2d), shared by model building and recognition so that both sides use
// the same detector settings.
//
//   DISCERN_ASSIGN_OR_RETURN(SiftFeatures f, ExtractSift(gray, mask, {}));
//   // f.keypoints[i] is described by row i of f.descriptors (CV_32F, 128
//   columns).

#ifndef DISCERN_CORE_RECOGNITION_SIFT_FEATURES_H_
#define DISCERN_CORE_RECOGNITION_SIFT_FEATURES_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "opencv2/core.hpp"

namespace discern::recognition {

struct SiftOptions {
  int max_features =
      0;  // keep the strongest N by response; 0 = all. Range: [0, 100000].
  int octave_layers = 3;  // scales per octave (Lowe's s). Range: [1, 8].
  double contrast_threshold =
      0.04;  // DoG contrast threshold (OpenCV units). Range: (0, 1].
  double edge_threshold =
      10.0;            // principal-curvature ratio r. Range: [1, 100].
  double sigma = 1.6;  // base blur, pixels. Range: [0.5, 5].
  // Lowe's doubling of the image before the first octave (OpenCV always does
  // it). false runs the detector on the image halved and maps the keypoints
  // back: the same pyramid from octave 0 up, about 4x less work, but the
  // finest-scale keypoints (octave -1) are lost.
  bool double_image = true;
  // The pixels of SIFT's first octave at most (the image after Lowe's
  // doubling, or as given when double_image is false). A larger image is
  // scaled down to this budget before the detector runs and its keypoints are
  // mapped back, so that one call costs at most about 0.3 s (OpenCV's SIFT
  // cannot be interrupted, and its cost grows with the pixels: 2.7 s for a
  // doubled 2560x1920 image). The default keeps a doubled 640x480 frame (1.2
  // MP) as it is. Range: [65536, 8388608].
  int max_pixels = 1 << 21;
};

// The factor SIFT's first octave has relative to an image of `size`: 2 when
// doubled, 1 when not, less when that would exceed max_pixels.
double SiftBaseScale(const cv::Size& size, const SiftOptions& options);

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const SiftOptions& options);

struct SiftFeatures {
  // x, y in pixels of the input image; size = diameter in pixels; angle in
  // degrees [0, 360); response; octave as OpenCV packs it (octave | layer << 8
  // | scale bits).
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // CV_32F, keypoints.size() x 128 (empty when there are
                        // no keypoints)
};

// Detects and describes SIFT features in a CV_8UC1 image. `mask` is empty or
// CV_8UC1 of the image's size (non-zero = keypoints allowed). kInvalidArgument
// for an empty image, a wrong type or a mask of another size; kInternal when
// OpenCV fails.
absl::StatusOr<SiftFeatures> ExtractSift(const cv::Mat& gray,
                                         const cv::Mat& mask,
                                         const SiftOptions& options = {});

// Keeps the `max_features` strongest keypoints by response (all when
// max_features <= 0 or there are no more), in their original order, with their
// descriptor rows.
void KeepStrongest(SiftFeatures& features, int max_features);

// The image as CV_8UC1: CV_8UC1 as is, CV_8UC3 taken as RGB, CV_8UC4 as RGBA.
// kInvalidArgument otherwise.
absl::StatusOr<cv::Mat> ToGray(const cv::Mat& image);

}  // namespace discern::recognition

#endif  // DISCERN_CORE_RECOGNITION_SIFT_FEATURES_H_
