#include "core/segmentation/graph_segmentation.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/segmentation/parallel.h"

namespace discern::segmentation {
namespace {

constexpr uint32_t kMaxWeightQ = 1u << 24;

// Union-find with union by size and path halving. A node packs the parent
// and FH's threshold Int(C) + k/|C| of its root (8 bytes: Find and the
// threshold test read one cache line per vertex); sizes are read and written
// on joins only and live apart.
struct Node {
  uint32_t parent;
  float thr;
};

class Forest {
 public:
  // Re-initialises the forest to n singletons with threshold k, reusing its
  // memory (a worker's runs share one forest).
  void Reset(int n, float k) {
    nodes_.resize(n);
    size_.assign(n, 1);
    for (int i = 0; i < n; ++i) nodes_[i] = {static_cast<uint32_t>(i), k};
  }
  uint32_t Find(uint32_t x) {
    while (nodes_[x].parent != x) {
      const uint32_t gp = nodes_[nodes_[x].parent].parent;
      nodes_[x].parent = gp;
      x = gp;
    }
    return x;
  }
  uint32_t Join(uint32_t a, uint32_t b) {
    if (size_[a] < size_[b]) std::swap(a, b);
    nodes_[b].parent = a;
    size_[a] += size_[b];
    return a;
  }
  int Size(uint32_t root) const { return size_[root]; }
  float& Threshold(uint32_t root) { return nodes_[root].thr; }
  // Edges come in weight order and hit vertices all over the image: the
  // passes fetch the vertices of the edge kPrefetchAhead places on.
  void Prefetch(uint32_t x) const { __builtin_prefetch(&nodes_[x]); }

 private:
  std::vector<Node> nodes_;
  std::vector<int32_t> size_;
};

constexpr size_t kPrefetchAhead = 8;

absl::Status CheckGraph(const SortedGraph& graph) {
  if (graph.num_vertices < 0)
    return absl::InvalidArgumentError("graph: num_vertices must be >= 0");
  if (!graph.active.empty() &&
      static_cast<int>(graph.active.size()) != graph.num_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("graph: active has ", graph.active.size(), " flags for ",
                     graph.num_vertices, " vertices"));
  }
  if (!(graph.weight_quantum > 0.0f) || !std::isfinite(graph.weight_quantum)) {
    return absl::InvalidArgumentError(
        "graph: weight_quantum must be finite and > 0");
  }
  const uint32_t n = static_cast<uint32_t>(graph.num_vertices);
  for (const GraphEdge& e : graph.edges) {
    if (e.a >= n || e.b >= n) {
      return absl::InvalidArgumentError(absl::StrCat(
          "graph: edge (", e.a, ", ", e.b, ") names a vertex outside ", "0..",
          graph.num_vertices - 1));
    }
  }
  return absl::OkStatus();
}

// Memory one worker reuses across its threshold runs, so that 20 runs a frame
// do not allocate (and fault in) fresh forests.
struct RunScratch {
  Forest forest;
  std::vector<uint32_t> rejected;
  std::vector<int32_t> root_label;
};

Segmentation RunOne(const SortedGraph& graph, double k, int min_size,
                    RunScratch& scratch) {
  const int n = graph.num_vertices;
  const float kf = static_cast<float>(k);
  Forest& forest = scratch.forest;
  forest.Reset(n, kf);
  const float q = graph.weight_quantum;
  // Edges rejected by the threshold pass are the only ones that can join two
  // components in the min-size pass (every other edge ends inside one
  // component), so only they are kept for it, in sorted order.
  std::vector<uint32_t>& rejected = scratch.rejected;
  rejected.clear();
  const GraphEdge* edges = graph.edges.data();
  const size_t m = graph.edges.size();
  for (size_t i = 0; i < m; ++i) {
    if (i + kPrefetchAhead < m) {
      forest.Prefetch(edges[i + kPrefetchAhead].a);
      forest.Prefetch(edges[i + kPrefetchAhead].b);
    }
    const GraphEdge& e = edges[i];
    const uint32_t a = forest.Find(e.a), b = forest.Find(e.b);
    if (a == b) continue;
    const float w = static_cast<float>(e.weight_q) * q;
    if (w <= forest.Threshold(a) && w <= forest.Threshold(b)) {
      const uint32_t root = forest.Join(a, b);
      forest.Threshold(root) = w + kf / static_cast<float>(forest.Size(root));
    } else if (min_size > 1) {
      rejected.push_back(static_cast<uint32_t>(i));
    }
  }
  const size_t nr = rejected.size();
  for (size_t r = 0; r < nr; ++r) {
    if (r + kPrefetchAhead < nr) {
      forest.Prefetch(edges[rejected[r + kPrefetchAhead]].a);
      forest.Prefetch(edges[rejected[r + kPrefetchAhead]].b);
    }
    const uint32_t i = rejected[r];
    const uint32_t a = forest.Find(edges[i].a), b = forest.Find(edges[i].b);
    if (a != b && (forest.Size(a) < min_size || forest.Size(b) < min_size))
      forest.Join(a, b);
  }
  Segmentation seg;
  seg.k = k;
  seg.labels.assign(n, -1);
  std::vector<int32_t>& root_label = scratch.root_label;
  root_label.assign(n, -1);
  const bool all_active = graph.active.empty();
  for (int i = 0; i < n; ++i) {
    if (!all_active && !graph.active[i]) continue;
    const uint32_t r = forest.Find(i);
    if (root_label[r] < 0) root_label[r] = seg.num_segments++;
    seg.labels[i] = root_label[r];
  }
  return seg;
}

}  // namespace

