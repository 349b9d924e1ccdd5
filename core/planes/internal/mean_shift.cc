#include "core/planes/internal/mean_shift.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "core/common/cancel.h"
#include "core/planes/internal/key_index.h"
#include "core/planes/internal/parallel.h"

namespace discern::planes_internal {
namespace {

// A hash grid over the first three (scaled position) coordinates, with the
// items of each cell stored contiguously.
class Grid {
 public:
  Grid(const std::vector<Feature6>& items, float cell)
      : inv_cell_(1.0f / cell), index_(items.size() / 4 + 16) {
    std::vector<int> cell_of(items.size());
    for (size_t i = 0; i < items.size(); ++i) {
      cell_of[i] = index_.FindOrInsert(Key(Cell(items[i])));
    }
    start_.assign(index_.size() + 1, 0);
    for (int c : cell_of) ++start_[c + 1];
    for (size_t c = 0; c < index_.size(); ++c) start_[c + 1] += start_[c];
    order_.resize(items.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < items.size(); ++i) {
      order_[fill[cell_of[i]]++] = static_cast<int>(i);
    }
  }

  // Calls f(index) for every item in the cell of `q`.
  template <typename F>
  void ForCell(const Feature6& q, F&& f) const {
    Visit(Cell(q), f);
  }

  // Calls f(index) for every item in the 3x3x3 cells around `q`; with
  // `skip_centre`, not for those in q's own cell.
  template <typename F>
  void ForNeighbors(const Feature6& q, F&& f, bool skip_centre = false) const {
    const Eigen::Vector3i c = Cell(q);
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (skip_centre && dx == 0 && dy == 0 && dz == 0) continue;
          Visit(c + Eigen::Vector3i(dx, dy, dz), f);
        }
      }
    }
  }

 private:
  template <typename F>
  void Visit(const Eigen::Vector3i& c, F& f) const {
    const int id = index_.Find(Key(c));
    if (id < 0) return;
    for (int k = start_[id]; k < start_[id + 1]; ++k) f(order_[k]);
  }
  Eigen::Vector3i Cell(const Feature6& q) const {
    return {static_cast<int>(std::floor(q[0] * inv_cell_)),
            static_cast<int>(std::floor(q[1] * inv_cell_)),
            static_cast<int>(std::floor(q[2] * inv_cell_))};
  }
  static uint64_t Key(const Eigen::Vector3i& c) {
    return CellKey(c.x(), c.y(), c.z());
  }

  float inv_cell_;
  KeyIndex index_;
  std::vector<int> start_;  // per cell id, into order_
  std::vector<int> order_;  // item indices grouped by cell
};

int Find(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

MeanShiftResult MeanShift(const std::vector<Feature6>& samples,
                          const MeanShiftParams& params) {
  MeanShiftResult result;
  const size_t n = samples.size();
  if (n == 0) return result;
  const Grid grid(samples, params.cutoff);
  const float cutoff2 = params.cutoff * params.cutoff;
  const float conv2 = params.convergence * params.convergence;
  std::vector<Feature6> modes(n);
  ParallelFor(static_cast<int>(n), params.threads, 64, [&](int begin, int end) {
    for (int s = begin; s < end; ++s) {
      // A cancelled analysis stops shifting (the modes left are the samples
      // themselves); the caller's CheckCancel reports it.
      if (s % 16 == 0 && CancelRequested()) {
        for (int r = s; r < end; ++r) modes[r] = samples[r];
        break;
      }
      Feature6 y = samples[s];
      for (int it = 0; it < params.max_iterations; ++it) {
        Feature6 sum = Feature6::Zero();
        float wsum = 0.0f;
        grid.ForNeighbors(y, [&](int i) {
          const float d2 = (samples[i] - y).squaredNorm();
          if (d2 > cutoff2) return;
          const float w = std::exp(-0.5f * d2);
          sum += w * samples[i];
          wsum += w;
        });
        if (!(wsum > 0.0f)) break;
        const Feature6 next = sum / wsum;
        const float shift2 = (next - y).squaredNorm();
        y = next;
        if (shift2 < conv2) break;
      }
      modes[s] = y;
    }
  });
  // Merge modes closer than merge_distance, transitively (union-find over a
  // grid of the modes).
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const float merge2 = params.merge_distance * params.merge_distance;
  const Grid mode_grid(modes, std::max(params.merge_distance, 1e-3f));
  for (size_t s = 0; s < n; ++s) {
    // Modes that converged together share a cell: up to n^2 tests.
    if (s % 64 == 0 && CancelRequested()) break;
    mode_grid.ForNeighbors(modes[s], [&](int i) {
      if (static_cast<size_t>(i) <= s ||
          (modes[i] - modes[s]).squaredNorm() > merge2)
        return;
      const int a = Find(parent, static_cast<int>(s)), b = Find(parent, i);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    });
  }
  std::vector<int> id(n, -1);
  result.cluster.resize(n);
  for (size_t s = 0; s < n; ++s) {
    const int root = Find(parent, static_cast<int>(s));
    if (id[root] < 0) {
      id[root] = result.count++;
      result.modes.push_back(modes[root]);
    }
    result.cluster[s] = id[root];
  }
  return result;
}

std::vector<int> AssignToNearestSample(const std::vector<Feature6>& samples,
                                       const std::vector<int>& cluster,
                                       const std::vector<Feature6>& queries,
                                       float max_distance, int threads) {
  std::vector<int> out(queries.size(), -1);
  if (samples.empty()) return out;
  const Grid grid(samples, max_distance);
  const float max2 = max_distance * max_distance;
  // A sample in the query's own cell within half the radius is taken
  // at once (a near neighbour, good enough for labelling); otherwise the
  // nearest in the 27 cells around it.
  const float near2 = max2 / 4.0f;
  ParallelFor(static_cast<int>(queries.size()), threads, 2048,
              [&](int begin, int end) {
                for (int q = begin; q < end; ++q) {
                  if (q % 256 == 0 && CancelRequested()) break;
                  float best = max2;
                  int best_i = -1;
                  const auto visit = [&](int i) {
                    const float d2 = (samples[i] - queries[q]).squaredNorm();
                    if (d2 <= best) {
                      best = d2;
                      best_i = i;
                    }
                  };
                  grid.ForCell(queries[q], visit);
                  if (best > near2)
                    grid.ForNeighbors(queries[q], visit, /*skip_centre=*/true);
                  if (best_i >= 0) out[q] = cluster[best_i];
                }
              });
  return out;
}

}  // namespace discern::planes_internal
