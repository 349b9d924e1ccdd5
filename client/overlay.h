// File: client/overlay.h
//
// The overlay image written by `--overlays`: the colour image, dimmed, with the
// ranked structures filled in colour (the best brightest: value falls linearly
// with rank), their outlines and rank numbers, the planes' outlines, and
// recognised objects' quads with their labels and their poses' axes.
//
//   DISCERN_ASSIGN_OR_RETURN(cv::Mat overlay, DrawOverlay(rgb, result));   //
//   CV_8UC3 RGB

#ifndef DISCERN_CLIENT_OVERLAY_H_
#define DISCERN_CLIENT_OVERLAY_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "core/common/rgbd_frame.h"
#include "opencv2/core.hpp"

namespace discern::client {

struct OverlayOptions {
  int max_structures = 20;   // the best this many structures are drawn; >= 0
  double fill_alpha = 0.55;  // opacity of a structure's fill; [0, 1]
  double dim = 0.6;  // the background image is multiplied by this; [0, 1]
  bool draw_ranks =
      true;  // write each drawn structure's rank at its box's top-left corner
  // Each posed detection's axes (x red, y green, z blue) are drawn this long,
  // metres, projected with FrameResult::color_intrinsics (none without them).
  // Range: (0, 10].
  double pose_axis_length_m = 0.1;
};

absl::Status Validate(const OverlayOptions& options);

// The colour of rank `rank` among `count` drawn structures (RGB): hues spaced
// by the golden angle, HSV value 255 for rank 0 falling linearly to 110 for the
// last.
cv::Vec3b RankColor(int rank, int count);

// What an overlay is drawn on: the frame's colour image (RGB), or for a
// range-only frame its depth image in grey (near bright, no reading black),
// else the black grid.
cv::Mat OverlayBackground(const RgbdFrame& frame);

// The overlay of `result` on `rgb`: objects (and structures of unknown role)
// filled, support and background structures outlined only. `rgb` is CV_8UC3
// RGB or CV_8UC1 grey, of the result's image size. Errors (kInvalidArgument):
// options invalid, `rgb` of another type or size, a structure mask not of its
// box's size.
absl::StatusOr<cv::Mat> DrawOverlay(const cv::Mat& rgb,
                                    const FrameResult& result,
                                    const OverlayOptions& options = {});

}  // namespace discern::client

#endif  // DISCERN_CLIENT_OVERLAY_H_
