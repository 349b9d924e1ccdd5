// File: core/regionlets/regionlet.h
//
// Regionlets (the first paper's Section IV, Eq. 1): a multi-modal region R =
// {I, p, P, A(R)} made from one image or range segment, holding its colour
// pixels (as linear indices y * width + x, which are also their positions), its
// 3D points (indices into the frame's colour-frame cloud, FrameData::cloud) and
// its adjacencies: neighbouring regionlets of the same segmentation and its
// children, the sub-regionlets (squares of side H/12 over the regionlet's box,
// 4-connected). No pixel-to-point pairing is stored.
//
//   DISCERN_ASSIGN_OR_RETURN(FrameData data, PrepareFrame(frame, {}));
//   DISCERN_ASSIGN_OR_RETURN(std::vector<Regionlet> rs, BuildRegionlets(data,
//   segmentations, {}));

#ifndef DISCERN_CORE_REGIONLETS_REGIONLET_H_
#define DISCERN_CORE_REGIONLETS_REGIONLET_H_

#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "core/common/label_image.h"
#include "core/common/point_cloud.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::regionlets {

// The per-frame data every regionlet refers to; built once by PrepareFrame
// (frame_data.h).
struct FrameData {
  cv::Size image_size;    // colour image
  cv::Mat rgb;            // CV_8UC3, RGB order, colour image size
  double focal_px = 0.0;  // colour camera's mean focal length (pixels)
  // false for a colour-only frame: `cloud`, `pixels` and `pixel_of_point` are
  // empty, `owner` is all -1 and only image segmentations apply.
  bool has_range = true;
  // false for a range-only frame: `rgb` is a black placeholder and the colour
  // cue (the colour histogram) is absent.
  bool has_color = true;
  PointCloud cloud;  // range points in the colour camera frame (metres), maybe
                     // subsampled
  int range_stride = 1;  // grid subsampling applied to organized range data
  // The frame's own range data in the colour camera frame, every point, when
  // it was subsampled (range_stride > 1; no colours); empty otherwise, when
  // `cloud` is all of it.
  PointCloud frame_cloud;
  std::vector<Eigen::Vector2f> pixels;  // projection of each cloud point into
                                        // the colour image (NaN if none)
  // Linear colour pixel of each point when the point projects inside the image
  // and is visible there (not hidden behind a nearer point), else -1.
  std::vector<int32_t> pixel_of_point;
  cv::Mat
      owner;  // CV_32SC1: the point painted onto each pixel (Z-buffer), -1 none
};

// A cell of a regionlet's sub-regionlet grid. Its pixels are
// Regionlet::pixels[pixel_begin, pixel_end) and its points
// Regionlet::points[point_begin, point_end).
struct SubRegionlet {
  int grid_x = 0;  // cell column and row in the regionlet's grid
  int grid_y = 0;
  PixelBox cell;  // the square (clipped to the image)
  int pixel_begin = 0, pixel_end = 0;
  int point_begin = 0, point_end = 0;
  std::vector<int> neighbors;  // 4-connected kept cells, indices into
                               // Regionlet::subregionlets
  int pixel_count() const { return pixel_end - pixel_begin; }
  int point_count() const { return point_end - point_begin; }
};

struct Regionlet {
  Modality modality =
      Modality::kImage;  // kMerged when duplicates came from both modalities
  double threshold_k =
      0.0;               // the FH threshold of the segmentation it came from
  int segmentation = 0;  // index of that segmentation in BuildRegionlets' input
  int segment = 0;       // its label there
  int merged_count = 1;  // hypotheses it stands for after duplicate merging
  // Linear pixel indices. After BuildSubRegionlets they are grouped by
  // sub-regionlet (cells in order), the pixels of dropped cells last; before,
  // ascending.
  std::vector<int32_t> pixels;
  std::vector<int32_t> points;  // FrameData::cloud indices, grouped like pixels
  PixelBox box;                 // of all its pixels
  std::vector<int> neighbors;   // regionlets of the same segmentation sharing a
                                // border (indices)
  int cell_size_px = 0;         // sub-regionlet side
  std::vector<SubRegionlet> subregionlets;
};

}  // namespace discern::regionlets

#endif  // DISCERN_CORE_REGIONLETS_REGIONLET_H_
