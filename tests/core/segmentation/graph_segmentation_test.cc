#include "core/segmentation/graph_segmentation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/segmentation/image_graph.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/testing/status_matchers.h"

namespace discern::segmentation {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// A textbook FH run (std::stable_sort of the construction-order edges, then the
// threshold pass and the min-size merge), written independently of the
// shared-edge-list code: the reference "separate run".
std::vector<int32_t> ReferenceFh(int n, std::vector<GraphEdge> edges,
                                 float quantum, double k, int min_size) {
  std::stable_sort(edges.begin(), edges.end(),
                   [](const GraphEdge& a, const GraphEdge& b) {
                     return a.weight_q < b.weight_q;
                   });
  std::vector<int> parent(n), size(n, 1);
  std::vector<float> thr(n, static_cast<float>(k));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  auto join = [&](int a, int b) {
    if (size[a] < size[b]) std::swap(a, b);
    parent[b] = a;
    size[a] += size[b];
    return a;
  };
  for (const GraphEdge& e : edges) {
    const int a = find(e.a), b = find(e.b);
    if (a == b) continue;
    const float w = static_cast<float>(e.weight_q) * quantum;
    if (w <= thr[a] && w <= thr[b]) {
      const int r = join(a, b);
      thr[r] = w + static_cast<float>(k) / static_cast<float>(size[r]);
    }
  }
  for (const GraphEdge& e : edges) {
    const int a = find(e.a), b = find(e.b);
    if (a != b && (size[a] < min_size || size[b] < min_size)) join(a, b);
  }
  std::vector<int32_t> labels(n);
  std::vector<int32_t> root_label(n, -1);
  int next = 0;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (root_label[r] < 0) root_label[r] = next++;
    labels[i] = root_label[r];
  }
  return labels;
}

// A 96x72 image of noisy coloured rectangles, so that segmentations differ
// between thresholds.
cv::Mat TestImage(uint32_t seed) {
  cv::Mat img(72, 96, CV_8UC3, cv::Scalar(120, 120, 120));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pos(0, 80), col(0, 255);
  for (int i = 0; i < 6; ++i) {
    const int x = pos(rng), y = pos(rng) % 60;
    // One draw per statement, last channel first (g++'s order of the former
    // one-call form: a call's arguments are evaluated in unspecified order).
    const int c2 = col(rng);
    const int c1 = col(rng);
    const int c0 = col(rng);
    cv::rectangle(img, {x, y, 20, 14}, cv::Scalar(c0, c1, c2), cv::FILLED);
  }
  cv::Mat noise(img.size(), CV_8UC3);
  cv::randn(noise, 0, 12);
  cv::add(img, noise, img);
  return img;
}

std::vector<GraphEdge> GridEdges(const cv::Mat& img) {
  std::vector<GraphEdge> edges;
  const int w = img.cols, h = img.rows;
  auto d = [&](int a, int b) {
    const cv::Vec3b p = img.at<cv::Vec3b>(a / w, a % w),
                    q = img.at<cv::Vec3b>(b / w, b % w);
    const float s = std::sqrt(static_cast<float>(
        (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
        (p[2] - q[2]) * (p[2] - q[2])));
    return QuantiseWeight(s, 0.125f);
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      if (x + 1 < w)
        edges.push_back({uint32_t(i), uint32_t(i + 1), d(i, i + 1)});
      if (y + 1 < h)
        edges.push_back({uint32_t(i), uint32_t(i + w), d(i, i + w)});
      if (y + 1 < h && x + 1 < w)
        edges.push_back({uint32_t(i), uint32_t(i + w + 1), d(i, i + w + 1)});
      if (y + 1 < h && x > 0)
        edges.push_back({uint32_t(i), uint32_t(i + w - 1), d(i, i + w - 1)});
    }
  }
  return edges;
}

TEST(SortEdges, CountingSortIsStableAndAscending) {
  std::vector<GraphEdge> edges = {
      {0, 1, 5}, {1, 2, 0}, {2, 3, 5}, {3, 4, 2}, {4, 5, 0}};
  const SortedGraph g = SortEdges(6, edges, 1.0f);
  ASSERT_EQ(g.edges.size(), 5u);
  const std::vector<uint32_t> firsts = {
      g.edges[0].a, g.edges[1].a, g.edges[2].a, g.edges[3].a, g.edges[4].a};
  EXPECT_EQ(firsts, (std::vector<uint32_t>{1, 4, 3, 0, 2}));
}

