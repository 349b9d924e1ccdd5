// File: core/segmentation/range_graph.h
//
// The range data as FH's graph (the first paper's Section III): each valid
// point gets the eigenvalue features of Lalonde et al. from the covariance of
// up to `max_neighbors` nearest neighbours, with the sorted eigenvalues l1 >=
// l2 >= l3: linear-ness (l1 - l2) / l1, planar-ness (l2 - l3) / l1 and
// scatter-ness l3 / l1. Neighbourhoods come from the grid window for organized
// clouds (points across a depth jump are left out) and from a kd-tree
// otherwise. Edges join grid 8-neighbours (organized) or k nearest neighbours
// (unorganized), weighted by the Euclidean distance of the feature vectors.
//
//   DISCERN_ASSIGN_OR_RETURN(RangeGraph rg, BuildRangeGraph(cloud, {}));
//   // rg.graph has one vertex per cloud point; invalid points are inactive.

#ifndef DISCERN_CORE_SEGMENTATION_RANGE_GRAPH_H_
#define DISCERN_CORE_SEGMENTATION_RANGE_GRAPH_H_

#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/point_cloud.h"
#include "core/segmentation/graph_segmentation.h"

namespace discern::segmentation {

struct RangeGraphOptions {
  int max_neighbors =
      20;  // points in each covariance, incl. the point itself; [3, 64]
  int window_radius_cells =
      2;  // organized: half-width of the grid window searched for them; [1, 5]
  // Two points are neighbours only when their depths differ by at most this
  // fraction of the nearer depth (a depth edge otherwise, and no graph edge).
  // (0, 1].
  float max_relative_jump = 0.04f;
  // Extra weight on the angle between the neighbours' normals, added to the
  // feature distance as normal_weight * (1 - |n_i . n_j|); 0 gives the paper's
  // pure feature distance. [0, 100].
  float normal_weight = 0.0f;
  // Extra weight concavity_weight * (1 - |n_i . n_j|) on concave connections
  // only (LCCP's test), so that convex object edges stay joined and concave
  // creases (object on table) separate; 0 = the paper's weights. [0, 1000].
  float concavity_weight = 0.0f;
  float feature_scale = 1.0f;    // multiplies the edge weight; (0, 1000]
  float weight_quantum = 1e-3f;  // (0, 1]
  int knn_edges =
      8;  // unorganized: edges to this many nearest neighbours; [1, 32]
  int num_threads = 0;  // 0 = all hardware threads; same result for any count
};

absl::Status Validate(const RangeGraphOptions& options);

struct RangeGraph {
  SortedGraph graph;  // one vertex per cloud point; invalid points inactive
  std::vector<Eigen::Vector3f>
      features;  // (linear-ness, planar-ness, scatter-ness) per point; 0 if
                 // invalid
  std::vector<Eigen::Vector3f> normals;  // unit normal per point, towards the
                                         // sensor origin; 0 if invalid
};

// The range graph of `cloud` (any frame; features are rotation invariant, depth
// is the point's z). Points with fewer than 3 neighbours are inactive.
// kInvalidArgument for invalid options or an invalid cloud.
absl::StatusOr<RangeGraph> BuildRangeGraph(
    const PointCloud& cloud, const RangeGraphOptions& options = {});

// Eigenvalue features and normal of a point set's covariance (exposed for
// scoring): features as above, normal the eigenvector of the smallest
// eigenvalue, oriented towards the origin. Needs >= 3 points, else false.
bool EigenFeaturesOf(const std::vector<Eigen::Vector3f>& points,
                     Eigen::Vector3f* features, Eigen::Vector3f* normal);

}  // namespace discern::segmentation

#endif  // DISCERN_CORE_SEGMENTATION_RANGE_GRAPH_H_
