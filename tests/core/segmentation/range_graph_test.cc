#include "core/segmentation/range_graph.h"

#include <cmath>
#include <random>

#include "core/segmentation/graph_segmentation.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::segmentation {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// An organized 80x60 cloud: a plane at z = 1.5 m with a box face at z = 1.0 m
// over its centre (a depth jump), small noise.
PointCloud PlaneWithNearSquare() {
  PointCloud c = PointCloud::Organized(80, 60);
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.0005f);
  for (int y = 0; y < 60; ++y) {
    for (int x = 0; x < 80; ++x) {
      const bool inside = x >= 30 && x < 50 && y >= 20 && y < 40;
      const float z = (inside ? 1.0f : 1.5f) + noise(rng);
      c.at(x, y) = {(x - 39.5f) * z / 100.0f, (y - 29.5f) * z / 100.0f, z};
    }
  }
  return c;
}

TEST(EigenFeaturesOf, PlaneLineAndBlob) {
  std::vector<Eigen::Vector3f> plane, line, blob;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int y = 0; y < 15; ++y) {
    for (int x = 0; x < 15; ++x) plane.push_back({0.1f * x, 0.1f * y, 3.0f});
  }
  for (int i = 0; i < 200; ++i) {
    line.push_back({u(rng), 0.001f * u(rng), 3.0f + 0.001f * u(rng)});
    blob.push_back({u(rng), u(rng), 3.0f + u(rng)});
  }
  Eigen::Vector3f f, n;
  ASSERT_TRUE(EigenFeaturesOf(plane, &f, &n));
  EXPECT_GT(f.y(), 0.9f);  // planar-ness
  EXPECT_NEAR(std::abs(n.z()), 1.0f, 1e-3f);
  EXPECT_LT(n.z(), 0.0f);  // towards the origin (the plane is at z = 3)
  ASSERT_TRUE(EigenFeaturesOf(line, &f, &n));
  EXPECT_GT(f.x(), 0.9f);  // linear-ness
  ASSERT_TRUE(EigenFeaturesOf(blob, &f, &n));
  EXPECT_GT(f.z(), 0.5f);  // scatter-ness
  EXPECT_FALSE(EigenFeaturesOf({{0, 0, 1}, {1, 0, 1}}, &f, &n));
}

TEST(BuildRangeGraph, DepthJumpSeparatesTheSquareFromThePlane) {
  const PointCloud cloud = PlaneWithNearSquare();
  ASSERT_OK_AND_ASSIGN(RangeGraph rg, BuildRangeGraph(cloud));
  EXPECT_EQ(rg.graph.num_vertices, 80 * 60);
  // Interior plane points are planar.
  EXPECT_GT(rg.features[10 * 80 + 10].y(), 0.7f);
  // A threshold so large that only missing edges can keep segments apart.
  ASSERT_OK_AND_ASSIGN(Segmentation seg,
                       SegmentGraph(rg.graph, 1e4, {.min_segment_size = 1}));
  EXPECT_EQ(seg.num_segments, 2);
  const int square = seg.labels[30 * 80 + 40], plane = seg.labels[5 * 80 + 5];
  EXPECT_NE(square, plane);
  for (int y = 21; y < 39; ++y) {
    for (int x = 31; x < 49; ++x) EXPECT_EQ(seg.labels[y * 80 + x], square);
  }
  // Organized clouds give the grid form; no edge crosses the jump.
  EXPECT_EQ(rg.graph.grid.width, 80);
  EXPECT_EQ(rg.graph.grid.height, 60);
  const std::vector<GraphEdge> edges = ExpandEdges(rg.graph);
  EXPECT_GT(edges.size(), size_t{80 * 60 * 3});
  for (const GraphEdge& e : edges) {
    EXPECT_LT(std::abs(cloud.points[e.a].z() - cloud.points[e.b].z()), 0.1f);
  }
}

TEST(BuildRangeGraph, InvalidPointsAreInactive) {
  PointCloud cloud = PlaneWithNearSquare();
  cloud.at(5, 5) = InvalidPoint();
  ASSERT_OK_AND_ASSIGN(RangeGraph rg, BuildRangeGraph(cloud));
  ASSERT_EQ(rg.graph.active.size(), cloud.size());
  EXPECT_EQ(rg.graph.active[5 * 80 + 5], 0);
  ASSERT_OK_AND_ASSIGN(Segmentation seg, SegmentGraph(rg.graph, 2.0));
  EXPECT_EQ(seg.labels[5 * 80 + 5], -1);
}

TEST(BuildRangeGraph, UnorganizedCloudUsesNearestNeighbours) {
  const PointCloud organized = PlaneWithNearSquare();
  std::vector<Eigen::Vector3f> pts(organized.points.begin(),
                                   organized.points.end());
  const PointCloud cloud = PointCloud::Unorganized(pts);
  ASSERT_OK_AND_ASSIGN(RangeGraph rg, BuildRangeGraph(cloud, {.knn_edges = 6}));
  EXPECT_GE(rg.graph.edges.size(), cloud.size() * 3);
  ASSERT_OK_AND_ASSIGN(Segmentation seg,
                       SegmentGraph(rg.graph, 1e4, {.min_segment_size = 1}));
  EXPECT_NE(seg.labels[30 * 80 + 40], seg.labels[5 * 80 + 5]);
}

