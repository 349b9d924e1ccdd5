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

#include <algorithm>
#include <cstdio>
#include <cstring>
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
#include "tests/bench/median_counters_reporter.h"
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

void RunLccpBench(benchmark::State& state, bool mosd) {
  const std::vector<bench::LccpInput>& inputs = LccpInputs(mosd);
  if (inputs.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  std::vector<double> wall, cpu;
  size_t i = 0, segments = 0;
  for (auto _ : state) {
    absl::StatusOr<std::vector<uint32_t>> labels;
    bench::TimeCall(wall, cpu, [&] {
      labels = bench::RunLccp(inputs[i++ % inputs.size()]);
    });
    if (!labels.ok()) {
      state.SkipWithError(std::string(labels.status().message()).c_str());
      return;
    }
    segments += *std::max_element(labels->begin(), labels->end());
    benchmark::DoNotOptimize(labels->data());
  }
  bench::RecordMedians(state, wall, cpu);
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
    absl::StatusOr<structure::StructureResult> r;
    bench::TimeCall(wall, cpu, [&] {
      r = structure::DiscoverStructures(frames[i++ % frames.size()], options);
    });
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(r->structures.data());
  }
  bench::RecordMedians(state, wall, cpu);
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

// For each frame set and thread count: the median over the repetitions of
// each benchmark's per-repetition medians, and their ratios.
void PrintRatios(const bench::MedianCountersReporter& reporter) {
  for (const char* set : {"Synthetic", "Mosd"}) {
    const auto lccp = reporter.Of(std::string("BM_Lccp_") + set);
    if (lccp.repetitions == 0) continue;
    for (const char* t : {"1", "2"}) {
      const auto ours = reporter.Of(std::string("BM_Discern_") + set + "/" + t);
      if (ours.repetitions == 0) continue;
      std::printf(
          "%s: LCCP (1 thread) wall %.1f ms, CPU %.1f ms; DiscoverStructures "
          "(%s thread(s)) wall %.1f ms, CPU %.1f ms; LCCP / discern: wall "
          "%.2fx, CPU %.2fx\n",
          set, lccp.wall_ms, lccp.cpu_ms, t, ours.wall_ms, ours.cpu_ms,
          lccp.wall_ms / ours.wall_ms, lccp.cpu_ms / ours.cpu_ms);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  // The service's freed-memory policy (tests/bench/memory_policy.h), as in
  // structure_bench, so DiscoverStructures' figures are the service's.
  if (int rc = discern::bench::ApplyServerMemoryPolicy(argc, argv)) return rc;
  // The console output goes through MedianCountersReporter (to collect the
  // repetitions); another --benchmark_format gets its own reporter and no
  // ratios.
  const bool console = discern::bench::ConsoleFormatRequested(argc, argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (console) {
    discern::bench::MedianCountersReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    PrintRatios(reporter);
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  return 0;
}
