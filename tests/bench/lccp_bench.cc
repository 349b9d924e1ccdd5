// PCL's LCCP (supervoxels + LCCPSegmentation, tests/bench/lccp_baseline.h,
// the parameters of PCL's RGB-D example) against DiscoverStructures at 1 and 2
// threads, in one process on the same 640x480 frames as structure_bench's
// BM_Structure_*: the three synthetic bench frames (seeds 1-3) and every
// ninth mOSD learn scene (DISCERN_DATA_DIR; skipped without it). PCL's LCCP
// is single-threaded. LCCP's time is supervoxels and LCCP on the frame's
// points already in a PCL cloud (built once per frame, outside the timing);
// DiscoverStructures' is the whole call from the frame. Counters: median
// wall and process-CPU milliseconds over the iterations; at the end, the
// ratios LCCP / DiscoverStructures of the medians.
//
//   DISCERN_DATA_DIR=../shared/data build/tests/bench/lccp_bench
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/eval/dataset_evaluation.h"
#include "core/structure/structure.h"
#include "tests/bench/bench_frames.h"
#include "tests/bench/bench_timing.h"
#include "tests/bench/console_format.h"
#include "tests/bench/lccp_baseline.h"
#include "tests/bench/memory_policy.h"

namespace {

using namespace discern;

const std::vector<RgbdFrame>& MosdFrames() {
  static const std::vector<RgbdFrame>* frames =
      new std::vector<RgbdFrame>(bench::MosdLearnFrames(9));
  return *frames;
}

// The LCCP inputs of a frame set, prepared once.
const std::vector<bench::LccpInput>& LccpInputs(bool mosd) {
  static std::map<bool, std::vector<bench::LccpInput>>* inputs =
      new std::map<bool, std::vector<bench::LccpInput>>;
  auto it = inputs->find(mosd);
  if (it != inputs->end()) return it->second;
  std::vector<bench::LccpInput>& v = (*inputs)[mosd];
  for (const RgbdFrame& f :
       mosd ? MosdFrames() : bench::SyntheticBenchFrames()) {
    absl::StatusOr<bench::LccpInput> in = bench::PrepareLccpInput(f);
    if (in.ok()) v.push_back(std::move(*in));
  }
  return v;
}

void Record(benchmark::State& state, const std::vector<double>& wall,
            const std::vector<double>& cpu) {
  state.counters["median_wall_ms"] = eval::MedianMs(wall);
  state.counters["median_cpu_ms"] = eval::MedianMs(cpu);
}

void RunLccpBench(benchmark::State& state, bool mosd) {
  const std::vector<bench::LccpInput>& inputs = LccpInputs(mosd);
  if (inputs.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  std::vector<double> wall, cpu;
  size_t i = 0, segments = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = bench::ProcessCpuMs();
    absl::StatusOr<std::vector<uint32_t>> labels =
        bench::RunLccp(inputs[i++ % inputs.size()]);
    cpu.push_back(bench::ProcessCpuMs() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(
                       std::chrono::steady_clock::now() - t0)
                       .count());
    if (!labels.ok()) {
      state.SkipWithError(std::string(labels.status().message()).c_str());
      return;
    }
    segments += *std::max_element(labels->begin(), labels->end());
    benchmark::DoNotOptimize(labels->data());
  }
  Record(state, wall, cpu);
  state.counters["segments"] = static_cast<double>(segments) / i;
}

void RunDiscern(benchmark::State& state, bool mosd) {
  const std::vector<RgbdFrame>& frames =
      mosd ? MosdFrames() : bench::SyntheticBenchFrames();
  if (frames.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  structure::StructureOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  std::vector<double> wall, cpu;
  size_t i = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = bench::ProcessCpuMs();
    absl::StatusOr<structure::StructureResult> r =
        structure::DiscoverStructures(frames[i++ % frames.size()], options);
    cpu.push_back(bench::ProcessCpuMs() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(
                       std::chrono::steady_clock::now() - t0)
                       .count());
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(r->structures.data());
  }
  Record(state, wall, cpu);
}

void BM_Lccp_Synthetic(benchmark::State& state) { RunLccpBench(state, false); }
void BM_Lccp_Mosd(benchmark::State& state) { RunLccpBench(state, true); }
void BM_Discern_Synthetic(benchmark::State& state) { RunDiscern(state, false); }
void BM_Discern_Mosd(benchmark::State& state) { RunDiscern(state, true); }
BENCHMARK(BM_Lccp_Synthetic)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Discern_Synthetic)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Lccp_Mosd)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Discern_Mosd)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Per benchmark ("BM_Lccp_Mosd", "BM_Discern_Mosd/1", ...): the median wall
// and CPU counters of each repetition, and of the median aggregate when
// only aggregates are reported. The benchmark functions themselves also run
// to estimate iteration counts, so the reported runs are the ones to read.
std::map<std::string, std::vector<std::pair<double, double>>> g_reps;
std::map<std::string, std::pair<double, double>> g_median;

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  using benchmark::ConsoleReporter::ConsoleReporter;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.error_occurred || !r.counters.count("median_wall_ms") ||
          !r.counters.count("median_cpu_ms")) {
        continue;
      }
      std::string key = r.run_name.function_name;
      if (!r.run_name.args.empty()) key += "/" + r.run_name.args;
      const std::pair<double, double> v = {r.counters.at("median_wall_ms"),
                                           r.counters.at("median_cpu_ms")};
      if (r.run_type == Run::RT_Iteration) {
        g_reps[key].push_back(v);
      } else if (r.aggregate_name == "median") {
        g_median[key] = v;
      }
    }
    benchmark::ConsoleReporter::ReportRuns(runs);
  }
};

