// File: core/regionlets/build_regionlets.h
//
// From segmentations to regionlets (the first paper's Section IV): an image
// segment takes the 3D points that project (visibly) into it; a range segment
// takes the pixels its points paint in the frame's one Z-buffer. Segments too
// small to be scored are dropped, near-duplicate hypotheses from different
// thresholds and modalities (mask IoU above merge_iou) are merged, and each
// survivor is split into sub-regionlets: squares of side H/12 over its box,
// cells with too few pixels or points dropped, 4-connected.
//
//   std::vector<SegmentationInput> inputs = {{Modality::kImage, &image_seg},
//   {Modality::kRange, &range_seg}};
//   DISCERN_ASSIGN_OR_RETURN(std::vector<Regionlet> rs, BuildRegionlets(data,
//   inputs, {}));

#ifndef DISCERN_CORE_REGIONLETS_BUILD_REGIONLETS_H_
#define DISCERN_CORE_REGIONLETS_BUILD_REGIONLETS_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/regionlets/regionlet.h"
#include "core/segmentation/graph_segmentation.h"

namespace discern::regionlets {

struct SegmentationInput {
  // kImage: segmentation->labels has one label per pixel of a label image of
  // `label_size`; kRange: one per FrameData::cloud point.
  Modality modality = Modality::kImage;
  const segmentation::Segmentation* segmentation =
      nullptr;  // not owned, must outlive the call
  // kImage only: the size (w, h) of the image the labels were computed on, at
  // most the colour size W x H in each direction; empty (the default) = the
  // colour size. Colour pixel (x, y) takes the label of label pixel
  // (min(w - 1, floor((x + 0.5) * w / W)), min(h - 1, floor((y + 0.5) * h /
  // H))), so a half-resolution segmentation is read without copying it to
  // full resolution. Must stay empty for kRange.
  cv::Size label_size;
};

struct RegionletOptions {
  int min_pixels =
      400;  // segments with fewer colour pixels are no hypotheses; >= 1
  int min_points = 20;  // ... or with fewer visible 3D points; >= 0
  // Sub-regionlet side = round(image height / subregionlet_divisor) pixels (12:
  // 40 px at 480 rows). [1, 1000]
  int subregionlet_divisor = 12;
  float min_cell_fill = 0.15f;  // cells covering less than this fraction of
                                // their square are dropped; [0, 1]
  int min_cell_points = 6;      // cells with fewer 3D points are dropped; >= 0
  // Hypotheses whose masks overlap with IoU above this are merged into the
  // first of them (in input order: segmentations in order, segments by label).
  // (0, 1]; 1 merges only identical masks.
  double merge_iou = 0.9;
  int num_threads = 0;  // 0 = all hardware threads; same result for any count
};

absl::Status Validate(const RegionletOptions& options);

// Regionlets of all segmentations, duplicates merged, sub-regionlets built.
// kInvalidArgument for invalid options, a null segmentation, a label_size
// larger than the colour image (or set on a range segmentation), or labels
// whose count does not match (label image pixels or points) or outside
// -1 .. num_segments - 1.
absl::StatusOr<std::vector<Regionlet>> BuildRegionlets(
    const FrameData& data, const std::vector<SegmentationInput>& inputs,
    const RegionletOptions& options = {});

// Mask IoU of two regionlets' pixel sets (any order). `scratch` is a CV_8UC1
// zero image of the colour size, returned zero.
double MaskIoU(const Regionlet& a, const Regionlet& b, cv::Mat& scratch);

}  // namespace discern::regionlets

#endif  // DISCERN_CORE_REGIONLETS_BUILD_REGIONLETS_H_