// The shared list is sorted by a counting sort of quantised weights. It gives
// exactly std::stable_sort's order (weight, then construction index) on a
// large random list with many ties, and the quantisation is monotone (w1 <= w2
// implies q(w1) <= q(w2)), so sorting quantised weights never inverts two
// edges that the raw weights order.
TEST(SortEdges, CountingSortEqualsStableSortAndQuantisationIsMonotone) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> weight(0.0f, 60.0f);
  std::vector<float> raw(20000);
  for (float& w : raw) w = weight(rng);
  std::vector<GraphEdge> edges;
  for (size_t i = 0; i < raw.size(); ++i) {
    edges.push_back({static_cast<uint32_t>(i), static_cast<uint32_t>(i + 1),
                     QuantiseWeight(raw[i], 0.125f)});
  }
  const SortedGraph g =
      SortEdges(static_cast<int>(raw.size()) + 1, edges, 0.125f);
  std::vector<GraphEdge> reference = edges;
  std::stable_sort(reference.begin(), reference.end(),
                   [](const GraphEdge& a, const GraphEdge& b) {
                     return a.weight_q < b.weight_q;
                   });
  ASSERT_EQ(g.edges.size(), reference.size());
  size_t ties = 0;
  for (size_t i = 0; i < reference.size(); ++i) {
    EXPECT_EQ(g.edges[i].a, reference[i].a) << "position " << i;
    if (i > 0 && g.edges[i].weight_q == g.edges[i - 1].weight_q) {
      ++ties;
      EXPECT_LT(g.edges[i - 1].a, g.edges[i].a);  // ties by edge index
    }
  }
  EXPECT_GT(ties, 10000u);  // 480 levels for 20000 edges: ties are the rule
  std::vector<float> sorted_raw = raw;
  std::sort(sorted_raw.begin(), sorted_raw.end());
  for (size_t i = 1; i < sorted_raw.size(); ++i) {
    EXPECT_LE(QuantiseWeight(sorted_raw[i - 1], 0.125f),
              QuantiseWeight(sorted_raw[i], 0.125f));
  }
}

TEST(SegmentThresholds, SharedSortedEdgeListEqualsSeparateRuns) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const cv::Mat img = TestImage(seed);
    const std::vector<GraphEdge> edges = GridEdges(img);
    const int n = img.rows * img.cols;
    const SortedGraph graph = SortEdges(n, edges, 0.125f);
    const std::vector<double> ks = ThresholdRange(50, 500, 50);
    ASSERT_EQ(ks.size(), 10u);
    ASSERT_OK_AND_ASSIGN(
        std::vector<Segmentation> shared,
        SegmentThresholds(graph, ks, {.min_segment_size = 20}));
    std::set<int> distinct_counts;
    for (size_t i = 0; i < ks.size(); ++i) {
      EXPECT_EQ(shared[i].labels, ReferenceFh(n, edges, 0.125f, ks[i], 20))
          << "k = " << ks[i];
      EXPECT_EQ(shared[i].k, ks[i]);
      distinct_counts.insert(shared[i].num_segments);
    }
    // The thresholds give genuinely different segmentations, so the comparison
    // is not vacuous.
    EXPECT_GE(distinct_counts.size(), 3u);
  }
}

TEST(SegmentThresholds, MinSizeMergeEqualsTheTextbookForAnyMinSize) {
  // The min-size pass visits only the rejected edges that had a side below
  // min_size when rejected; the textbook pass visits every edge. Both forms
  // (grid and explicit list), sizes from barely any merging to most.
  const cv::Mat img = TestImage(4);
  ASSERT_OK_AND_ASSIGN(const SortedGraph grid, BuildImageGraph(img));
  const std::vector<GraphEdge> edges = ExpandEdges(grid);
  const int n = img.rows * img.cols;
  const SortedGraph list = SortEdges(n, edges, grid.weight_quantum);
  const std::vector<double> ks = ThresholdRange(50, 500, 150);
  for (int min_size : {2, 20, 100, 400}) {
    for (const SortedGraph* g : {&grid, &list}) {
      ASSERT_OK_AND_ASSIGN(
          std::vector<Segmentation> segs,
          SegmentThresholds(*g, ks, {.min_segment_size = min_size}));
      for (size_t i = 0; i < ks.size(); ++i) {
        EXPECT_EQ(segs[i].labels,
                  ReferenceFh(n, edges, grid.weight_quantum, ks[i], min_size))
            << "k " << ks[i] << " min " << min_size << " grid " << (g == &grid);
      }
    }
  }
}