TEST(BuildRangeGraph, SameGraphForAnyThreadCount) {
  // The thread count also sets the number of bands of rows (4 per thread,
  // at most one per row), so this covers 4 to 60 bands.
  const PointCloud cloud = PlaneWithNearSquare();
  ASSERT_OK_AND_ASSIGN(RangeGraph a,
                       BuildRangeGraph(cloud, {.num_threads = 1}));
  const std::vector<GraphEdge> ea = ExpandEdges(a.graph);
  for (int threads : {2, 3, 7, 15, 64}) {
    SCOPED_TRACE(threads);
    ASSERT_OK_AND_ASSIGN(RangeGraph b,
                         BuildRangeGraph(cloud, {.num_threads = threads}));
    EXPECT_EQ(a.graph.grid.entries, b.graph.grid.entries);
    EXPECT_EQ(a.graph.grid.weight_start, b.graph.grid.weight_start);
    const std::vector<GraphEdge> eb = ExpandEdges(b.graph);
    ASSERT_EQ(ea.size(), eb.size());
    for (size_t i = 0; i < ea.size(); ++i) {
      EXPECT_EQ(ea[i].a, eb[i].a);
      EXPECT_EQ(ea[i].b, eb[i].b);
      EXPECT_EQ(ea[i].weight_q, eb[i].weight_q);
    }
  }
}

TEST(BuildRangeGraph, LargestWeightOptionsGiveTheSameGraphOnManyThreads) {
  // Weights up to about 2 700 at a quantum of 1e-3: 2.7 M histogram bins per
  // band of rows, so the bands are capped (64 threads would want 60); the
  // graph is the one a single thread builds.
  const PointCloud cloud = PlaneWithNearSquare();
  const RangeGraphOptions big = {.normal_weight = 100.0f,
                                 .concavity_weight = 1000.0f,
                                 .feature_scale = 1000.0f,
                                 .num_threads = 1};
  ASSERT_OK_AND_ASSIGN(RangeGraph a, BuildRangeGraph(cloud, big));
  RangeGraphOptions many = big;
  many.num_threads = 64;
  ASSERT_OK_AND_ASSIGN(RangeGraph b, BuildRangeGraph(cloud, many));
  EXPECT_GT(a.graph.grid.weight_start.size(), size_t{1000});
  EXPECT_EQ(a.graph.grid.entries, b.graph.grid.entries);
  EXPECT_EQ(a.graph.grid.weight_start, b.graph.grid.weight_start);
}

TEST(BuildRangeGraph, GridFormSegmentsAsTheEdgeListOfTheSameEdges) {
  // The grid form visits the edges of a raster-order loop over the points and
  // the directions right, down, down-right, down-left, in weight order with
  // ties in that order: the edge list of those edges must give the same
  // segments at every threshold, with and without the min-size pass.
  PointCloud cloud = PlaneWithNearSquare();
  cloud.at(7, 9) = InvalidPoint();
  ASSERT_OK_AND_ASSIGN(RangeGraph rg, BuildRangeGraph(cloud));
  std::vector<GraphEdge> edges = ExpandEdges(rg.graph);
  for (size_t i = 1; i < edges.size(); ++i) {
    // Weight order; ties in raster order of the first end.
    ASSERT_LE(edges[i - 1].weight_q, edges[i].weight_q);
    if (edges[i - 1].weight_q == edges[i].weight_q) {
      ASSERT_LE(edges[i - 1].a, edges[i].a);
    }
  }
  const SortedGraph list = SortEdges(rg.graph.num_vertices, edges,
                                     rg.graph.weight_quantum, rg.graph.active);
  ASSERT_EQ(list.grid.width, 0);
  for (double k : {0.05, 0.5, 2.0, 10.0}) {
    for (int min_size : {1, 30}) {
      SCOPED_TRACE(::testing::Message() << "k " << k << " min " << min_size);
      ASSERT_OK_AND_ASSIGN(
          Segmentation g,
          SegmentGraph(rg.graph, k, {.min_segment_size = min_size}));
      ASSERT_OK_AND_ASSIGN(
          Segmentation l,
          SegmentGraph(list, k, {.min_segment_size = min_size}));
      EXPECT_EQ(g.num_segments, l.num_segments);
      EXPECT_EQ(g.labels, l.labels);
    }
  }
}

TEST(BuildRangeGraph, RejectsBadOptionsAndClouds) {
  const PointCloud cloud = PlaneWithNearSquare();
  EXPECT_THAT(
      BuildRangeGraph(cloud, {.max_neighbors = 2}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_neighbors")));
  EXPECT_THAT(BuildRangeGraph(cloud, {.max_relative_jump = 0.0f}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("max_relative_jump")));
  PointCloud broken = cloud;
  broken.points.pop_back();
  EXPECT_THAT(BuildRangeGraph(broken),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("width")));
}

}  // namespace
}  // namespace discern::segmentation
