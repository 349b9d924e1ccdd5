#include "core/segmentation/graph_segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/segmentation/parallel.h"
#include "core/segmentation/scratch_pool.h"

namespace discern::segmentation {
namespace {

constexpr uint32_t kMaxWeightQ = 1u << 24;
// Union-find with union by size and path halving. A node packs the parent
// and FH's threshold Int(C) + k/|C| of its root (8 bytes: Find and the
// threshold test read one cache line per vertex); sizes are read and written
// on joins only and live apart.
class Forest {
 public:
  // Re-initialises the forest to n singletons with threshold k, reusing its
  // memory (a worker's runs share one forest).
  void Reset(size_t n, float k) {
    nodes_.resize(n);
    size_.assign(n, 1);
    for (size_t i = 0; i < n; ++i) nodes_[i] = {static_cast<uint32_t>(i), k};
  }
  // The root of x; `thr` receives the root's threshold.
  uint32_t Find(uint32_t x, float& thr) {
    while (nodes_[x].parent != x) {
      const uint32_t gp = nodes_[nodes_[x].parent].parent;
      nodes_[x].parent = gp;
      x = gp;
    }
    thr = nodes_[x].thr;
    return x;
  }
  uint32_t Find(uint32_t x) {
    float t;
    return Find(x, t);
  }
  // FH's min-size step on roots a, b (may be equal) without branches on the
  // outcome: joins them when they differ and either is smaller than
  // min_size.
  void MinSizeJoin(uint32_t a, uint32_t b, int32_t min_size) {
    const int32_t sa = size_[a], sb = size_[b];
    const bool join = (a != b) & ((sa < min_size) | (sb < min_size));
    const uint32_t big = sa < sb ? b : a, small = sa < sb ? a : b;
    const int32_t joined = sa + sb;
    nodes_[small].parent = join ? big : nodes_[small].parent;
    size_[big] = join ? joined : size_[big];
  }
  // The label of a root, numbering roots in the order they are first asked
  // for (`next` = labels given so far). Labels live in the size array (sizes
  // are >= 1, a label l is stored as -1 - l), so no table is cleared per run;
  // once a root is labelled the forest must not join any more.
  int32_t Label(uint32_t root, int32_t& next) {
    int32_t& s = size_[root];
    if (s > 0) s = -1 - next++;
    return -1 - s;
  }
  // FH's threshold step without branches on the outcome (both outcomes are
  // about equally likely, so branches on them mispredict): roots a, b (may be
  // equal), thresholds ta, tb. Returns whether a != b, they stay apart and
  // one of them is smaller than min_size: only such an edge can join
  // anything in the min-size pass, since sizes only grow.
  bool Step(uint32_t a, uint32_t b, float ta, float tb, float w, float kf,
            int32_t min_size) {
    const bool join = (a != b) & (w <= ta) & (w <= tb);
    const int32_t sa = size_[a], sb = size_[b];
    const uint32_t big = sa < sb ? b : a, small = sa < sb ? a : b;
    const int32_t joined = sa + sb;
    nodes_[small].parent = join ? big : nodes_[small].parent;
    size_[big] = join ? joined : size_[big];
    const float t = w + kf / static_cast<float>(joined);
    nodes_[big].thr = join ? t : nodes_[big].thr;
    return (a != b) & !join & ((sa < min_size) | (sb < min_size));
  }
  // Edges come in weight order and hit vertices all over the image: the
  // passes fetch the vertices of the edge kPrefetchAhead places on.
  void Prefetch(uint32_t x) const { __builtin_prefetch(&nodes_[x]); }
  // Prefetches the node and the size of x's parent (x's node should be in
  // cache already): usually the root, whose size the step reads.
  void PrefetchParent(uint32_t x) const {
    const uint32_t p = nodes_[x].parent;
    __builtin_prefetch(&nodes_[p]);
    __builtin_prefetch(&size_[p]);
  }