TEST(SegmentThresholds, ImageGraphSharedRunEqualsRebuildingPerThreshold) {
  const cv::Mat img = TestImage(9);
  ASSERT_OK_AND_ASSIGN(SortedGraph graph, BuildImageGraph(img));
  const std::vector<double> ks = {50, 150, 300, 500};
  ASSERT_OK_AND_ASSIGN(std::vector<Segmentation> shared,
                       SegmentThresholds(graph, ks));
  for (size_t i = 0; i < ks.size(); ++i) {
    ASSERT_OK_AND_ASSIGN(SortedGraph fresh, BuildImageGraph(img));
    ASSERT_OK_AND_ASSIGN(Segmentation one, SegmentGraph(fresh, ks[i]));
    EXPECT_EQ(one.labels, shared[i].labels);
    EXPECT_EQ(one.num_segments, shared[i].num_segments);
  }
}

TEST(SegmentThresholds, SameResultForOneAndTwoThreads) {
  const cv::Mat img = TestImage(4);
  ASSERT_OK_AND_ASSIGN(SortedGraph graph, BuildImageGraph(img));
  const std::vector<double> ks = ThresholdRange(50, 500, 50);
  ASSERT_OK_AND_ASSIGN(auto one,
                       SegmentThresholds(graph, ks, {.num_threads = 1}));
  ASSERT_OK_AND_ASSIGN(auto two,
                       SegmentThresholds(graph, ks, {.num_threads = 2}));
  for (size_t i = 0; i < ks.size(); ++i)
    EXPECT_EQ(one[i].labels, two[i].labels);
}

TEST(SegmentGraph, SeparatesTwoFlatColours) {
  cv::Mat img(40, 60, CV_8UC3, cv::Scalar(200, 30, 30));
  img(cv::Rect(30, 0, 30, 40)).setTo(cv::Scalar(20, 30, 220));
  // Without smoothing (which would blend a two-pixel strip of its own along the
  // border).
  ASSERT_OK_AND_ASSIGN(SortedGraph graph,
                       BuildImageGraph(img, {.smoothing_sigma_px = 0.0}));
  ASSERT_OK_AND_ASSIGN(Segmentation seg, SegmentGraph(graph, 100));
  EXPECT_EQ(seg.num_segments, 2);
  EXPECT_NE(seg.labels[0], seg.labels[59]);
  EXPECT_EQ(seg.labels[0], seg.labels[39 * 60 + 29]);
}

TEST(SegmentGraph, SmallComponentsAreMergedByMinSize) {
  cv::Mat img(40, 40, CV_8UC3, cv::Scalar(200, 200, 200));
  img(cv::Rect(10, 10, 3, 3)).setTo(cv::Scalar(0, 0, 0));  // 9 pixels
  ASSERT_OK_AND_ASSIGN(SortedGraph graph,
                       BuildImageGraph(img, {.smoothing_sigma_px = 0.0}));
  ASSERT_OK_AND_ASSIGN(Segmentation keep,
                       SegmentGraph(graph, 10, {.min_segment_size = 1}));
  ASSERT_OK_AND_ASSIGN(Segmentation merged,
                       SegmentGraph(graph, 10, {.min_segment_size = 10}));
  EXPECT_EQ(keep.num_segments, 2);
  EXPECT_EQ(merged.num_segments, 1);
}

TEST(SegmentGraph, InactiveVerticesGetMinusOne) {
  const SortedGraph g =
      SortEdges(4, {{0, 1, 1}, {2, 3, 1}}, 1.0f, {1, 1, 0, 1});
  ASSERT_OK_AND_ASSIGN(Segmentation seg,
                       SegmentGraph(g, 5.0, {.min_segment_size = 1}));
  EXPECT_EQ(seg.labels[2], -1);
  EXPECT_EQ(seg.labels[0], seg.labels[1]);
  EXPECT_EQ(seg.num_segments, 2);
}

