// File: client/stats.h
//
// Latency statistics for the client's summaries: percentiles with linear
// interpolation between order statistics (numpy's default), so that p50 of {1,
// 2, 3, 4} is 2.5.
//
//   LatencySummary s = Summarize(latencies_ms);   // s.p50_ms, s.p95_ms,
//   s.p99_ms, s.max_ms

#ifndef DISCERN_CLIENT_STATS_H_
#define DISCERN_CLIENT_STATS_H_

#include <vector>

namespace discern::client {

// The q-quantile (q in [0, 1], clamped) of `values`; 0 for an empty set.
double Percentile(std::vector<double> values, double q);

struct LatencySummary {
  int count = 0;
  double mean_ms = 0.0;
  double p50_ms = 0.0;
  double p90_ms = 0.0;
  double p95_ms = 0.0;
  double p99_ms = 0.0;
  double max_ms = 0.0;
};

LatencySummary Summarize(const std::vector<double>& values_ms);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_STATS_H_