 private:
  struct Node {
    uint32_t parent;
    float thr;
  };
  std::vector<Node> nodes_;
  std::vector<int32_t> size_;
};

// The vertices' nodes are fetched kPrefetchAhead edges ahead; kPrefetchNear
// edges ahead (the vertices' nodes are in cache by then) the threshold pass
// also fetches each vertex's parent node and size: the parent is usually the
// root, and the root's size, read by every step, was the pass's most frequent
// cache miss (a third of its samples). Measured on 640x480 mOSD frames.
constexpr size_t kPrefetchAhead = 12;
constexpr size_t kPrefetchNear = 4;

// The vertex numbering of a grid graph (GridTileIndex) and the offset from an
// entry's first end to its second, by the entry's low 6 bits (direction and
// the first end's place in its tile).
struct GridLayout {
  explicit GridLayout(int width, int height)
      : tiles_x(GridTilesX(width)),
        tiles_y((static_cast<uint32_t>(height) + (1u << kGridTileBitsY) - 1) >>
                kGridTileBitsY),
        size(static_cast<size_t>(tiles_x) * tiles_y * 16) {
    // The numbering is X(x) + Y(y), so an offset depends only on the first
    // end's place in its tile and the direction.
    const int row_step = static_cast<int>(tiles_x) * 16;
    constexpr int kW = 1 << kGridTileBitsX, kH = 1 << kGridTileBitsY;
    // Arithmetic shifts: x = -1 is the last column of the tile to the left.
    auto X = [](int x) { return (x >> kGridTileBitsX) * 16 + (x & (kW - 1)); };
    auto Y = [&](int y) {
      return (y >> kGridTileBitsY) * row_step + (y & (kH - 1)) * kW;
    };
    for (int low = 0; low < 64; ++low) {
      const int dir = low & 3, x = (low >> 2) & (kW - 1),
                y = (low >> (2 + kGridTileBitsX)) & (kH - 1);
      const int dx = dir == 0 || dir == 2 ? 1 : (dir == 3 ? -1 : 0);
      const int dy = dir == 0 ? 0 : 1;
      delta[low] = static_cast<uint32_t>(X(x + dx) - X(x) + Y(y + dy) - Y(y));
    }
  }
  uint32_t Second(uint32_t entry) const {
    return (entry >> 2) + delta[entry & 63];
  }
  uint32_t tiles_x, tiles_y;
  size_t size;  // vertices including the padding of partial tiles
  uint32_t delta[64];
};

// The graph's checks; the per-entry part of a grid runs on up to
// `num_threads` threads.
absl::Status CheckGraph(const SortedGraph& graph, int num_threads) {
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
  const GridEdges& grid = graph.grid;
  if (grid.width > 0) {
    if (grid.height <= 0 ||
        static_cast<int64_t>(grid.width) * grid.height != graph.num_vertices ||
        !graph.edges.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("graph: grid of ", grid.width, "x", grid.height, " for ",
                       graph.num_vertices, " vertices (and ",
                       graph.edges.size(), " explicit edges)"));
    }
    const GridLayout layout(grid.width, grid.height);
    if (layout.size >= (size_t{1} << 30)) {
      return absl::InvalidArgumentError("graph: grid too large");
    }
    const std::vector<uint32_t>& start = grid.weight_start;
    if (start.empty() || start.front() != 0 ||
        start.back() != grid.entries.size() ||
        !std::is_sorted(start.begin(), start.end())) {
      return absl::InvalidArgumentError(
          "graph: grid weight_start must rise from 0 to the entry count");
    }
    // Which of the 64 (place in tile, direction) combinations name an edge
    // inside the image, per kind of tile: interior tiles allow all, border
    // tiles fewer. A tile's mask depends only on whether it is in the first or
    // the last tile column and in the last tile row (the edges go right and
    // down, and only partial or border tiles have ends outside), so it is
    // computed once per such class. Every entry is then one table lookup.
    constexpr int kW = 1 << kGridTileBitsX, kH = 1 << kGridTileBitsY;
    auto mask_of_tile = [&](uint32_t tx, uint32_t ty) {
      uint64_t mask = 0;
      for (int low = 0; low < 64; ++low) {
        const int dir = low & 3, lx = (low >> 2) & (kW - 1),
                  ly = (low >> (2 + kGridTileBitsX)) & (kH - 1);
        const int x = static_cast<int>(tx) * kW + lx,
                  y = static_cast<int>(ty) * kH + ly;
        const int x2 = x + (dir == 0 || dir == 2 ? 1 : (dir == 3 ? -1 : 0));
        const int y2 = y + (dir == 0 ? 0 : 1);
        if (x < grid.width && y < grid.height && x2 >= 0 && x2 < grid.width &&
            y2 < grid.height) {
          mask |= uint64_t{1} << low;
        }
      }
      return mask;
    };
    uint64_t class_mask[8];
    bool class_seen[8] = {};
    std::vector<uint8_t> tile_class(layout.size / 16);
    for (uint32_t ty = 0; ty < layout.tiles_y; ++ty) {
      for (uint32_t tx = 0; tx < layout.tiles_x; ++tx) {
        const int c = (tx == 0) | (tx + 1 == layout.tiles_x) << 1 |
                      (ty + 1 == layout.tiles_y) << 2;
        if (!class_seen[c]) {
          class_mask[c] = mask_of_tile(tx, ty);
          class_seen[c] = true;
        }
        tile_class[ty * layout.tiles_x + tx] = static_cast<uint8_t>(c);
      }
    }
    // The entries in chunks on every thread; the first bad one (in order) is
    // reported, as a serial check would.
    const size_t num_tiles = tile_class.size(), m = grid.entries.size();
    constexpr size_t kChunk = size_t{1} << 16;
    const int chunks = static_cast<int>((m + kChunk - 1) / kChunk);
    std::vector<size_t> first_bad(chunks, m);
    ParallelFor(chunks, num_threads, [&](int c) {
      const size_t end = std::min(m, (c + 1) * kChunk);
      for (size_t i = c * kChunk; i < end; ++i) {
        const uint32_t e = grid.entries[i], tile = e >> 6;
        if (tile >= num_tiles ||
            !((class_mask[tile_class[tile]] >> (e & 63)) & 1)) {
          first_bad[c] = i;
          return;
        }
      }
    });
    for (size_t bad : first_bad) {
      if (bad == m) continue;
      return absl::InvalidArgumentError(
          absl::StrCat("graph: grid entry ", grid.entries[bad],
                       " names a pixel outside the ", grid.width, "x",
                       grid.height, " image"));
    }
    return absl::OkStatus();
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
};

// Scratch sets kept between calls (one per concurrent worker): fresh memory
// costs a page fault per 4 KiB, several milliseconds per 640x480 forest.
ScratchPool<RunScratch>& Pool() { return ScratchPool<RunScratch>::Global(); }

// FH's threshold pass for one edge (first ends u, v, weight w): joins the
// components when w is within both thresholds; returns whether the edge is
// one the min-size pass must visit (the components differ, were not joined,
// and one is smaller than min_size). The min-size pass visits the edges in
// sorted order and joins across an edge only when a side is below min_size;
// sizes only grow, so an edge with both sides at min_size or more when it is
// rejected never joins there, and leaving it out changes nothing.
inline bool KeepForMinSize(Forest& forest, uint32_t u, uint32_t v, float w,
                           float kf, int32_t min_size) {
  float ta, tb;
  const uint32_t a = forest.Find(u, ta), b = forest.Find(v, tb);
  return forest.Step(a, b, ta, tb, w, kf, min_size);
}

inline void MinSizeStep(Forest& forest, uint32_t u, uint32_t v, int min_size) {
  const uint32_t a = forest.Find(u), b = forest.Find(v);
  forest.MinSizeJoin(a, b, min_size);
}

Segmentation RunEdgeList(const SortedGraph& graph, double k, int min_size,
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
    const float w = static_cast<float>(e.weight_q) * q;
    if (KeepForMinSize(forest, e.a, e.b, w, kf, min_size))
      rejected.push_back(static_cast<uint32_t>(i));
  }
  const size_t nr = rejected.size();
  for (size_t r = 0; r < nr; ++r) {
    if (r + kPrefetchAhead < nr) {
      forest.Prefetch(edges[rejected[r + kPrefetchAhead]].a);
      forest.Prefetch(edges[rejected[r + kPrefetchAhead]].b);
    }
    const GraphEdge& e = edges[rejected[r]];
    MinSizeStep(forest, e.a, e.b, min_size);
  }
  Segmentation seg;
  seg.k = k;
  seg.labels.assign(n, -1);
  const bool all_active = graph.active.empty();
  for (int i = 0; i < n; ++i) {
    if (!all_active && !graph.active[i]) continue;
    const uint32_t r = forest.Find(i);
    seg.labels[i] = forest.Label(r, seg.num_segments);
  }
  return seg;
}

// The same on a grid graph: the same edges in the same order, the vertices in
// tile order; labels in pixel order, numbered by each segment's first pixel.
Segmentation RunGrid(const SortedGraph& graph, double k, int min_size,
                     RunScratch& scratch) {
  const GridEdges& grid = graph.grid;
  const GridLayout layout(grid.width, grid.height);
  const float kf = static_cast<float>(k);
  Forest& forest = scratch.forest;
  forest.Reset(layout.size, kf);
  const float q = graph.weight_quantum;
  std::vector<uint32_t>& rejected = scratch.rejected;
  const uint32_t* entries = grid.entries.data();
  const size_t m = grid.entries.size();
  const size_t num_weights = grid.weight_start.size() - 1;
  // Rejected entries are appended without a branch (a slot is written for
  // every edge, kept only when rejected). The list is neither cleared nor
  // shrunk between runs (only the first num_rejected slots are read), so it is
  // not zero-filled again for every run.
  if (rejected.size() < m + 1) rejected.resize(m + 1);
  uint32_t* rejected_data = rejected.data();
  size_t num_rejected = 0;
  size_t i = 0;
  for (size_t wq = 0; wq < num_weights; ++wq) {
    // Every entry of this run has weight_q == wq.
    const float w = static_cast<float>(static_cast<uint32_t>(wq)) * q;
    for (const size_t end = grid.weight_start[wq + 1]; i < end; ++i) {
      if (i + kPrefetchAhead < m) {
        const uint32_t ahead = entries[i + kPrefetchAhead];
        forest.Prefetch(ahead >> 2);
        forest.Prefetch(layout.Second(ahead));
      }
      if (i + kPrefetchNear < m) {
        const uint32_t ahead = entries[i + kPrefetchNear];
        forest.PrefetchParent(ahead >> 2);
        forest.PrefetchParent(layout.Second(ahead));
      }
      const uint32_t e = entries[i];
      rejected_data[num_rejected] = e;
      num_rejected +=
          KeepForMinSize(forest, e >> 2, layout.Second(e), w, kf, min_size);
    }
  }
  const size_t nr = min_size > 1 ? num_rejected : 0;
  for (size_t r = 0; r < nr; ++r) {
    if (r + kPrefetchAhead < nr) {
      const uint32_t ahead = rejected_data[r + kPrefetchAhead];
      forest.Prefetch(ahead >> 2);
      forest.Prefetch(layout.Second(ahead));
    }
    const uint32_t e = rejected_data[r];
    MinSizeStep(forest, e >> 2, layout.Second(e), min_size);
  }
  Segmentation seg;
  seg.k = k;
  seg.labels.resize(graph.num_vertices);
  const bool all_active = graph.active.empty();
  int32_t* out = seg.labels.data();
  for (int y = 0; y < grid.height; ++y) {
    const uint32_t row = GridRowIndex(grid.width, y);
    for (int x = 0; x < grid.width; ++x, ++out) {
      if (!all_active && !graph.active[out - seg.labels.data()]) {
        *out = -1;
        continue;
      }
      const uint32_t r = forest.Find(row + GridColumnIndex(x));
      *out = forest.Label(r, seg.num_segments);
    }
  }
  return seg;
}

Segmentation RunOne(const SortedGraph& graph, double k, int min_size,
                    RunScratch& scratch) {
  return graph.grid.width > 0 ? RunGrid(graph, k, min_size, scratch)
                              : RunEdgeList(graph, k, min_size, scratch);
}

}  // namespace