TEST(SegmentGraph, RejectsBadThresholdAndOptions) {
  const SortedGraph g = SortEdges(2, {{0, 1, 1}}, 1.0f);
  EXPECT_THAT(SegmentGraph(g, 0.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("k:")));
  EXPECT_THAT(SegmentGraph(g, 1.0, {.min_segment_size = 0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("min_segment_size")));
  EXPECT_THAT(
      SegmentThresholds(g, {}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("k_values")));
  EXPECT_THAT(
      SegmentThresholds(g, {1.0, -2.0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("k_values")));
  const SortedGraph bad = SortEdges(2, {{0, 7, 1}}, 1.0f);
  EXPECT_THAT(
      SegmentGraph(bad, 1.0),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("outside")));
}

TEST(BuildImageGraph, RejectsWrongTypeAndOptions) {
  EXPECT_THAT(BuildImageGraph(cv::Mat()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty")));
  EXPECT_THAT(
      BuildImageGraph(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("CV_8UC3")));
  EXPECT_THAT(
      BuildImageGraph(cv::Mat(4, 4, CV_8UC3), {.smoothing_sigma_px = -1.0}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("smoothing_sigma_px")));
}

TEST(BuildImageGraph, HasEightNeighbourEdges) {
  ASSERT_OK_AND_ASSIGN(SortedGraph g, BuildImageGraph(cv::Mat(
                                          5, 7, CV_8UC3, cv::Scalar(1, 2, 3))));
  // Right (6*5) + down (7*4) + two diagonals (6*4 each).
  EXPECT_EQ(NumEdges(g), static_cast<size_t>(30 + 28 + 24 + 24));
  EXPECT_EQ(g.num_vertices, 35);
}

// The grid form of an image graph holds exactly the edges, weights and order
// of the explicit 8-neighbour list sorted by the stable counting sort, and FH
// on it gives exactly the labels of FH on that list (the vertex numbering in
// tiles changes nothing). Odd sizes leave partial tiles on the right and
// bottom.
TEST(BuildImageGraph, GridFormEqualsSortedExplicitEdges) {
  for (const cv::Size size : {cv::Size(96, 72), cv::Size(37, 23)}) {
    cv::Mat img;
    cv::resize(TestImage(5), img, size, 0, 0, cv::INTER_AREA);
    ASSERT_OK_AND_ASSIGN(SortedGraph grid,
                         BuildImageGraph(img, {.smoothing_sigma_px = 0.0}));
    ASSERT_GT(grid.grid.width, 0);
    const SortedGraph list =
        SortEdges(img.rows * img.cols, GridEdges(img), 0.125f);
    const std::vector<GraphEdge> expanded = ExpandEdges(grid);
    ASSERT_EQ(expanded.size(), list.edges.size());
    for (size_t i = 0; i < expanded.size(); ++i) {
      ASSERT_EQ(expanded[i].a, list.edges[i].a) << i;
      ASSERT_EQ(expanded[i].b, list.edges[i].b) << i;
      ASSERT_EQ(expanded[i].weight_q, list.edges[i].weight_q) << i;
    }
    const std::vector<double> ks = ThresholdRange(50, 500, 150);
    ASSERT_OK_AND_ASSIGN(std::vector<Segmentation> a,
                         SegmentThresholds(grid, ks, {.min_segment_size = 20}));
    ASSERT_OK_AND_ASSIGN(std::vector<Segmentation> b,
                         SegmentThresholds(list, ks, {.min_segment_size = 20}));
    std::set<int> counts;
    for (size_t i = 0; i < ks.size(); ++i) {
      EXPECT_EQ(a[i].labels, b[i].labels) << "k = " << ks[i];
      EXPECT_EQ(a[i].num_segments, b[i].num_segments);
      counts.insert(a[i].num_segments);
    }
    EXPECT_GE(counts.size(), 2u);
  }
}

// The rows are cut into one band per thread, each with its own histogram: the
// sorted entries (and so every segmentation) must not depend on the thread
// count, also with more threads than rows.
TEST(BuildImageGraph, SameGraphForAnyThreadCount) {
  for (const cv::Size size :
       {cv::Size(96, 72), cv::Size(37, 23), cv::Size(6, 3)}) {
    cv::Mat img;
    cv::resize(TestImage(7), img, size, 0, 0, cv::INTER_AREA);
    ASSERT_OK_AND_ASSIGN(SortedGraph one,
                         BuildImageGraph(img, {.num_threads = 1}));
    ASSERT_GT(one.grid.entries.size(), 0u);
    for (int threads : {2, 3, 7, 0}) {
      ASSERT_OK_AND_ASSIGN(SortedGraph many,
                           BuildImageGraph(img, {.num_threads = threads}));
      EXPECT_EQ(many.grid.entries, one.grid.entries)
          << size << ", " << threads << " threads";
      EXPECT_EQ(many.grid.weight_start, one.grid.weight_start)
          << size << ", " << threads << " threads";
    }
  }
  EXPECT_THAT(
      BuildImageGraph(TestImage(7), {.num_threads = -1}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("num_threads")));
}

TEST(SegmentGraph, RejectsGridEntriesOutsideTheImage) {
  ASSERT_OK_AND_ASSIGN(SortedGraph g, BuildImageGraph(cv::Mat(
                                          5, 7, CV_8UC3, cv::Scalar(1, 2, 3))));
  ASSERT_OK(SegmentGraph(g, 10.0).status());
  // Pixel (6, 0) has no right neighbour.
  g.grid.entries[0] = (GridTileIndex(7, 6, 0) << 2) | 0;
  EXPECT_THAT(
      SegmentGraph(g, 10.0),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("outside")));
  // Pixel (0, 2) has no down-left neighbour.
  g.grid.entries[0] = (GridTileIndex(7, 0, 2) << 2) | 3;
  EXPECT_THAT(
      SegmentGraph(g, 10.0),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("outside")));
  g.grid.entries[0] = (GridTileIndex(7, 1, 2) << 2) | 3;
  EXPECT_OK(SegmentGraph(g, 10.0).status());
  g.grid.weight_start.back() += 1;
  EXPECT_THAT(
      SegmentGraph(g, 10.0),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("weight_start")));
}

