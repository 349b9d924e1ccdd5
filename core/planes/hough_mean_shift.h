// File: core/planes/hough_mean_shift.h
//
// The second paper's segmentation (Section 3): major planes by a 3D Hough
// transform, removed one after the other, then mean-shift clustering of the
// remaining points in a joint position + colour space. The range data is moved
// into the colour camera (and, when it is a low-resolution organized grid such
// as a 176x144 time-of-flight image, up-sampled by linear interpolation as in
// the paper's Section 2), so that masks and labels are in the colour image for
// any sensor set-up.
//
// Steps: (1) the Hough votes come from a seeded random subsample of the
// remaining points, over a theta x phi x rho accumulator built from
// trigonometric tables; the winning cell is refined by least squares on its
// inliers, which are then removed (distance threshold); repeated up to
// hough.max_planes times. A plane is rejected, and the search stops, when it
// has too few inliers, or when most of its inliers stand on an earlier plane
// (inside its footprint, at object height) over a small area: it is then an
// object's face, not a background plane (a wall behind the table covers far
// more). (2) The supporting surface is the roughly horizontal plane (normal
// within support_max_tilt_deg of the camera's up, -y) with the most remaining
// points above it inside its footprint; the others are background. (3) The
// points above the support (object_min_height_m .. object_max_height_m, inside
// its footprint) are clustered by mean shift; clusters below
// min_cluster_pixels are dropped.
//
//   DISCERN_ASSIGN_OR_RETURN(PlaneSegmentation seg,
//   SegmentHoughMeanShift(frame)); HoughMeanShiftOptions o;
//   DISCERN_RETURN_IF_ERROR(
//       SetHoughMeanShiftOption(o, "mean_shift.spatial_bandwidth_m", 0.05));

#ifndef DISCERN_CORE_PLANES_HOUGH_MEAN_SHIFT_H_
#define DISCERN_CORE_PLANES_HOUGH_MEAN_SHIFT_H_

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/planes/plane_segmentation.h"

namespace discern::planes {

struct HoughPlaneOptions {
  // Accumulator bins: theta over [0, 180] and phi over [-90, 90] degrees, each
  // in [0.25, 30]; rho in metres, [0.001, 1].
  double theta_step_deg = 3.0;
  double phi_step_deg = 3.0;
  double rho_step_m = 0.02;
  // Planes removed at most (the paper: two major planes). [0, 10].
  int max_planes = 3;
  // Points closer than this to a plane are its inliers, metres. [0.001, 0.5].
  double distance_threshold_m = 0.015;
  // Size of the seeded random subsample that votes. [50, 1e6], and the votes
  // of a plane, (180 / theta_step_deg) x (180 / phi_step_deg) x vote_points,
  // at most 2.5e8 (about a second of one core).
  int vote_points = 500;
  // Least-squares refits of each plane on its inliers. [0, 20].
  int refine_iterations = 3;
  // A plane needs at least this many inliers [3, 1e8] and this fraction of all
  // range points [0, 1].
  int min_plane_points = 2000;
  double min_plane_fraction = 0.05;
  // Seeds the vote and mean-shift subsamples. [0, 2^53].
  uint64_t seed = 1;
};

struct MeanShiftOptions {
  // Gaussian kernel widths: position in metres [0.001, 1]; colour in CIE
  // L*a*b* on OpenCV's 8-bit scale [0.5, 1000].
  double spatial_bandwidth_m = 0.04;
  double color_bandwidth = 50.0;
  // Mean shift runs on a seeded random sample of this many points; every other
  // point joins the cluster of its nearest sample. [10, 1e6], and
  // sample_points^2 x max_iterations (the kernel visits when every sample is
  // every other's neighbour) at most 2e8.
  int sample_points = 500;
  // Iterations per sample. [1, 1000].
  int max_iterations = 20;
  // In bandwidths: modes closer than merge_bandwidths merge [0.01, 5]; the
  // kernel is cut at cutoff_bandwidths [1, 10]; a point farther than
  // assign_bandwidths from every sample stays unlabelled [0.1, 10].
  double merge_bandwidths = 0.5;
  double cutoff_bandwidths = 2.5;
  double assign_bandwidths = 1.5;
};

struct HoughMeanShiftOptions {
  HoughPlaneOptions hough;
  MeanShiftOptions mean_shift;
  // Up-sample low-resolution organized range data into the colour camera, with
  // this depth-edge test (fraction of depth, (0, 1]).
  bool upsample_to_color = true;
  double upsample_max_relative_jump = 0.05;
  // The support's normal is within this of the camera's up (-y), degrees; when
  // no plane qualifies, every plane does. [0, 180].
  double support_max_tilt_deg = 75.0;
  // Clusters sit between these heights above the support, metres:
  // 0 <= min < max <= 10.
  double object_min_height_m = 0.01;
  double object_max_height_m = 0.5;
  // A plane whose inliers mostly stand on an earlier plane (inside its
  // footprint, at object height) and cover less than this area (square
  // metres, 2 cm cells) is an object's face: not removed, and the search
  // stops. [0, 100].
  double max_object_face_area_m2 = 0.25;
  // Smaller clusters (colour-image pixels) are dropped. [1, 1e8].
  int min_cluster_pixels = 300;
};

// OK, or kInvalidArgument naming the first field out of range
// ("hough.rho_step_m: ...").
absl::Status Validate(const HoughMeanShiftOptions& options);

// Planes (roles set), clusters ranked by size, a label image of the colour
// image's size and stage timings. Errors: kInvalidArgument for invalid options
// or an invalid frame; kFailedPrecondition for a frame without range data.
absl::StatusOr<PlaneSegmentation> SegmentHoughMeanShift(
    const RgbdFrame& frame, const HoughMeanShiftOptions& options = {});

// Sets the option called `name` (as in ListHoughMeanShiftOptions:
// "hough.max_planes", "mean_shift.color_bandwidth", "object_max_height_m", ...;
// booleans take 0 or 1). kInvalidArgument for an unknown name (the message
// lists the known ones) or a value out of the option's range; `options` is then
// unchanged.
absl::Status SetHoughMeanShiftOption(HoughMeanShiftOptions& options,
                                     std::string_view name, double value);
std::vector<OptionInfo> ListHoughMeanShiftOptions();

}  // namespace discern::planes

#endif  // DISCERN_CORE_PLANES_HOUGH_MEAN_SHIFT_H_
