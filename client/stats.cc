#include "client/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace discern::client {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double position =
      std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(values.size() - 1, lo + 1);
  const double t = position - static_cast<double>(lo);
  return values[lo] + t * (values[hi] - values[lo]);
}

LatencySummary Summarize(const std::vector<double>& values_ms) {
  LatencySummary s;
  s.count = static_cast<int>(values_ms.size());
  if (values_ms.empty()) return s;
  s.mean_ms = std::accumulate(values_ms.begin(), values_ms.end(), 0.0) /
              values_ms.size();
  s.p50_ms = Percentile(values_ms, 0.50);
  s.p90_ms = Percentile(values_ms, 0.90);
  s.p95_ms = Percentile(values_ms, 0.95);
  s.p99_ms = Percentile(values_ms, 0.99);
  s.max_ms = *std::max_element(values_ms.begin(), values_ms.end());
  return s;
}

}  // namespace discern::client
