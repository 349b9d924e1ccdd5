// File: tests/bench/median_counters_reporter.h
//
// The console reporter of the benchmarks that print ratios after the run
// (structure_bench's FH against OpenCV, lccp_bench's LCCP against
// DiscoverStructures): it reports as Google Benchmark's console reporter does
// and keeps, per "function/args", the median_wall_ms and median_cpu_ms
// counters (the medians over one repetition's iterations, bench_timing.h) of
// every reported repetition, and of the median aggregate when only aggregates
// are reported. The iteration-count estimation runs are not reported, so they
// do not count.
//
//   MedianCountersReporter reporter("BM_Fh10_");
//   benchmark::RunSpecifiedBenchmarks(&reporter);
//   const MedianCountersReporter::Medians m = reporter.Of("BM_Fh10_X/2");

#ifndef DISCERN_TESTS_BENCH_MEDIAN_COUNTERS_REPORTER_H_
#define DISCERN_TESTS_BENCH_MEDIAN_COUNTERS_REPORTER_H_

#include <unistd.h>

#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/eval/dataset_evaluation.h"

namespace discern::bench {

class MedianCountersReporter : public benchmark::ConsoleReporter {
 public:
  // Keeps the runs whose function name starts with `prefix` ("" all).
  explicit MedianCountersReporter(std::string prefix = "")
      : benchmark::ConsoleReporter(isatty(fileno(stdout)) ? OO_Color : OO_None),
        prefix_(std::move(prefix)) {}

  struct Medians {
    double wall_ms = 0.0;
    double cpu_ms = 0.0;
    size_t repetitions = 0;  // 0: the benchmark did not run
  };

  // The median over the repetitions of the per-repetition medians (Google
  // Benchmark's median aggregate when it reported one).
  Medians Of(const std::string& key) const {
    const auto reps = reps_.find(key);
    const size_t n = reps == reps_.end() ? 0 : reps->second.size();
    if (const auto m = median_.find(key); m != median_.end()) return m->second;
    if (n == 0) return {};
    std::vector<double> wall, cpu;
    for (const auto& [w, c] : reps->second) {
      wall.push_back(w);
      cpu.push_back(c);
    }
    return {eval::MedianMs(wall), eval::MedianMs(cpu), n};
  }

  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const std::string& f = r.run_name.function_name;
      if (f.rfind(prefix_, 0) != 0 || r.error_occurred ||
          !r.counters.count("median_wall_ms") ||
          !r.counters.count("median_cpu_ms"))
        continue;
      std::string key = f;
      if (!r.run_name.args.empty()) key += "/" + r.run_name.args;
      const double wall = r.counters.at("median_wall_ms");
      const double cpu = r.counters.at("median_cpu_ms");
      if (r.run_type == Run::RT_Iteration) {
        reps_[key].emplace_back(wall, cpu);
      } else if (r.aggregate_name == "median") {
        median_[key] = {wall, cpu, static_cast<size_t>(r.repetitions)};
      }
    }
    benchmark::ConsoleReporter::ReportRuns(runs);
  }

 private:
  std::string prefix_;
  std::map<std::string, std::vector<std::pair<double, double>>> reps_;
  std::map<std::string, Medians> median_;
};

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_MEDIAN_COUNTERS_REPORTER_H_
