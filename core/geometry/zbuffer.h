// File: core/geometry/zbuffer.h
//
// Depth-ordered painting of points into an image (Z-buffering, the first paper's Section IV-B): points are
// painted far to near, each as a filled disc of its own radius around its projection, so that nearer points
// paint over farther ones. The result names, per pixel, the index of the point that owns it; any per-point
// labelling (one per range segmentation, say) then maps to pixels without painting again.
//
//   std::vector<float> radii = EstimatePaintRadii(cloud, pixels, {});
//   cv::Mat owner = PaintPointIndices(pixels, cloud, radii, {640, 480});   // CV_32SC1, -1 = none

#ifndef DISCERN_CORE_GEOMETRY_ZBUFFER_H_
#define DISCERN_CORE_GEOMETRY_ZBUFFER_H_

#include <vector>

#include "Eigen/Core"
#include "core/common/point_cloud.h"
#include "opencv2/core.hpp"

namespace discern::geometry {

// CV_32SC1 of `size`: the index of the nearest (smallest z) point whose disc covers the pixel, -1 where none
// does. Points with a NaN pixel, invalid coordinates or z <= 0 are skipped. `radii_px` holds one radius per
// point (a disc of radius r covers the pixels whose centres are within r of the projection; r < 0.5 paints
// just the nearest pixel), or is empty for single-pixel painting. Ties in z go to the lower index, so the
// result is deterministic.
cv::Mat PaintPointIndices(const std::vector<Eigen::Vector2f>& pixels, const PointCloud& cloud,
                          const std::vector<float>& radii_px, cv::Size size);

struct PaintRadiusOptions {
  // The disc radius is `spacing_factor` times the projected distance to the point's neighbours, so that
  // neighbouring discs overlap and leave no holes. Range: (0, 4].
  float spacing_factor = 0.75f;
  float min_radius_px = 0.5f;   // >= 0
  float max_radius_px = 12.0f;  // >= min_radius_px
  // Neighbours farther than this (relative to the point's depth) are across a depth edge and ignored.
  float max_relative_jump = 0.05f;
};

// A painting radius per point adapted to the local point density: for organized clouds, from the projected
// distances to the 4-neighbours on the grid; for unorganized clouds, from the projected distance to the
// nearest of a coarse image-space grid of points (an O(n) approximation of the nearest neighbour). Invalid
// points get 0.
std::vector<float> EstimatePaintRadii(const PointCloud& cloud, const std::vector<Eigen::Vector2f>& pixels,
                                      const PaintRadiusOptions& options = {});

}  // namespace discern::geometry

#endif  // DISCERN_CORE_GEOMETRY_ZBUFFER_H_