TEST(SegmentGraph, AcceptsExactlyTheGridEntriesInsideTheImage) {
  // Every (tile, place in tile, direction) of a 13x10 grid (partial tiles in
  // the last column and row, 4x3 tiles): accepted iff both ends are pixels.
  constexpr int kWidth = 13, kHeight = 10;
  ASSERT_OK_AND_ASSIGN(
      const SortedGraph base,
      BuildImageGraph(cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(1, 2, 3))));
  const uint32_t tiles = GridTilesX(kWidth) * ((kHeight + 3) / 4);
  int accepted = 0;
  for (uint32_t e = 0; e < tiles * 64; ++e) {
    const uint32_t tile = e >> 6, t = (e >> 2) & 15, dir = e & 3;
    const int x = static_cast<int>(tile % GridTilesX(kWidth)) * 4 +
                  static_cast<int>(t & 3),
              y = static_cast<int>(tile / GridTilesX(kWidth)) * 4 +
                  static_cast<int>(t >> 2);
    const int x2 = x + (dir == 0 || dir == 2 ? 1 : (dir == 3 ? -1 : 0)),
              y2 = y + (dir == 0 ? 0 : 1);
    const bool inside =
        x < kWidth && y < kHeight && x2 >= 0 && x2 < kWidth && y2 < kHeight;
    SortedGraph g = base;
    g.grid.entries[0] = e;
    SCOPED_TRACE(::testing::Message() << "entry " << e << " pixel " << x << ","
                                      << y << " dir " << dir);
    EXPECT_EQ(SegmentGraph(g, 10.0).ok(), inside);
    accepted += inside;
  }
  // Each pixel's edges right, down, down-right, down-left that stay inside.
  EXPECT_EQ(accepted, 12 * 10 + 13 * 9 + 12 * 9 + 12 * 9);
}

TEST(SegmentGraph, NamesTheFirstBadGridEntryOfALargeGraph) {
  // 640x480: 1.2 M entries, checked in chunks on two threads; two bad entries
  // far apart, the first in sorted order is the one named.
  cv::Mat image(480, 640, CV_8UC3);
  cv::randu(image, 0, 256);
  ASSERT_OK_AND_ASSIGN(SortedGraph g, BuildImageGraph(image));
  ASSERT_GT(g.grid.entries.size(), size_t{1000000});
  const uint32_t first = (GridTileIndex(640, 639, 5) << 2) | 0,
                 second = (GridTileIndex(640, 0, 7) << 2) | 3;
  g.grid.entries[900000] = second;
  g.grid.entries[300000] = first;
  for (int threads : {1, 2}) {
    EXPECT_THAT(SegmentThresholds(g, {10.0}, {.num_threads = threads}),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("grid entry ", first, " "))));
  }
}

