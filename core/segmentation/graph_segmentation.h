// File: core/segmentation/graph_segmentation.h
//
// Felzenszwalb-Huttenlocher graph segmentation (IJCV 2004) for many thresholds
// k on one graph: the edge list is sorted once (a stable counting sort on
// quantised weights, O(E)), then every threshold is one linear union-find pass
// over the same sorted list, followed by the usual merge of components smaller
// than `min_segment_size`. Weights are quantised before sorting and the
// quantised value is the weight FH sees, so the shared run equals a separate
// sort-and-segment run per threshold exactly. The thresholds of one graph also
// share the common prefixes of their passes (ThresholdRunner).
//
// Image graphs (BuildImageGraph) come in a compact grid form: 4 bytes per edge
// (the first end and a direction), the weight given by the edge's position in
// the sorted list, and the vertices numbered in 4x4 tiles, so that an edge's
// two ends and the vertices of a compact segment share cache lines. FH's
// decisions depend only on the components, never on which vertex is a root,
// so the numbering changes nothing in the result; labels are indexed and
// numbered in the caller's pixel order as before.
//
//   SortedGraph graph = SortEdges(num_pixels, std::move(edges),
//   /*weight_quantum=*/0.125f);
//   DISCERN_ASSIGN_OR_RETURN(std::vector<Segmentation> segs,
//   SegmentThresholds(graph, {50, 100, 150}, {}));

