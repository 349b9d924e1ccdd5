#include "core/planes/internal/mean_shift.h"

#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

namespace discern::planes_internal {
namespace {

// A hash grid over the first three (scaled position) coordinates.
class Grid {
 public:
  Grid(const std::vector<Feature6>& items, float cell)
      : items_(items), inv_cell_(1.0f / cell) {
    cells_.reserve(items.size());
    for (size_t i = 0; i < items.size(); ++i)
      cells_[Key(Cell(items[i]))].push_back(static_cast<int>(i));
  }

  // Calls f(index) for every item in the 3x3x3 cells around `q`.
  template <typename F>
  void ForNeighbors(const Feature6& q, F&& f) const {
    const Eigen::Vector3i c = Cell(q);
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int i : it->second) f(i);
        }
      }
    }
  }

 private:
  Eigen::Vector3i Cell(const Feature6& q) const {
    return {static_cast<int>(std::floor(q[0] * inv_cell_)),
            static_cast<int>(std::floor(q[1] * inv_cell_)),
            static_cast<int>(std::floor(q[2] * inv_cell_))};
  }
  static uint64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(c.x()) & 0x1fffff)
            << 42) |
           (static_cast<uint64_t>(static_cast<uint32_t>(c.y()) & 0x1fffff)
            << 21) |
           (static_cast<uint64_t>(static_cast<uint32_t>(c.z()) & 0x1fffff));
  }

  const std::vector<Feature6>& items_;
  float inv_cell_;
  std::unordered_map<uint64_t, std::vector<int>> cells_;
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
  for (size_t s = 0; s < n; ++s) {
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
  // Merge modes closer than merge_distance, transitively (union-find over a
  // grid of the modes).
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const float merge2 = params.merge_distance * params.merge_distance;
  const Grid mode_grid(modes, std::max(params.merge_distance, 1e-3f));
  for (size_t s = 0; s < n; ++s) {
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
                                       float max_distance) {
  std::vector<int> out(queries.size(), -1);
  if (samples.empty()) return out;
  const Grid grid(samples, max_distance);
  const float max2 = max_distance * max_distance;
  for (size_t q = 0; q < queries.size(); ++q) {
    float best = max2;
    int best_i = -1;
    grid.ForNeighbors(queries[q], [&](int i) {
      const float d2 = (samples[i] - queries[q]).squaredNorm();
      if (d2 <= best) {
        best = d2;
        best_i = i;
      }
    });
    if (best_i >= 0) out[q] = cluster[best_i];
  }
  return out;
}

}  // namespace discern::planes_internal