// The runner's thresholds of one graph and minimum size share passes until they
// disagree on an edge: in any order, with repeats (which never disagree, so
// their group runs to the end as one forest) and near-equal thresholds, on
// both graph forms, every result is the separate run's.
TEST(ThresholdRunner, UnsortedAndRepeatedThresholdsEqualSeparateRuns) {
  const cv::Mat img = TestImage(5);
  ASSERT_OK_AND_ASSIGN(const SortedGraph grid, BuildImageGraph(img));
  const SortedGraph list =
      SortEdges(img.rows * img.cols, ExpandEdges(grid), grid.weight_quantum);
  const std::vector<double> ks = {300, 50, 1000, 50, 120, 7, 301, 2000, 450};
  for (const SortedGraph* g : {&grid, &list}) {
    std::vector<ThresholdJob> jobs;
    for (double k : ks) jobs.push_back({g, k, 30});
    ThresholdRunner runner;
    ASSERT_OK(runner.Add(jobs, 2));
    runner.Finish(2);
    const std::vector<Segmentation> segs = runner.TakeResults();
    ASSERT_EQ(segs.size(), ks.size());
    std::set<int> distinct_counts;
    for (size_t i = 0; i < ks.size(); ++i) {
      ASSERT_OK_AND_ASSIGN(Segmentation one,
                           SegmentGraph(*g, ks[i], {.min_segment_size = 30}));
      EXPECT_EQ(segs[i].labels, one.labels)
          << "k " << ks[i] << " grid " << (g == &grid);
      EXPECT_EQ(segs[i].num_segments, one.num_segments);
      EXPECT_EQ(segs[i].k, ks[i]);
      distinct_counts.insert(one.num_segments);
    }
    EXPECT_GE(distinct_counts.size(), 5u);  // the thresholds do disagree
  }
}

// DiscoverStructures' use: one graph's jobs added and partly run on a helper
// thread, then another graph's jobs (and the first graph's with another
// minimum size, a tree of its own) added and everything finished on three
// threads; the results come in the order added, each the separate run's.
TEST(ThresholdRunner, HelperPassesThenFinishOnOtherThreads) {
  const cv::Mat a = TestImage(6), b = TestImage(7);
  ASSERT_OK_AND_ASSIGN(const SortedGraph ga, BuildImageGraph(a));
  ASSERT_OK_AND_ASSIGN(const SortedGraph grid_b, BuildImageGraph(b));
  const SortedGraph gb =
      SortEdges(b.rows * b.cols, ExpandEdges(grid_b), grid_b.weight_quantum);
  std::vector<ThresholdJob> first, second;
  for (double k : ThresholdRange(50, 500, 50)) first.push_back({&ga, k, 20});
  for (double k : ThresholdRange(100, 600, 125)) {
    second.push_back({&gb, k, 10});
    second.push_back({&ga, k, 60});
  }
  ThresholdRunner runner;
  ASSERT_OK(runner.Add(first, 1));
  int passes = 0;
  std::thread helper([&] { runner.RunWhile([&] { return passes++ < 2; }); });
  helper.join();
  EXPECT_EQ(passes, 3);  // two passes run, then asked to stop
  ASSERT_OK(runner.Add(second, 3));
  runner.Finish(3);
  const std::vector<Segmentation> segs = runner.TakeResults();
  std::vector<ThresholdJob> all = first;
  all.insert(all.end(), second.begin(), second.end());
  ASSERT_EQ(segs.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    ASSERT_OK_AND_ASSIGN(
        Segmentation one,
        SegmentGraph(*all[i].graph, all[i].k,
                     {.min_segment_size = all[i].min_segment_size}));
    EXPECT_EQ(segs[i].labels, one.labels) << "job " << i;
    EXPECT_EQ(segs[i].k, all[i].k);
  }
}