#ifndef DISCERN_CORE_SEGMENTATION_GRAPH_SEGMENTATION_H_
#define DISCERN_CORE_SEGMENTATION_GRAPH_SEGMENTATION_H_

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace discern::segmentation {

// An undirected edge between vertices a and b with weight weight_q * quantum.
struct GraphEdge {
  uint32_t a = 0;
  uint32_t b = 0;
  uint32_t weight_q =
      0;  // quantised weight, in units of SortedGraph::weight_quantum
};

// The 8-neighbour grid of a width x height image, vertex y * width + x, in
// sorted order. Entry = (GridTileIndex(width, x, y) << 2) | direction, where
// direction 0 is the edge to (x + 1, y), 1 to (x, y + 1), 2 to (x + 1, y + 1)
// and 3 to (x - 1, y + 1); the entries with weight_q == q are
// entries[weight_start[q], weight_start[q + 1]).
struct GridEdges {
  int width = 0;  // > 0 when the graph is a grid
  int height = 0;
  std::vector<uint32_t> entries;       // ascending weight; ties in pixel order
  std::vector<uint32_t> weight_start;  // max weight_q + 2 offsets
};

struct SortedGraph {
  int num_vertices = 0;
  float weight_quantum = 1.0f;  // weight units per quantisation step, > 0
  // Ascending weight_q; equal weights keep construction order. Empty for grid
  // graphs (see `grid`; ExpandEdges gives their edges in this form).
  std::vector<GraphEdge> edges;
  // Empty (all vertices take part) or one flag per vertex; vertices with 0 get
  // label -1 (no data).
  std::vector<uint8_t> active;
  GridEdges grid;  // used instead of `edges` when grid.width > 0
};

// Grid graphs number their vertices in tiles of 2^kGridTileBitsX x
// 2^kGridTileBitsY pixels (16 vertices, one 64-byte cache line of the
// forest), tiles in row order.
inline constexpr int kGridTileBitsX = 2;
inline constexpr int kGridTileBitsY = 4 - kGridTileBitsX;

// The tiles per row of a grid of this width.
inline uint32_t GridTilesX(int width) {
  return (static_cast<uint32_t>(width) + (1u << kGridTileBitsX) - 1) >>
         kGridTileBitsX;
}

// The part of GridTileIndex that depends on x only.
inline uint32_t GridColumnIndex(int x) {
  const uint32_t ux = static_cast<uint32_t>(x);
  return ((ux >> kGridTileBitsX) << 4) + (ux & ((1u << kGridTileBitsX) - 1));
}

// The part of GridTileIndex that depends on y only.
inline uint32_t GridRowIndex(int width, int y) {
  const uint32_t uy = static_cast<uint32_t>(y);
  return (uy >> kGridTileBitsY) * GridTilesX(width) * 16 +
         ((uy & ((1u << kGridTileBitsY) - 1)) << kGridTileBitsX);
}

// The number of pixel (x, y) in a grid graph's vertex numbering.
inline uint32_t GridTileIndex(int width, int x, int y) {
  return GridRowIndex(width, y) + GridColumnIndex(x);
}

// Building a grid graph (BuildImageGraph, BuildRangeGraph on organized clouds):
// one quantised weight per pixel and direction, then one stable counting sort.
// `slots` holds 4 weights per pixel in pixel order (directions as in
// GridEdges), kNoGridEdge where there is no edge; the rows are cut into
// `counts.size()` bands (band b = rows [GridBandRow(height, b, bands),
// GridBandRow(height, b + 1, bands))), and counts[b] is the histogram of band
// b's weights (any length: missing bins count 0). The entries come out in pixel
// order, directions in order, among equal weights, whatever the band count;
// the bands are sorted on up to `num_threads` threads. counts is overwritten.
inline constexpr uint32_t kNoGridEdge = 0xffffffffu;

inline int GridBandRow(int height, int band, int bands) {
  return static_cast<int>(static_cast<int64_t>(height) * band / bands);
}

GridEdges SortGridSlots(int width, int height, const uint32_t* slots,
                        std::vector<std::vector<uint32_t>>& counts,
                        int num_threads);

// The number of edges of either form.
size_t NumEdges(const SortedGraph& graph);

// The sorted edges as vertex pairs (vertex = y * width + x for grids), in the
// order FH visits them.
std::vector<GraphEdge> ExpandEdges(const SortedGraph& graph);

// Quantises a non-negative weight: round(weight / quantum), saturated at 2^24.
uint32_t QuantiseWeight(float weight, float quantum);

// Sorts `edges` by weight_q with a stable counting sort (O(E + max weight_q));
// edges keep their relative order among equal weights, so the result is
// deterministic.
SortedGraph SortEdges(int num_vertices, std::vector<GraphEdge> edges,
                      float weight_quantum, std::vector<uint8_t> active = {});

struct GraphSegmentationOptions {
  // Components smaller than this (vertices) are merged into a neighbour after
  // the threshold pass, in sorted edge order, as in FH's reference code. >= 1
  // (1 = no post-processing).
  int min_segment_size = 20;
  // Threads for SegmentThresholds (0 = all hardware threads); results are
  // identical for any count.
  int num_threads = 0;
};

absl::Status Validate(const GraphSegmentationOptions& options);

struct Segmentation {
  double k = 0.0;  // the threshold it was made with (weight units x vertices)
  int num_segments = 0;         // labels are 0 .. num_segments - 1
  std::vector<int32_t> labels;  // one per vertex; -1 for inactive vertices
};

// One FH run at threshold k (k > 0, in the graph's weight units). Labels are
// numbered in order of each segment's first vertex. kInvalidArgument for k <= 0
// or not finite, invalid options or an edge naming a vertex outside the graph.
absl::StatusOr<Segmentation> SegmentGraph(
    const SortedGraph& graph, double k,
    const GraphSegmentationOptions& options = {});

// SegmentGraph for every k, sharing the one sorted edge list; runs thresholds
// in parallel. Errors as SegmentGraph (naming the offending k) or an empty
// `k_values`.
absl::StatusOr<std::vector<Segmentation>> SegmentThresholds(
    const SortedGraph& graph, const std::vector<double>& k_values,
    const GraphSegmentationOptions& options = {});

// One threshold run of SegmentJobs: a graph (not owned), its threshold and its
// post-processing size.
struct ThresholdJob {
  const SortedGraph* graph = nullptr;
  double k = 0.0;
  int min_segment_size = 20;
};

// SegmentGraph for each job, all jobs in parallel on up to `num_threads`
// threads (0 = all), every distinct graph validated once, the jobs of one
// graph and minimum size as one ThresholdRunner tree. Errors as SegmentGraph,
// naming the job.
absl::StatusOr<std::vector<Segmentation>> SegmentJobs(
    const std::vector<ThresholdJob>& jobs, int num_threads);

// Threshold jobs run by whichever threads call in, for callers that have
// other work to overlap (DiscoverStructures runs image thresholds on a helper
// thread while the range data is prepared). The jobs of one graph and minimum
// size given to one Add run as a tree: their thresholds share one union-find
// pass as long as the smallest and the largest decide every edge alike (all
// between them then do too), and split in two at the first edge they disagree
// on, each part going on the same way, so the common prefixes of the sorted
// edge list are visited once. Every result is the one SegmentGraph gives,
// whichever threads run it. Threads: Add is not called concurrently with
// another Add; RunWhile and Finish may run on any threads at once, also while
// Add queues more jobs (a Finish that has returned does not run jobs added
// after it); TakeResults and the destructor come after every RunWhile and
// Finish call has returned.
//
//   ThresholdRunner runner;
//   DISCERN_RETURN_IF_ERROR(runner.Add(jobs, num_threads));
//   runner.Finish(num_threads);
//   std::vector<Segmentation> segs = runner.TakeResults();
class ThresholdRunner {
 public:
  ThresholdRunner();
  ~ThresholdRunner();
  ThresholdRunner(const ThresholdRunner&) = delete;
  ThresholdRunner& operator=(const ThresholdRunner&) = delete;

  // Validates the jobs and their graphs (each graph once per runner, its check
  // on up to `num_threads` threads; errors as SegmentJobs, nothing queued
  // then) and queues them; their results follow those of earlier Adds. The
  // graphs must outlive the runner's work.
  absl::Status Add(const std::vector<ThresholdJob>& jobs, int num_threads);
  // Runs queued passes on this thread while `keep_going()` (asked before each
  // pass) is true and a pass is queued; returns without waiting for passes
  // other threads run.
  void RunWhile(const std::function<bool()>& keep_going);
  // Runs passes on up to `num_threads` threads (this one included) until
  // every added job has its result.
  void Finish(int num_threads);
  // The results of every added job, in the order added (and forgets them).
  // After Finish, when every job has its result.
  std::vector<Segmentation> TakeResults();

 private:
  struct Tree;
  struct Task;
  bool TakeTask(Task& task, bool wait);
  void RunTask(Task task);
  // Accounts a task as done without running it (a cancelled analysis).
  void DropTask(Task task);

  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Task> pending_;  // guarded by mu_; taken last first
  std::vector<std::unique_ptr<Tree>> trees_;
  std::vector<Segmentation> results_;  // guarded by mu_
  size_t remaining_ = 0;               // jobs without a result; guarded by mu_
  std::vector<const SortedGraph*> checked_;
};

// The thresholds min, min + step, ... up to max (inclusive, with a tolerance of
// 1e-9 step).
std::vector<double> ThresholdRange(double k_min, double k_max, double k_step);

}  // namespace discern::segmentation

#endif  // DISCERN_CORE_SEGMENTATION_GRAPH_SEGMENTATION_H_
