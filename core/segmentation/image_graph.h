// File: core/segmentation/image_graph.h
//
// The colour image as FH's graph: one vertex per pixel (index y * width + x),
// 8-neighbour edges weighted by the Euclidean RGB distance of the (optionally
// Gaussian-smoothed) pixels, as in Felzenszwalb-Huttenlocher's reference code
// and OpenCV's ximgproc GraphSegmentation. The edges come back sorted (see
// graph_segmentation.h), so every threshold reuses them.
//
//   DISCERN_ASSIGN_OR_RETURN(SortedGraph graph,
//   BuildImageGraph(ColorAsRgb(frame), {}));

#ifndef DISCERN_CORE_SEGMENTATION_IMAGE_GRAPH_H_
#define DISCERN_CORE_SEGMENTATION_IMAGE_GRAPH_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/segmentation/graph_segmentation.h"
#include "opencv2/core.hpp"

namespace discern::segmentation {

struct ImageGraphOptions {
  // Gaussian pre-smoothing sigma in pixels (FH use 0.5); 0 = none. Range [0,
  // 10].
  double smoothing_sigma_px = 0.5;
  // Quantisation step of the RGB distance (0..441.7) for the counting sort; (0,
  // 16].
  float weight_quantum = 0.125f;
  // Threads for the edge weights and the sort (0 = all hardware threads); the
  // graph is identical for any count. 1 by default: DiscoverStructures builds
  // the image graph beside PrepareFrame.
  int num_threads = 1;
};

absl::Status Validate(const ImageGraphOptions& options);

// The sorted 8-neighbour graph of a CV_8UC3 (any channel order: the distance is
// symmetric) or CV_8UC1 image. kInvalidArgument for an empty image, another
// type, or invalid options.
absl::StatusOr<SortedGraph> BuildImageGraph(
    const cv::Mat& image, const ImageGraphOptions& options = {});

}  // namespace discern::segmentation

#endif  // DISCERN_CORE_SEGMENTATION_IMAGE_GRAPH_H_
