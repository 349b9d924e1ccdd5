// File: tests/bench/lccp_baseline.h
//
// PCL's Locally Convex Connected Patches (Stein et al., CVPR 2014:
// pcl::SupervoxelClustering, then pcl::LCCPSegmentation) as a baseline for
// structure discovery, in tests only: the frame's range data in the colour
// camera frame (every point, regionlets::PrepareFrame with no subsampling) as
// a PCL cloud, supervoxels and LCCP with the parameters of PCL's own RGB-D
// example (LccpParams), and the segment labels mapped back to colour pixels
// through the Z-buffer owner of each pixel (for an organized cloud registered
// to the colour image, point index = pixel).
//
//   DISCERN_ASSIGN_OR_RETURN(bench::LccpInput in, bench::PrepareLccpInput(f));
//   DISCERN_ASSIGN_OR_RETURN(std::vector<uint32_t> l, bench::RunLccp(in));
//   cv::Mat segments = bench::LccpPixelLabels(in, l);

#ifndef DISCERN_TESTS_BENCH_LCCP_BASELINE_H_
#define DISCERN_TESTS_BENCH_LCCP_BASELINE_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/regionlets/regionlet.h"
#include "opencv2/core.hpp"

namespace discern::bench {

// The parameters of PCL's example for RGB-D frames
// (examples/segmentation/example_lccp_segmentation.cpp and the LCCP
// tutorial): supervoxels of voxel resolution 7.5 mm and seed resolution 3 cm,
// colour importance 0, spatial 1, normal 4, no single-camera transform, no
// supervoxel refinement; LCCP with concavity tolerance 10 degrees, the
// smoothness check on with threshold 0.1, no sanity criterion, k factor 0 (no
// extended convexity) and minimum segment size 0.
struct LccpParams {
  float voxel_resolution_m = 0.0075f;
  float seed_resolution_m = 0.03f;
  float color_importance = 0.0f;
  float spatial_importance = 1.0f;
  float normal_importance = 4.0f;
  bool single_camera_transform = false;
  bool supervoxel_refinement = false;
  float concavity_tolerance_deg = 10.0f;
  float smoothness_threshold = 0.1f;
  bool sanity_criterion = false;
  uint32_t k_factor = 0;
  uint32_t min_segment_size = 0;
};

struct PclCloud;  // pcl::PointCloud<pcl::PointXYZRGBA>, kept out of this header

// What LCCP reads, prepared once per frame outside any timing.
struct LccpInput {
  regionlets::FrameData data;  // cloud in the colour frame, owner per pixel
  std::shared_ptr<PclCloud> cloud;  // data.cloud as PCL points (NaN kept)
};

// kInvalidArgument for an invalid or colour-only frame (no range data).
absl::StatusOr<LccpInput> PrepareLccpInput(const RgbdFrame& frame);

// Supervoxels and LCCP on `in.cloud`: one label per cloud point (0 = no
// supervoxel: invalid point or none grown there, >= 1 = an LCCP segment).
absl::StatusOr<std::vector<uint32_t>> RunLccp(const LccpInput& in,
                                              const LccpParams& params = {});

// CV_32SC1 of the colour image's size: each pixel the LCCP label of the point
// painted there minus 1 (segment values >= 0), -1 where no point or label 0;
// the scene segmentation form eval::EvaluateFrame takes.
cv::Mat LccpPixelLabels(const LccpInput& in,
                        const std::vector<uint32_t>& labels);

// The rule of this baseline (not PCL's) for which LCCP segments are objects,
// for the UOIS metrics: a segment of 500 to 60000 pixels whose pixel bounding
// box spans at most half the image width and at most half its height (the
// table, walls and floor are larger). Returns CV_32SC1, 0 = no object, each
// object its segment value + 1.
cv::Mat LccpObjectLabels(const cv::Mat& pixel_labels);

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_LCCP_BASELINE_H_
