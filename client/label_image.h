// File: client/label_image.h
//
// The `<frame_id>_labels.png` image of the output contract: CV_16UC1 of the
// colour image's size, each pixel 1 + the rank of the structure that owns it in
// the scene segmentation, 0 where none does.
//
//   DISCERN_ASSIGN_OR_RETURN(cv::Mat labels, SceneLabels(result));
//   DISCERN_RETURN_IF_ERROR(io::WritePng(dir + "/" + id + "_labels.png",
//   labels));

#ifndef DISCERN_CLIENT_LABEL_IMAGE_H_
#define DISCERN_CLIENT_LABEL_IMAGE_H_

#include <vector>

#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::client {

// Paints the structures' masks into a width x height CV_16UC1 image, value 1 +
// rank, from the worst rank to the best, so that a pixel covered by several
// structures belongs to the best-ranked one. Errors (kInvalidArgument): a size
// <= 0, a rank outside [0, 65534], a mask that is not CV_8UC1 of its box's
// size.
absl::StatusOr<cv::Mat> PaintLabelImage(
    const std::vector<Structure>& structures, int width, int height);

// The scene segmentation of a result: the server's label image when it sent one
// of the colour image's size, else PaintLabelImage of its structures. Errors:
// those of PaintLabelImage; a server label image that is not CV_16UC1 or of
// another size.
absl::StatusOr<cv::Mat> SceneLabels(const FrameResult& result);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_LABEL_IMAGE_H_
