// File: core/planes/internal/frame_points.h
//
// Helpers shared by the plane pipelines: the frame's range points in the colour
// camera with the colour pixel each one lands on, painting per-point labels
// into the colour image, plane fits and footprints, and building ranked
// Structures from labelled points.

#ifndef DISCERN_CORE_PLANES_INTERNAL_FRAME_POINTS_H_
#define DISCERN_CORE_PLANES_INTERNAL_FRAME_POINTS_H_

#include <string>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::planes_internal {

struct ColorPoints {
  std::vector<Eigen::Vector3f>
      points;  // valid range points in the colour camera's frame, metres
  std::vector<Eigen::Vector2f>
      uv;  // their projections into the colour image (may lie outside)
  std::vector<int> pixel;  // linear colour pixel index y * width + x, -1 when
                           // outside the image
  std::vector<float>
      radius_px;  // painting radius per point (empty when one_per_pixel)
  bool one_per_pixel =
      false;  // each point owns exactly its own pixel (colour-resolution grid)
  cv::Size image_size;
};

// The frame's valid range points in the colour camera. With `upsample` and
// organized range data that is not already a colour-resolution grid, the range
// data is first up-sampled into the colour camera by linear interpolation
// (geometry::UpsampleRangeToColor), so that there is one point per covered
// colour pixel. Errors: the frame's own validation errors (kInvalidArgument);
// kFailedPrecondition for a frame without range data.
absl::StatusOr<ColorPoints> ColorAlignedPoints(const RgbdFrame& frame,
                                               bool upsample,
                                               float max_relative_jump);

// CV_32SC1 of the colour image's size: the label of the point owning each pixel
// (-1 none). Points with a negative label are not painted; with several points
// per pixel the nearest wins (Z-buffer with radii).
cv::Mat PaintLabels(const ColorPoints& cp,
                    const std::vector<int>& point_labels);

// Least-squares plane through the points with the given indices: n . x + d = 0,
// |n| = 1, n towards the camera (d >= 0). Returns false with fewer than 3
// points or a degenerate set.
bool FitPlane(const std::vector<Eigen::Vector3f>& points,
              const std::vector<int>& indices, Eigen::Vector4f& plane);

// A plane with the 2D convex hull of its inliers in plane coordinates: Height()
// is the signed distance along the normal (positive towards the camera),
// Contains() whether a point projects inside the hull.
class PlaneFootprint {
 public:
  PlaneFootprint(const Eigen::Vector4f& plane,
                 const std::vector<Eigen::Vector3f>& points,
                 const std::vector<int>& inliers);
  float Height(const Eigen::Vector3f& p) const {
    return plane_.head<3>().dot(p) + plane_[3];
  }
  bool Contains(const Eigen::Vector3f& p) const;

 private:
  Eigen::Vector4f plane_;
  Eigen::Vector3f origin_, u_, v_;
  std::vector<cv::Point2f> hull_;
};

// The convex hull (colour pixels) of the projections of the given points, for
// Plane::outline.
std::vector<Eigen::Vector2f> PixelOutline(const ColorPoints& cp,
                                          const std::vector<int>& indices);

// An oriented box around the points (principal axes, longest first,
// right-handed).
OrientedBox OrientedBoxOf(const std::vector<Eigen::Vector3f>& points,
                          const std::vector<int>& indices);

// Clusters as ranked Structures. `point_labels` holds a cluster id in [0,
// count) or -1 per point of `cp`. Clusters whose painted pixel count is below
// `min_pixels` are dropped; the rest are ranked by pixel count (largest first,
// score = log(pixels)), `labels` gets the final rank per pixel. `features`
// gives extra named features per cluster id (may be empty).
std::vector<Structure> RankedStructures(
    const ColorPoints& cp, const std::vector<int>& point_labels, int count,
    int min_pixels, Modality modality,
    const std::vector<std::vector<std::pair<std::string, double>>>& features,
    cv::Mat& labels);

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_FRAME_POINTS_H_
