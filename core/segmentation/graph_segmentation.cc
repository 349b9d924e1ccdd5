#include "core/segmentation/graph_segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/segmentation/parallel.h"
#include "core/segmentation/scratch_pool.h"

namespace discern::segmentation {
namespace {

constexpr uint32_t kMaxWeightQ = 1u << 24;
// Union-find with union by size and path halving, in one of two modes.
//
// Leaf mode (one threshold k): a node packs the parent and FH's threshold
// Int(C) + k/|C| of its root (8 bytes: Find and the threshold test read one
// cache line per vertex); sizes are read and written on joins only and live
// apart.
//
// Group mode (thresholds k_lo <= ... <= k_hi that have all made the same
// decisions so far, so they share one forest): a node holds the parent, the
// root's thresholds for k_lo and k_hi and Int(C) itself (the weight of the
// join that made the component, 0 for a singleton), from which the threshold
// of any k is Int(C) + k/|C|, the value a leaf-mode forest of that k holds
// bit for bit (the same float expression on the same operands).
class Forest {
 public:
  // Re-initialises the forest to n singletons with threshold k, reusing its
  // memory (a worker's runs share one forest).
  void Reset(size_t n, float k) {
    nodes_.resize(n);
    size_.assign(n, 1);
    for (size_t i = 0; i < n; ++i) nodes_[i] = {static_cast<uint32_t>(i), k};
  }
  // The same in group mode for thresholds k_lo <= k_hi.
  void ResetGroup(size_t n, float k_lo, float k_hi) {
    group_.resize(n);
    size_.assign(n, 1);
    for (size_t i = 0; i < n; ++i)
      group_[i] = {static_cast<uint32_t>(i), k_lo, k_hi, 0.0f};
  }
  // This forest in leaf mode for threshold k, from `src` in group mode (may
  // be this forest): the same components, each root's threshold Int(C) +
  // k/|C| computed as the threshold step computes it. Non-root entries get a
  // threshold too; it is never read.
  void LeafFrom(const Forest& src, float k) {
    const size_t n = src.group_.size();
    nodes_.resize(n);
    if (&src != this) size_ = src.size_;
    const GroupNode* g = src.group_.data();
    const int32_t* s = size_.data();
    Node* out = nodes_.data();
    for (size_t i = 0; i < n; ++i)
      out[i] = {g[i].parent, g[i].internal + k / static_cast<float>(s[i])};
  }
  // This forest in group mode for k_lo <= k_hi, from `src` in group mode
  // (may be this forest).
  void GroupFrom(const Forest& src, float k_lo, float k_hi) {
    const size_t n = src.group_.size();
    if (&src != this) {
      group_.resize(n);
      size_ = src.size_;
    }
    const GroupNode* g = src.group_.data();
    const int32_t* s = size_.data();
    GroupNode* out = group_.data();
    for (size_t i = 0; i < n; ++i) {
      const float size = static_cast<float>(s[i]), internal = g[i].internal;
      out[i] = {g[i].parent, internal + k_lo / size, internal + k_hi / size,
                internal};
    }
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
  // Find in group mode.
  uint32_t FindGroup(uint32_t x) {
    while (group_[x].parent != x) {
      const uint32_t gp = group_[group_[x].parent].parent;
      group_[x].parent = gp;
      x = gp;
    }
    return x;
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
  // What GroupStep returns when k_lo and k_hi decide differently.
  static constexpr int kDiverged = 2;
  // The threshold step in group mode on roots a, b: when k_lo and k_hi decide
  // alike (then so does every k between them, the test being monotone in k),
  // the step of every threshold of the group at once, returning Step's value
  // (0 or 1); otherwise nothing is changed and kDiverged is returned.
  int GroupStep(uint32_t a, uint32_t b, float w, float k_lo, float k_hi,
                int32_t min_size) {
    const GroupNode na = group_[a], nb = group_[b];
    const bool differ = a != b;
    const bool join = differ & (w <= na.thr_lo) & (w <= nb.thr_lo);
    const bool join_hi = differ & (w <= na.thr_hi) & (w <= nb.thr_hi);
    if (join != join_hi) [[unlikely]]
      return kDiverged;
    const int32_t sa = size_[a], sb = size_[b];
    const uint32_t big = sa < sb ? b : a, small = sa < sb ? a : b;
    const int32_t joined = sa + sb;
    group_[small].parent = join ? big : group_[small].parent;
    size_[big] = join ? joined : size_[big];
    const float fj = static_cast<float>(joined);
    const GroupNode old = group_[big];
    group_[big] =
        join ? GroupNode{old.parent, w + k_lo / fj, w + k_hi / fj, w} : old;
    return differ & !join & ((sa < min_size) | (sb < min_size));
  }
  // Whether threshold k joins roots a != b across an edge of weight w, in
  // group mode (the leaf-mode test on the thresholds LeafFrom would give).
  bool Joins(uint32_t a, uint32_t b, float w, float k) const {
    const float ta = group_[a].internal + k / static_cast<float>(size_[a]);
    const float tb = group_[b].internal + k / static_cast<float>(size_[b]);
    return a != b && w <= ta && w <= tb;
  }
  // Edges come in weight order and hit vertices all over the image: the
  // passes fetch the vertices of the edge kPrefetchAhead places on.
  template <bool kGroup>
  void Prefetch(uint32_t x) const {
    if constexpr (kGroup) {
      __builtin_prefetch(&group_[x]);
    } else {
      __builtin_prefetch(&nodes_[x]);
    }
  }
  // Prefetches the node and the size of x's parent (x's node should be in
  // cache already): usually the root, whose size the step reads.
  template <bool kGroup>
  void PrefetchParent(uint32_t x) const {
    if constexpr (kGroup) {
      const uint32_t p = group_[x].parent;
      __builtin_prefetch(&group_[p]);
      __builtin_prefetch(&size_[p]);
    } else {
      const uint32_t p = nodes_[x].parent;
      __builtin_prefetch(&nodes_[p]);
      __builtin_prefetch(&size_[p]);
    }
  }

 private:
  struct Node {
    uint32_t parent;
    float thr;
  };
  struct GroupNode {
    uint32_t parent;
    float thr_lo, thr_hi;  // the root's Int(C) + k/|C| for k_lo and k_hi
    float internal;        // the root's Int(C)
  };
  std::vector<Node> nodes_;
  std::vector<GroupNode> group_;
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

// Scratch sets kept between calls: fresh memory costs a page fault per 4 KiB,
// several milliseconds per 640x480 forest. A threshold tree (below) holds one
// set per running or pending pass: at most 7 at once in a frame of
// DiscoverStructures on 2 threads (structure_bench). 8 are kept, so one frame
// at a time faults in none; a server analysing several frames at once frees
// the sets beyond 8 rather than holding every set its busiest moment needed
// (a 24-set pool held ~80 MB more in a 10-minute soak of two streams).
ScratchPool<RunScratch, 8>& Pool() {
  return ScratchPool<RunScratch, 8>::Global();
}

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

// An edge's ends and weight.
struct EdgeEnds {
  uint32_t u, v;
  float w;
};

// Edge i of either form (layout: the grid's, or null for an edge list).
EdgeEnds EdgeAt(const SortedGraph& graph, const GridLayout* layout, size_t i) {
  const float q = graph.weight_quantum;
  if (layout == nullptr) {
    const GraphEdge& e = graph.edges[i];
    return {e.a, e.b, static_cast<float>(e.weight_q) * q};
  }
  const std::vector<uint32_t>& ws = graph.grid.weight_start;
  const size_t wq =
      std::upper_bound(ws.begin(), ws.end(), static_cast<uint32_t>(i)) -
      ws.begin() - 1;
  const uint32_t e = graph.grid.entries[i];
  return {e >> 2, layout->Second(e),
          static_cast<float>(static_cast<uint32_t>(wq)) * q};
}

// FH's threshold pass over the edges from `start` on, in leaf mode (kGroup
// false: the threshold k_lo) or in group mode (k_lo <= k_hi: it stops at the
// first edge on which they decide differently, changing nothing for it).
// Appends the edges the min-size pass must visit to `rejected` (grid entries,
// or edge indices of an edge list; it has room for every edge and one more,
// as a slot is written for every edge and kept only when the edge is) from
// `num_rejected` on. Returns the index it stopped at, or the edge count.
template <bool kGroup>
size_t ThresholdPass(const SortedGraph& graph, const GridLayout* layout,
                     Forest& forest, size_t start, float k_lo, float k_hi,
                     int32_t min_size, uint32_t* rejected,
                     size_t& num_rejected) {
  auto step = [&](uint32_t u, uint32_t v, float w) -> int {
    if constexpr (kGroup) {
      const uint32_t a = forest.FindGroup(u), b = forest.FindGroup(v);
      return forest.GroupStep(a, b, w, k_lo, k_hi, min_size);
    } else {
      return KeepForMinSize(forest, u, v, w, k_lo, min_size);
    }
  };
  size_t nr = num_rejected;
  // One edge (`entry` is what the rejected list keeps): true when the pass
  // stops at it.
  auto visit = [&](uint32_t entry, uint32_t u, uint32_t v, float w) {
    rejected[nr] = entry;
    const int r = step(u, v, w);
    if constexpr (kGroup) {
      if (r == Forest::kDiverged) return true;
    }
    nr += r;
    return false;
  };
  if (layout == nullptr) {
    const float q = graph.weight_quantum;
    const GraphEdge* edges = graph.edges.data();
    const size_t m = graph.edges.size();
    for (size_t i = start; i < m; ++i) {
      if (i + kPrefetchAhead < m) {
        forest.Prefetch<kGroup>(edges[i + kPrefetchAhead].a);
        forest.Prefetch<kGroup>(edges[i + kPrefetchAhead].b);
      }
      const GraphEdge& e = edges[i];
      if (visit(static_cast<uint32_t>(i), e.a, e.b,
                static_cast<float>(e.weight_q) * q)) [[unlikely]] {
        num_rejected = nr;
        return i;
      }
    }
    num_rejected = nr;
    return m;
  }
  const GridEdges& grid = graph.grid;
  const float q = graph.weight_quantum;
  const uint32_t* entries = grid.entries.data();
  const size_t m = grid.entries.size();
  const std::vector<uint32_t>& ws = grid.weight_start;
  const size_t num_weights = ws.size() - 1;
  // The weight run holding edge `start` (the last run starting at or before
  // it; empty runs start where the next one does).
  size_t wq =
      std::upper_bound(ws.begin(), ws.end(), static_cast<uint32_t>(start)) -
      ws.begin() - 1;
  size_t i = start;
  for (; wq < num_weights; ++wq) {
    // Every entry of this run has weight_q == wq.
    const float w = static_cast<float>(static_cast<uint32_t>(wq)) * q;
    for (const size_t end = ws[wq + 1]; i < end; ++i) {
      if (i + kPrefetchAhead < m) {
        const uint32_t ahead = entries[i + kPrefetchAhead];
        forest.Prefetch<kGroup>(ahead >> 2);
        forest.Prefetch<kGroup>(layout->Second(ahead));
      }
      if (i + kPrefetchNear < m) {
        const uint32_t ahead = entries[i + kPrefetchNear];
        forest.PrefetchParent<kGroup>(ahead >> 2);
        forest.PrefetchParent<kGroup>(layout->Second(ahead));
      }
      const uint32_t e = entries[i];
      if (visit(e, e >> 2, layout->Second(e), w)) [[unlikely]] {
        num_rejected = nr;
        return i;
      }
    }
  }
  num_rejected = nr;
  return m;
}

// After the threshold pass (leaf mode): the min-size pass over the kept edges
// and the labels, in vertex order for edge lists and in pixel order for grids,
// each segment numbered by its first vertex or pixel.
Segmentation FinishRun(const SortedGraph& graph, const GridLayout* layout,
                       Forest& forest, const uint32_t* rejected,
                       size_t num_rejected, int min_size, double k) {
  const size_t nr = min_size > 1 ? num_rejected : 0;
  Segmentation seg;
  seg.k = k;
  seg.labels.resize(graph.num_vertices);
  const bool all_active = graph.active.empty();
  if (layout == nullptr) {
    const GraphEdge* edges = graph.edges.data();
    for (size_t r = 0; r < nr; ++r) {
      if (r + kPrefetchAhead < nr) {
        forest.Prefetch<false>(edges[rejected[r + kPrefetchAhead]].a);
        forest.Prefetch<false>(edges[rejected[r + kPrefetchAhead]].b);
      }
      const GraphEdge& e = edges[rejected[r]];
      MinSizeStep(forest, e.a, e.b, min_size);
    }
    for (int i = 0; i < graph.num_vertices; ++i) {
      if (!all_active && !graph.active[i]) {
        seg.labels[i] = -1;
        continue;
      }
      seg.labels[i] = forest.Label(forest.Find(i), seg.num_segments);
    }
    return seg;
  }
  for (size_t r = 0; r < nr; ++r) {
    if (r + kPrefetchAhead < nr) {
      const uint32_t ahead = rejected[r + kPrefetchAhead];
      forest.Prefetch<false>(ahead >> 2);
      forest.Prefetch<false>(layout->Second(ahead));
    }
    const uint32_t e = rejected[r];
    MinSizeStep(forest, e >> 2, layout->Second(e), min_size);
  }
  const GridEdges& grid = graph.grid;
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

// The layout of a grid graph, or none.
std::optional<GridLayout> LayoutOf(const SortedGraph& graph) {
  if (graph.grid.width <= 0) return std::nullopt;
  return GridLayout(graph.grid.width, graph.grid.height);
}

inline const GridLayout* Ptr(const std::optional<GridLayout>& layout) {
  return layout.has_value() ? &*layout : nullptr;
}

// One FH run at threshold k.
Segmentation RunOne(const SortedGraph& graph, double k, int min_size,
                    RunScratch& scratch) {
  const std::optional<GridLayout> layout = LayoutOf(graph);
  const float kf = static_cast<float>(k);
  const size_t m = NumEdges(graph);
  scratch.forest.Reset(layout ? layout->size : graph.num_vertices, kf);
  if (scratch.rejected.size() < m + 1) scratch.rejected.resize(m + 1);
  size_t num_rejected = 0;
  ThresholdPass<false>(graph, Ptr(layout), scratch.forest, 0, kf, kf, min_size,
                       scratch.rejected.data(), num_rejected);
  return FinishRun(graph, Ptr(layout), scratch.forest, scratch.rejected.data(),
                   num_rejected, min_size, k);
}

}  // namespace

// The thresholds of one graph and one minimum size, ascending: a tree of
// passes. A pass for thresholds k_lo..k_hi runs in group mode while k_lo and
// k_hi decide every edge alike (then every threshold between them makes the
// same decisions, so they all have the same forest); at the first edge they
// disagree on, the thresholds that reject it and those that join it go on as
// two passes from that edge, each with its own copy of the forest and of the
// kept edges. A pass of one threshold runs in leaf mode to the end, as a
// separate run would. Each threshold's forest therefore has, edge by edge, the
// components, roots and sizes its own run builds (parent pointers may differ
// by path halving, which changes no root), and so its segments are the same;
// the edges before the first disagreement (3-24 % of them on 640x480 and
// 320x240 mOSD and synthetic graphs) are visited once instead of once per
// threshold, and so are later ones shared by the groups a split leaves.
struct ThresholdRunner::Tree {
  const SortedGraph* graph = nullptr;
  std::optional<GridLayout> layout;
  int32_t min_size = 1;
  std::vector<float> kf;    // ascending
  std::vector<double> k;    // the jobs' thresholds, in the same order
  std::vector<size_t> out;  // their result slots
};

struct ThresholdRunner::Task {
  Tree* tree = nullptr;
  int lo = 0, hi = 0;  // the thresholds kf[lo..hi] of the tree
  size_t start = 0;    // the first edge still to visit
  size_t num_rejected = 0;
  std::unique_ptr<RunScratch> scratch;  // group mode when lo < hi
};

ThresholdRunner::ThresholdRunner() = default;

ThresholdRunner::~ThresholdRunner() {
  std::vector<std::unique_ptr<RunScratch>> free;
  for (Task& t : pending_) free.push_back(std::move(t.scratch));
  Pool().Give(std::move(free));
}

absl::Status ThresholdRunner::Add(const std::vector<ThresholdJob>& jobs,
                                  int num_threads) {
  if (num_threads < 0)
    return absl::InvalidArgumentError("num_threads: must be >= 0");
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
  }
  for (const ThresholdJob& j : jobs) {
    if (std::find(checked_.begin(), checked_.end(), j.graph) ==
        checked_.end()) {
      if (absl::Status s = CheckGraph(*j.graph, num_threads); !s.ok()) return s;
      checked_.push_back(j.graph);
    }
  }
  // One tree per (graph, minimum size), in order of first appearance.
  std::vector<Tree*> added;
  std::lock_guard<std::mutex> lock(mu_);
  const size_t first = results_.size();
  results_.resize(first + jobs.size());
  remaining_ += jobs.size();
  for (size_t i = 0; i < jobs.size(); ++i) {
    const ThresholdJob& j = jobs[i];
    Tree* tree = nullptr;
    for (Tree* t : added) {
      if (t->graph == j.graph && t->min_size == j.min_segment_size) tree = t;
    }
    if (tree == nullptr) {
      trees_.push_back(std::make_unique<Tree>());
      tree = trees_.back().get();
      tree->graph = j.graph;
      tree->layout = LayoutOf(*j.graph);
      tree->min_size = j.min_segment_size;
      added.push_back(tree);
    }
    tree->kf.push_back(static_cast<float>(j.k));
    tree->k.push_back(j.k);
    tree->out.push_back(first + i);
  }
  for (Tree* t : added) {
    // Ascending thresholds (stable: equal ones keep their order).
    std::vector<size_t> order(t->kf.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return t->kf[a] < t->kf[b]; });
    Tree sorted;
    for (size_t o : order) {
      sorted.kf.push_back(t->kf[o]);
      sorted.k.push_back(t->k[o]);
      sorted.out.push_back(t->out[o]);
    }
    t->kf = std::move(sorted.kf);
    t->k = std::move(sorted.k);
    t->out = std::move(sorted.out);
    Task root;
    root.tree = t;
    root.hi = static_cast<int>(t->kf.size()) - 1;
    pending_.push_back(std::move(root));
  }
  cv_.notify_all();
  return absl::OkStatus();
}

bool ThresholdRunner::TakeTask(Task& task, bool wait) {
  std::unique_lock<std::mutex> lock(mu_);
  if (wait)
    cv_.wait(lock, [&] { return !pending_.empty() || remaining_ == 0; });
  if (pending_.empty()) return false;
  task = std::move(pending_.back());
  pending_.pop_back();
  return true;
}

void ThresholdRunner::DropTask(Task task) {
  if (task.scratch != nullptr) Pool().Give(std::move(task.scratch));
  std::lock_guard<std::mutex> lock(mu_);
  remaining_ -= task.hi - task.lo + 1;
  if (remaining_ == 0) cv_.notify_all();
}

void ThresholdRunner::RunTask(Task task) {
  // A cancelled analysis (core/common/cancel.h) runs no more passes: its
  // results stay empty, and the caller's CheckCancel reports why.
  if (CancelRequested()) return DropTask(std::move(task));
  Tree& tree = *task.tree;
  const SortedGraph& graph = *tree.graph;
  const GridLayout* layout = Ptr(tree.layout);
  const size_t n = layout ? layout->size : graph.num_vertices;
  const size_t m = NumEdges(graph);
  if (task.scratch == nullptr) {
    // A tree's first pass.
    task.scratch = Pool().Take();
    if (task.lo == task.hi) {
      task.scratch->forest.Reset(n, tree.kf[task.lo]);
    } else {
      task.scratch->forest.ResetGroup(n, tree.kf[task.lo], tree.kf[task.hi]);
    }
  }
  RunScratch& scratch = *task.scratch;
  if (scratch.rejected.size() < m + 1) scratch.rejected.resize(m + 1);
  Forest& forest = scratch.forest;
  while (task.lo < task.hi) {
    if (CancelRequested()) return DropTask(std::move(task));
    const size_t i = ThresholdPass<true>(
        graph, layout, forest, task.start, tree.kf[task.lo], tree.kf[task.hi],
        tree.min_size, scratch.rejected.data(), task.num_rejected);
    if (i == m) break;
    // kf[lo] rejects edge i and kf[hi] joins it; the thresholds from the
    // first that joins it on go on as a new pending pass.
    const EdgeEnds e = EdgeAt(graph, layout, i);
    const uint32_t a = forest.FindGroup(e.u), b = forest.FindGroup(e.v);
    int split = task.lo + 1;
    while (split < task.hi && !forest.Joins(a, b, e.w, tree.kf[split])) ++split;
    Task joining;
    joining.tree = &tree;
    joining.lo = split;
    joining.hi = task.hi;
    joining.start = i;
    joining.num_rejected = task.num_rejected;
    joining.scratch = Pool().Take();
    RunScratch& copy = *joining.scratch;
    if (split == task.hi) {
      copy.forest.LeafFrom(forest, tree.kf[split]);
    } else {
      copy.forest.GroupFrom(forest, tree.kf[split], tree.kf[task.hi]);
    }
    if (copy.rejected.size() < m + 1) copy.rejected.resize(m + 1);
    std::copy_n(scratch.rejected.data(), task.num_rejected,
                copy.rejected.data());
    {
      std::lock_guard<std::mutex> lock(mu_);
      pending_.push_back(std::move(joining));
    }
    cv_.notify_one();
    task.hi = split - 1;
    task.start = i;
    if (task.lo == task.hi) {
      forest.LeafFrom(forest, tree.kf[task.lo]);
    } else {
      forest.GroupFrom(forest, tree.kf[task.lo], tree.kf[task.hi]);
    }
  }
  if (task.lo == task.hi) {
    ThresholdPass<false>(graph, layout, forest, task.start, tree.kf[task.lo],
                         tree.kf[task.lo], tree.min_size,
                         scratch.rejected.data(), task.num_rejected);
  } else {
    // The group decided every edge alike: one forest for all its thresholds.
    forest.LeafFrom(forest, tree.kf[task.lo]);
  }
  Segmentation seg =
      FinishRun(graph, layout, forest, scratch.rejected.data(),
                task.num_rejected, tree.min_size, tree.k[task.lo]);
  Pool().Give(std::move(task.scratch));
  std::vector<Segmentation> copies;
  for (int p = task.lo + 1; p <= task.hi; ++p) {
    copies.push_back(seg);
    copies.back().k = tree.k[p];
  }
  std::lock_guard<std::mutex> lock(mu_);
  results_[tree.out[task.lo]] = std::move(seg);
  for (int p = task.lo + 1; p <= task.hi; ++p)
    results_[tree.out[p]] = std::move(copies[p - task.lo - 1]);
  remaining_ -= task.hi - task.lo + 1;
  if (remaining_ == 0) cv_.notify_all();
}

void ThresholdRunner::RunWhile(const std::function<bool()>& keep_going) {
  Task task;
  while (keep_going() && TakeTask(task, /*wait=*/false))
    RunTask(std::move(task));
}

void ThresholdRunner::Finish(int num_threads) {
  size_t outputs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    outputs = remaining_;
  }
  if (outputs == 0) return;
  const int workers = WorkerCount(static_cast<int>(outputs), num_threads);
  ParallelFor(workers, workers, [&](int) {
    Task task;
    while (TakeTask(task, /*wait=*/true)) RunTask(std::move(task));
  });
}

std::vector<Segmentation> ThresholdRunner::TakeResults() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Segmentation> out = std::move(results_);
  results_.clear();
  return out;
}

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
  std::unique_ptr<RunScratch> scratch = Pool().Take();
  Segmentation seg = RunOne(graph, k, options.min_segment_size, *scratch);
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
  std::vector<ThresholdJob> jobs;
  for (double k : k_values)
    jobs.push_back({&graph, k, options.min_segment_size});
  return SegmentJobs(jobs, options.num_threads);
}

absl::StatusOr<std::vector<Segmentation>> SegmentJobs(
    const std::vector<ThresholdJob>& jobs, int num_threads) {
  ThresholdRunner runner;
  if (absl::Status s = runner.Add(jobs, num_threads); !s.ok()) return s;
  runner.Finish(num_threads);
  if (absl::Status s = CheckCancel("graph segmentation"); !s.ok()) return s;
  return runner.TakeResults();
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
