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
  // No edge crosses the jump.
  for (const GraphEdge& e : rg.graph.edges) {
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

TEST(BuildRangeGraph, SameResultForOneAndTwoThreads) {
  const PointCloud cloud = PlaneWithNearSquare();
  ASSERT_OK_AND_ASSIGN(RangeGraph a,
                       BuildRangeGraph(cloud, {.num_threads = 1}));
  ASSERT_OK_AND_ASSIGN(RangeGraph b,
                       BuildRangeGraph(cloud, {.num_threads = 2}));
  ASSERT_EQ(a.graph.edges.size(), b.graph.edges.size());
  for (size_t i = 0; i < a.graph.edges.size(); ++i) {
    EXPECT_EQ(a.graph.edges[i].a, b.graph.edges[i].a);
    EXPECT_EQ(a.graph.edges[i].weight_q, b.graph.edges[i].weight_q);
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