size_t NumEdges(const SortedGraph& graph) {
  return graph.grid.width > 0 ? graph.grid.entries.size() : graph.edges.size();
}

std::vector<GraphEdge> ExpandEdges(const SortedGraph& graph) {
  const GridEdges& grid = graph.grid;
  if (grid.width <= 0) return graph.edges;
  const GridLayout layout(grid.width, grid.height);
  auto pixel = [&](uint32_t t) {
    const uint32_t tile = t >> 4;
    const uint32_t x = ((tile % layout.tiles_x) << kGridTileBitsX) +
                       (t & ((1u << kGridTileBitsX) - 1));
    const uint32_t y = ((tile / layout.tiles_x) << kGridTileBitsY) +
                       ((t >> kGridTileBitsX) & ((1u << kGridTileBitsY) - 1));
    return y * static_cast<uint32_t>(grid.width) + x;
  };
  std::vector<GraphEdge> edges;
  edges.reserve(grid.entries.size());
  for (size_t wq = 0; wq + 1 < grid.weight_start.size(); ++wq) {
    for (uint32_t i = grid.weight_start[wq]; i < grid.weight_start[wq + 1];
         ++i) {
      const uint32_t e = grid.entries[i];
      edges.push_back(
          {pixel(e >> 2), pixel(layout.Second(e)), static_cast<uint32_t>(wq)});
    }
  }
  return edges;
}