// A hand-made graph whose tree is known: 0-1 (weight 0) joins at every k; 1-2
// (weight 1.2) meets thresholds k/2 (the pair) and k (vertex 2), so k = 1, 2
// reject it and k = 3, 4 join it. {1, 2, 3, 4} splits into two groups that run
// to the end; {1, 3, 4} into a single threshold and a group; {1, 2, 3} into a
// group and a single threshold. Vertex 3 has no edge (a singleton), vertex 4 is
// inactive; the second graph has no edges at all.
TEST(ThresholdRunner, KnownSplitsGiveTheSeparateRunsSegments) {
  const SortedGraph g =
      SortEdges(5, {{0, 1, 0}, {1, 2, 12}, {2, 4, 0}}, 0.1f, {1, 1, 1, 1, 0});
  const SortedGraph no_edges = SortEdges(3, {}, 0.1f);
  const std::vector<int32_t> apart = {0, 0, 1, 2, -1},
                             joined = {0, 0, 0, 1, -1};
  for (const std::vector<double>& ks :
       std::vector<std::vector<double>>{{1, 2, 3, 4}, {1, 3, 4}, {1, 2, 3}}) {
    std::vector<ThresholdJob> jobs;
    for (double k : ks) {
      jobs.push_back({&g, k, 1});
      jobs.push_back({&no_edges, k, 1});
    }
    for (int threads : {1, 2}) {
      ThresholdRunner runner;
      ASSERT_OK(runner.Add(jobs, threads));
      runner.Finish(threads);
      const std::vector<Segmentation> segs = runner.TakeResults();
      ASSERT_EQ(segs.size(), jobs.size());
      for (size_t i = 0; i < ks.size(); ++i) {
        EXPECT_EQ(segs[2 * i].labels, ks[i] < 2.5 ? apart : joined)
            << "k " << ks[i];
        EXPECT_EQ(segs[2 * i].k, ks[i]);
        EXPECT_EQ(segs[2 * i + 1].labels, (std::vector<int32_t>{0, 1, 2}));
      }
    }
  }
}

// A runner destroyed with passes still queued (one pass run, its split-off
// copies pending) gives its scratch back; what it leaves in the pool does not
// change a later runner's results.
TEST(ThresholdRunner, AbandonedRunnerLeavesLaterResultsUnchanged) {
  const cv::Mat img = TestImage(3);
  ASSERT_OK_AND_ASSIGN(const SortedGraph g, BuildImageGraph(img));
  std::vector<ThresholdJob> jobs;
  for (double k : ThresholdRange(50, 500, 50)) jobs.push_back({&g, k, 20});
  {
    ThresholdRunner abandoned;
    ASSERT_OK(abandoned.Add(jobs, 1));
    bool first = true;
    abandoned.RunWhile([&] { return std::exchange(first, false); });
  }
  ThresholdRunner runner;
  ASSERT_OK(runner.Add(jobs, 2));
  runner.Finish(2);
  const std::vector<Segmentation> segs = runner.TakeResults();
  ASSERT_EQ(segs.size(), jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    ASSERT_OK_AND_ASSIGN(Segmentation one,
                         SegmentGraph(g, jobs[i].k, {.min_segment_size = 20}));
    EXPECT_EQ(segs[i].labels, one.labels) << "k " << jobs[i].k;
  }
}

TEST(ThresholdRunner, InvalidJobQueuesNothing) {
  const cv::Mat img = TestImage(8);
  ASSERT_OK_AND_ASSIGN(const SortedGraph g, BuildImageGraph(img));
  ThresholdRunner runner;
  EXPECT_THAT(runner.Add({{&g, 100, 20}, {nullptr, 100, 20}}, 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("jobs[1]: graph is null")));
  EXPECT_THAT(runner.Add({{&g, 100, 0}}, 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("jobs[0]: min_segment_size")));
  EXPECT_THAT(runner.Add({{&g, -1, 20}}, 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("jobs[0]: threshold k")));
  runner.Finish(2);  // nothing to run: returns at once
  EXPECT_TRUE(runner.TakeResults().empty());
}

TEST(ThresholdRange, IncludesBothEnds) {
  EXPECT_EQ(ThresholdRange(1, 10, 1).size(), 10u);
  EXPECT_EQ(ThresholdRange(50, 500, 50).back(), 500.0);
  EXPECT_TRUE(ThresholdRange(5, 1, 1).empty());
}

}  // namespace
}  // namespace discern::segmentation
