// File: core/synth/internal/convex_distance.h
//
// Distances between the primitives of the clutter scenes, for placing objects
// so that they touch without interpenetrating: support points of a primitive's
// convex hull, and the Gilbert-Johnson-Keerthi (GJK) distance between two
// hulls. Bowls and open cylinders count as their hulls (the solid
// hemisphere, the solid cylinder), so nothing is placed inside them.
//
//   const double gap_m = ConvexDistance(a, b);  // 0 when they overlap

#ifndef DISCERN_CORE_SYNTH_INTERNAL_CONVEX_DISTANCE_H_
#define DISCERN_CORE_SYNTH_INTERNAL_CONVEX_DISTANCE_H_

#include "Eigen/Core"
#include "core/synth/internal/scene_layout.h"

namespace discern::synth_internal {

// The point of p's convex hull (world coordinates) farthest along the world
// direction `dir` (any length > 0).
Eigen::Vector3d SupportPoint(const Primitive& p, const Eigen::Vector3d& dir);

// The distance between the convex hulls of a and b, metres; 0 when they
// overlap or touch. Accurate to about 1e-7 m for the scenes' sizes.
double ConvexDistance(const Primitive& a, const Primitive& b);

}  // namespace discern::synth_internal

#endif  // DISCERN_CORE_SYNTH_INTERNAL_CONVEX_DISTANCE_H_