// The median over the repetitions of the per-repetition medians; false when
// the benchmark did not run.
bool Overall(const std::string& key, std::pair<double, double>& out) {
  if (auto m = g_median.find(key); m != g_median.end()) {
    out = m->second;
    return true;
  }
  auto reps = g_reps.find(key);
  if (reps == g_reps.end() || reps->second.empty()) return false;
  std::vector<double> w, c;
  for (const auto& [wall, cpu] : reps->second) {
    w.push_back(wall);
    c.push_back(cpu);
  }
  out = {eval::MedianMs(w), eval::MedianMs(c)};
  return true;
}

void PrintRatios() {
  for (const char* set : {"Synthetic", "Mosd"}) {
    std::pair<double, double> lccp, ours;
    if (!Overall(std::string("BM_Lccp_") + set, lccp)) continue;
    for (const char* t : {"1", "2"}) {
      if (!Overall(std::string("BM_Discern_") + set + "/" + t, ours)) continue;
      std::printf(
          "%s: LCCP (1 thread) wall %.1f ms, CPU %.1f ms; DiscoverStructures "
          "(%s thread(s)) wall %.1f ms, CPU %.1f ms; LCCP / discern: wall "
          "%.2fx, CPU %.2fx\n",
          set, lccp.first, lccp.second, t, ours.first, ours.second,
          lccp.first / ours.first, lccp.second / ours.second);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  // The service's freed-memory policy (tests/bench/memory_policy.h), as in
  // structure_bench, so DiscoverStructures' figures are the service's.
  if (int rc = discern::bench::ApplyServerMemoryPolicy(argc, argv)) return rc;
  // The console output goes through RatioReporter (to collect the
  // repetitions); another --benchmark_format gets its own reporter and no
  // ratios.
  const bool console = discern::bench::ConsoleFormatRequested(argc, argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (console) {
    RatioReporter reporter(isatty(fileno(stdout))
                               ? benchmark::ConsoleReporter::OO_Color
                               : benchmark::ConsoleReporter::OO_None);
    benchmark::RunSpecifiedBenchmarks(&reporter);
    PrintRatios();
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  return 0;
}
