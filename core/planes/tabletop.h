// File: core/planes/tabletop.h
//
// The tabletop baseline of the first paper's Section VI-B (Rusu et al., PCL): a
// RANSAC plane fit, the convex hull of its inliers, the points in the polygonal
// prism above the hull, and Euclidean clustering of those, all with PCL's own
// classes (SACSegmentation, ConvexHull, ExtractPolygonalPrismData,
// EuclideanClusterExtraction). The range points are moved into the colour
// camera first, so masks and labels are in the colour image for any sensor
// set-up.
//
// For speed the four steps run on a voxel-grid downsampling of the points
// (leaf_size_m; 0 keeps every point); each full-resolution point then takes the
// cluster of its voxel. With candidate_planes > 1, RANSAC is repeated on the
// points left after each plane; the support is the roughly horizontal plane
// (normal within support_max_tilt_deg of the camera's up, -y) with at least a
// quarter of the largest such plane's inliers whose prism holds the most
// points, so that a wall or floor that outnumbers the table does not win, nor
// does a box top. RANSAC here is
// PCL's, which is deterministic (PCL seeds its generator with a constant), so
// the same frame and options give the same result.
//
//   DISCERN_ASSIGN_OR_RETURN(PlaneSegmentation seg, SegmentTabletop(frame,
//   {.cluster_tolerance_m = 0.02}));

#ifndef DISCERN_CORE_PLANES_TABLETOP_H_
#define DISCERN_CORE_PLANES_TABLETOP_H_

#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/planes/plane_segmentation.h"

namespace discern::planes {

struct TabletopOptions {
  // Voxel-grid leaf of the working cloud, metres; 0 = every point. [0, 0.1].
  double leaf_size_m = 0.01;
  // RANSAC inlier distance, metres. [0.001, 0.5].
  double ransac_distance_m = 0.01;
  // RANSAC iterations at most. [1, 100000].
  int ransac_max_iterations = 250;
  // RANSAC planes tried as the support. [1, 10].
  int candidate_planes = 3;
  // Least inliers of a plane, working points. [3, 1e8].
  int min_plane_points = 500;
  // The support's normal is within this of the camera's up (-y), degrees; when
  // no plane qualifies, every plane does. [0, 180].
  double support_max_tilt_deg = 75.0;
  // The prism above the hull, metres: [prism_min_height_m, prism_max_height_m]
  // with 0 <= min < max <= 10.
  double prism_min_height_m = 0.01;
  double prism_max_height_m = 0.5;
  // Euclidean clustering distance, metres. [0.001, 1].
  double cluster_tolerance_m = 0.02;
  // Cluster sizes in working points: [1, 1e8] and [min_cluster_points, 1e9].
  int min_cluster_points = 30;
  int max_cluster_points = 10000000;
  // Smaller clusters (colour-image pixels) are dropped. [1, 1e8].
  int min_cluster_pixels = 300;
};

// OK, or kInvalidArgument naming the first field out of range
// ("TabletopOptions.leaf_size_m: ...").
absl::Status Validate(const TabletopOptions& options);

// Planes (the chosen support first, kSupport; other candidate planes
// kBackground), clusters ranked by size, a label image of the colour image's
// size and stage timings. Errors: kInvalidArgument for invalid options or an
// invalid frame; kFailedPrecondition for a frame without range data;
// kInternal when a PCL class throws.
absl::StatusOr<PlaneSegmentation> SegmentTabletop(
    const RgbdFrame& frame, const TabletopOptions& options = {});

// Sets the option called `name` (as in ListTabletopOptions). kInvalidArgument
// for an unknown name or a value out of range; `options` is then unchanged.
absl::Status SetTabletopOption(TabletopOptions& options, std::string_view name,
                               double value);
std::vector<OptionInfo> ListTabletopOptions();

}  // namespace discern::planes

#endif  // DISCERN_CORE_PLANES_TABLETOP_H_
