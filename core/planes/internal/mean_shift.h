// File: core/planes/internal/mean_shift.h
//
// Mean-shift clustering (the second paper's Eq. 2, Gaussian kernel) in a joint
// space of position and colour: every feature is (x, y, z) / spatial bandwidth
// and (L, a, b) / colour bandwidth, so the kernel is exp(-|u - v|^2 / 2) in the
// scaled space. Each sample climbs to a mode of the density; modes closer than
// `merge_distance` (in bandwidths) are merged transitively; the number of
// clusters is found automatically. Neighbours come from a uniform grid over the
// scaled positions, truncated at `cutoff` bandwidths.

#ifndef DISCERN_CORE_PLANES_INTERNAL_MEAN_SHIFT_H_
#define DISCERN_CORE_PLANES_INTERNAL_MEAN_SHIFT_H_

#include <vector>

#include "Eigen/Core"

namespace discern::planes_internal {

using Feature6 =
    Eigen::Matrix<float, 6, 1>;  // scaled position (3) and colour (3)

struct MeanShiftParams {
  float cutoff = 2.5f;        // kernel support in bandwidths (grid cell size)
  int max_iterations = 20;    // per sample
  float convergence = 0.01f;  // stop when the shift is below this (bandwidths)
  // Modes closer than this (bandwidths) are one cluster.
  float merge_distance = 0.5f;
  // Worker threads (0 = the hardware's count); the result does not depend on
  // it.
  int threads = 0;
};

struct MeanShiftResult {
  std::vector<int> cluster;     // per sample, in [0, count)
  std::vector<Feature6> modes;  // per cluster: the mode of its first sample
  int count = 0;
};

MeanShiftResult MeanShift(const std::vector<Feature6>& samples,
                          const MeanShiftParams& params);

// For each query, the cluster of its nearest sample in the scaled space, or -1
// when no sample is within `max_distance` bandwidths.
std::vector<int> AssignToNearestSample(const std::vector<Feature6>& samples,
                                       const std::vector<int>& cluster,
                                       const std::vector<Feature6>& queries,
                                       float max_distance, int threads = 0);

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_MEAN_SHIFT_H_
