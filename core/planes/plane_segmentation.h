// File: core/planes/plane_segmentation.h
//
// The result shared by the two plane-based pipelines (hough_mean_shift.h: the
// second paper's 3D Hough transform + mean shift; tabletop.h: the PCL tabletop
// baseline of Rusu et al.), and the description of their options by name, which
// the service uses for per-request parameter overrides.
//
//   DISCERN_ASSIGN_OR_RETURN(PlaneSegmentation seg, SegmentTabletop(frame));
//   for (const Structure& s : seg.clusters) ...   // ranked, masks in the
//   colour image

#ifndef DISCERN_CORE_PLANES_PLANE_SEGMENTATION_H_
#define DISCERN_CORE_PLANES_PLANE_SEGMENTATION_H_

#include <string>
#include <vector>

#include "core/common/option_info.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::planes {

struct PlaneSegmentation {
  // Detected planes in detection order: coefficients (n towards the camera),
  // inlier count, role (the surface the clusters sit on is kSupport, every
  // other plane kBackground), outline in the colour image.
  std::vector<Plane> planes;
  // The object candidates above the supporting surface, as structures: rank 0
  // is the largest (score = log(pixel count)); mask cropped to the box,
  // centroid and oriented 3D box in the colour camera's frame, features by
  // name, modality kHoughMeanShift or kTabletop.
  std::vector<Structure> clusters;
  // CV_32SC1 of the colour image's size: the index into `clusters` owning each
  // pixel, -1 for none.
  cv::Mat labels;
  // Wall-clock time of each stage, in order.
  std::vector<StageTiming> timings;
};

// The options SetHoughMeanShiftOption / SetTabletopOption accept are listed as
// OptionInfo (core/common/option_info.h).
using ::discern::OptionInfo;  // core/common/option_info.h

}  // namespace discern::planes

#endif  // DISCERN_CORE_PLANES_PLANE_SEGMENTATION_H_