uint32_t QuantiseWeight(float weight, float quantum) {
  const float q = std::round(std::max(0.0f, weight) / quantum);
  if (!(q < static_cast<float>(kMaxWeightQ))) return kMaxWeightQ;
  return static_cast<uint32_t>(q);
}

GridEdges SortGridSlots(int width, int height, const uint32_t* slots,
                        std::vector<std::vector<uint32_t>>& counts,
                        int num_threads) {
  const int bands = static_cast<int>(counts.size());
  size_t num_weights = 0;
  for (const std::vector<uint32_t>& c : counts)
    num_weights = std::max(num_weights, c.size());
  for (std::vector<uint32_t>& c : counts) c.resize(num_weights, 0);
  auto total_of = [&](size_t q) {
    uint32_t t = 0;
    for (const std::vector<uint32_t>& c : counts) t += c[q];
    return t;
  };
  while (num_weights > 1 && total_of(num_weights - 1) == 0) --num_weights;
  GridEdges grid;
  grid.width = width;
  grid.height = height;
  grid.weight_start.resize(num_weights + 1);
  uint32_t total = 0;
  for (size_t q = 0; q < num_weights; ++q) {
    grid.weight_start[q] = total;
    for (std::vector<uint32_t>& c : counts) {
      const uint32_t n = c[q];
      c[q] = total;  // the band's next free place of weight q
      total += n;
    }
  }
  grid.weight_start[num_weights] = total;
  grid.entries.resize(total);
  uint32_t* entries = grid.entries.data();
  // Each band writes its edges after those of the bands above it among the
  // edges of equal weight, so the order is the same for any band count.
  ParallelFor(bands, num_threads, [&](int b) {
    const int y0 = GridBandRow(height, b, bands),
              y1 = GridBandRow(height, b + 1, bands);
    uint32_t* next = counts[b].data();
    const uint32_t* slot = slots + static_cast<size_t>(y0) * width * 4;
    for (int y = y0; y < y1; ++y) {
      const uint32_t row = GridRowIndex(width, y);
      for (int x = 0; x < width; ++x, slot += 4) {
        const uint32_t base = (row + GridColumnIndex(x)) << 2;
        for (uint32_t d = 0; d < 4; ++d) {
          if (slot[d] != kNoGridEdge) entries[next[slot[d]]++] = base | d;
        }
      }
    }
  });
  return grid;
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
  // One run is one thread's work; so is its check.
  if (absl::Status s = CheckGraph(graph, 1); !s.ok()) return s;
  std::vector<std::unique_ptr<RunScratch>> scratch = Pool().Take(1);
  Segmentation seg = RunOne(graph, k, options.min_segment_size, *scratch[0]);
  Pool().Give(std::move(scratch));
  return seg;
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
  if (absl::Status s = CheckGraph(graph, options.num_threads); !s.ok())
    return s;
  std::vector<Segmentation> out(k_values.size());
  const int n = static_cast<int>(k_values.size());
  std::vector<std::unique_ptr<RunScratch>> scratch =
      Pool().Take(WorkerCount(n, options.num_threads));
  ParallelForWorkers(n, options.num_threads, [&](int i, int w) {
    out[i] = RunOne(graph, k_values[i], options.min_segment_size, *scratch[w]);
  });
  Pool().Give(std::move(scratch));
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
      if (absl::Status s = CheckGraph(*j.graph, num_threads); !s.ok()) return s;
      checked.push_back(j.graph);
    }
  }
  std::vector<Segmentation> out(jobs.size());
  const int n = static_cast<int>(jobs.size());
  std::vector<std::unique_ptr<RunScratch>> scratch =
      Pool().Take(WorkerCount(n, num_threads));
  ParallelForWorkers(n, num_threads, [&](int i, int w) {
    out[i] = RunOne(*jobs[i].graph, jobs[i].k, jobs[i].min_segment_size,
                    *scratch[w]);
  });
  Pool().Give(std::move(scratch));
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
