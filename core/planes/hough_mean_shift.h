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
// has too few inliers or when most of its inliers sit on an earlier plane
// (inside its footprint, at object height): it is then an object's face, not a
// background plane. (2) The supporting surface is the roughly horizontal plane
// (normal within support_max_tilt_deg of the camera's up, -y) with the most
// remaining points above it inside its footprint; the others are background.
// (3) The points above the support (object_min_height_m .. object_max_height_m,
// inside its footprint) are clustered by mean shift; clusters below
// min_cluster_pixels are dropped.
//
//   DISCERN_ASSIGN_OR_RETURN(PlaneSegmentation seg,
//   SegmentHoughMeanShift(frame, {})); HoughMeanShiftOptions o;
//   DISCERN_RETURN_IF_ERROR(SetHoughMeanShiftOption(o,
//   "mean_shift.spatial_bandwidth_m", 0.04));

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
  double theta_step_deg =
      3.0;  // accumulator bin in theta (over [0, 180]). Range: [0.25, 30].
  double phi_step_deg =
      3.0;  // accumulator bin in phi (over [-90, 90]). Range: [0.25, 30].
  double rho_step_m = 0.02;  // accumulator bin in rho. Range: [0.001, 1].
  int max_planes =
      3;  // planes removed at most (the paper: two). Range: [0, 10].
  double distance_threshold_m = 0.015;  // points closer than this to a plane
                                        // are its inliers. Range: [0.001, 0.5].
  int vote_points =
      1000;  // size of the random subsample that votes. Range: [50, 1000000].
  int refine_iterations =
      3;  // least-squares refits on the inliers. Range: [0, 20].
  int min_plane_points =
      2000;  // a plane needs at least this many inliers. Range: [3, 1e8].
  double min_plane_fraction =
      0.05;  // ... and this fraction of all range points. Range: [0, 1].
  uint64_t seed = 1;  // seeds the vote subsample. Range: [0, 2^53].
};

struct MeanShiftOptions {
  double spatial_bandwidth_m =
      0.03;  // Gaussian kernel width in position. Range: [0.001, 1].
  double color_bandwidth = 20.0;  // Gaussian kernel width in CIE L*a*b* (8-bit
                                  // scale). Range: [0.5, 1000].
  int sample_points = 1500;  // mean shift runs on a seeded random sample of
                             // this size. Range: [10, 1e6].
  int max_iterations = 20;   // per sample. Range: [1, 1000].
  double merge_bandwidths =
      0.5;  // modes closer than this (in bandwidths) merge. Range: [0.01, 5].
  double cutoff_bandwidths =
      2.5;  // kernel support (in bandwidths). Range: [1, 10].
  double assign_bandwidths = 1.5;  // a point joins the cluster of its nearest
                                   // sample within this. Range: [0.1, 10].
};

struct HoughMeanShiftOptions {
  HoughPlaneOptions hough;
  MeanShiftOptions mean_shift;
  bool upsample_to_color = true;  // up-sample low-resolution organized range
                                  // data into the colour camera
  double upsample_max_relative_jump =
      0.05;  // depth-edge test of the up-sampling. Range: (0, 1].
  double support_max_tilt_deg = 75.0;  // support normal within this of the
                                       // camera's up (-y). Range: [0, 180].
  double object_min_height_m =
      0.01;  // clusters sit this far above the support at least. Range: [0, 5].
  double object_max_height_m =
      0.5;  // ... and at most. Range: (object_min_height_m, 10].
  int min_cluster_pixels = 300;  // smaller clusters (colour-image pixels) are
                                 // dropped. Range: [1, 1e8].
};

// OK, or kInvalidArgument naming the first field out of range
// ("hough.rho_step_m: ...").
absl::Status Validate(const HoughMeanShiftOptions& options);

// Planes (roles set), clusters ranked by size, a label image of the colour
// image's size and stage timings. Errors: kInvalidArgument for invalid options
// or an invalid frame or a frame without range data.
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