uint32_t QuantiseWeight(float weight, float quantum) {
  const float q = std::round(std::max(0.0f, weight) / quantum);
  if (!(q < static_cast<float>(kMaxWeightQ))) return kMaxWeightQ;
  return static_cast<uint32_t>(q);
}

SortedGraph SortEdges(int num_vertices, std::vector<GraphEdge> edges,
                      float weight_quantum, std::vector<uint8_t> active) {
  SortedGraph graph;
  graph.num_vertices = num_vertices;
  graph.weight_quantum = weight_quantum;
  graph.active = std::move(active);
  uint32_t max_q = 0;
  for (const GraphEdge& e : edges) max_q = std::max(max_q, e.weight_q);
  std::vector<uint32_t> start(static_cast<size_t>(max_q) + 2, 0);
  for (const GraphEdge& e : edges) ++start[e.weight_q + 1];
  for (size_t i = 1; i < start.size(); ++i) start[i] += start[i - 1];
  graph.edges.resize(edges.size());
  for (const GraphEdge& e : edges) graph.edges[start[e.weight_q]++] = e;
  return graph;
}

absl::Status Validate(const GraphSegmentationOptions& options) {
  if (options.min_segment_size < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "min_segment_size: must be >= 1, got ", options.min_segment_size));
  }
  if (options.num_threads < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_threads: must be >= 0, got ", options.num_threads));
  }
  return absl::OkStatus();
}

absl::StatusOr<Segmentation> SegmentGraph(
    const SortedGraph& graph, double k,
    const GraphSegmentationOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (!(k > 0.0) || !std::isfinite(k)) {
    return absl::InvalidArgumentError(
        absl::StrCat("k: threshold must be finite and > 0, got ", k));
  }
  if (absl::Status s = CheckGraph(graph); !s.ok()) return s;
  RunScratch scratch;
  return RunOne(graph, k, options.min_segment_size, scratch);
}

absl::StatusOr<std::vector<Segmentation>> SegmentThresholds(
    const SortedGraph& graph, const std::vector<double>& k_values,
    const GraphSegmentationOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (k_values.empty())
    return absl::InvalidArgumentError("k_values: needs at least one threshold");
  for (double k : k_values) {
    if (!(k > 0.0) || !std::isfinite(k)) {
      return absl::InvalidArgumentError(
          absl::StrCat("k_values: threshold must be finite and > 0, got ", k));
    }
  }
  if (absl::Status s = CheckGraph(graph); !s.ok()) return s;
  std::vector<Segmentation> out(k_values.size());
  std::vector<RunScratch> scratch(ResolveThreadCount(options.num_threads));
  ParallelForWorkers(static_cast<int>(k_values.size()), options.num_threads,
                     [&](int i, int w) {
                       out[i] = RunOne(graph, k_values[i],
                                       options.min_segment_size, scratch[w]);
                     });
  return out;
}

absl::StatusOr<std::vector<Segmentation>> SegmentJobs(
    const std::vector<ThresholdJob>& jobs, int num_threads) {
  if (num_threads < 0)
    return absl::InvalidArgumentError("num_threads: must be >= 0");
  std::vector<const SortedGraph*> checked;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const ThresholdJob& j = jobs[i];
    if (j.graph == nullptr)
      return absl::InvalidArgumentError(
          absl::StrCat("jobs[", i, "]: graph is null"));
    if (!(j.k > 0.0) || !std::isfinite(j.k)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "jobs[", i, "]: threshold k must be finite and > 0, got ", j.k));
    }
    if (j.min_segment_size < 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("jobs[", i, "]: min_segment_size must be >= 1"));
    }
    if (std::find(checked.begin(), checked.end(), j.graph) == checked.end()) {
      if (absl::Status s = CheckGraph(*j.graph); !s.ok()) return s;
      checked.push_back(j.graph);
    }
  }
  std::vector<Segmentation> out(jobs.size());
  std::vector<RunScratch> scratch(ResolveThreadCount(num_threads));
  ParallelForWorkers(static_cast<int>(jobs.size()), num_threads,
                     [&](int i, int w) {
                       out[i] = RunOne(*jobs[i].graph, jobs[i].k,
                                       jobs[i].min_segment_size, scratch[w]);
                     });
  return out;
}

std::vector<double> ThresholdRange(double k_min, double k_max, double k_step) {
  std::vector<double> ks;
  if (!(k_step > 0.0) || !(k_min > 0.0) || k_max < k_min) return ks;
  for (int i = 0;; ++i) {
    const double k = k_min + i * k_step;
    if (k > k_max + 1e-9 * k_step) break;
    ks.push_back(k);
  }
  return ks;
}

}  // namespace discern::segmentation
