// Structure discovery benchmarks (docs/structure-discovery.md has the figures):
// end to end and per stage on synthetic 640x480 frames and on mOSD learn scenes
// (DISCERN_DATA_DIR; skipped without it), and the ten image thresholds k
// = 50..500 of Felzenszwalb-Huttenlocher with the shared sorted edge list
// against OpenCV's ximgproc GraphSegmentation on the same frames (same sigma
// 0.5, min size 50, full resolution).
//
//   structure_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/io/mosd.h"
#include "core/segmentation/graph_segmentation.h"
#include "core/segmentation/image_graph.h"
#include "core/structure/structure.h"
#include "core/synth/scene_generator.h"
#include "opencv2/core.hpp"
#include "opencv2/ximgproc/segmentation.hpp"

namespace {

using namespace discern;

const std::vector<RgbdFrame>& SyntheticFrames() {
  static const std::vector<RgbdFrame>* frames = [] {
    auto* v = new std::vector<RgbdFrame>;
    for (uint64_t seed : {1, 2, 3})
      v->push_back(synth::GenerateScene({.seed = seed})->frame);
    return v;
  }();
  return *frames;
}

// Five learn scenes, one every nine, spread over the four categories.
const std::vector<RgbdFrame>& MosdFrames() {
  static const std::vector<RgbdFrame>* frames = [] {
    auto* v = new std::vector<RgbdFrame>;
    const char* dir = std::getenv("DISCERN_DATA_DIR");
    if (dir == nullptr) return v;
    const std::vector<std::string> paths =
        io::ListMosdScenes(std::string(dir) + "/mosd/learn");
    for (size_t i = 0; i < paths.size(); i += 9) {
      absl::StatusOr<io::MosdScene> s = io::ReadMosdScene(paths[i]);
      if (s.ok()) v->push_back(s->frame);
    }
    return v;
  }();
  return *frames;
}

void RunStructure(benchmark::State& state,
                  const std::vector<RgbdFrame>& frames) {
  if (frames.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  structure::StructureOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  std::map<std::string, double> stage_ms;
  size_t i = 0;
  int64_t runs = 0;
  for (auto _ : state) {
    absl::StatusOr<structure::StructureResult> r =
        structure::DiscoverStructures(frames[i++ % frames.size()], options);
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    for (const StageTiming& t : r->timings) stage_ms[t.stage] += t.ms;
    ++runs;
    benchmark::DoNotOptimize(r->structures.data());
  }
  for (const auto& [stage, ms] : stage_ms)
    state.counters[stage + "_ms"] = ms / std::max<int64_t>(1, runs);
}

void BM_Structure_Synthetic(benchmark::State& state) {
  RunStructure(state, SyntheticFrames());
}
void BM_Structure_Mosd(benchmark::State& state) {
  RunStructure(state, MosdFrames());
}
BENCHMARK(BM_Structure_Synthetic)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Structure_Mosd)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The frames the FH comparison runs on: mOSD when present, else synthetic.
const std::vector<RgbdFrame>& FhFrames() {
  return MosdFrames().empty() ? SyntheticFrames() : MosdFrames();
}

double g_shared_ms = 0.0, g_opencv_ms = 0.0;

// Ten thresholds, one graph and one sorted edge list, one thread (like
// OpenCV's).
void BM_Fh10_SharedEdgeList(benchmark::State& state) {
  const std::vector<double> ks = segmentation::ThresholdRange(50, 500, 50);
  size_t i = 0;
  double total = 0.0;
  int64_t n = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const RgbdFrame& f = FhFrames()[i++ % FhFrames().size()];
    absl::StatusOr<segmentation::SortedGraph> g =
        segmentation::BuildImageGraph(ColorAsRgb(f));
    absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
        segmentation::SegmentThresholds(
            *g, ks, {.min_segment_size = 50, .num_threads = 1});
    benchmark::DoNotOptimize(segs->data());
    total += std::chrono::duration<double, std::milli>(
                 std::chrono::steady_clock::now() - t0)
                 .count();
    ++n;
  }
  g_shared_ms = total / std::max<int64_t>(1, n);
}
BENCHMARK(BM_Fh10_SharedEdgeList)->Unit(benchmark::kMillisecond)->UseRealTime();

// OpenCV's GraphSegmentation, once per threshold (it builds and sorts its graph
// every time).
void BM_Fh10_OpenCvGraphSegmentation(benchmark::State& state) {
  size_t i = 0;
  double total = 0.0;
  int64_t n = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat img = ColorAsRgb(FhFrames()[i++ % FhFrames().size()]);
    for (double k : segmentation::ThresholdRange(50, 500, 50)) {
      cv::Ptr<cv::ximgproc::segmentation::GraphSegmentation> gs =
          cv::ximgproc::segmentation::createGraphSegmentation(
              0.5, static_cast<float>(k), 50);
      cv::Mat labels;
      gs->processImage(img, labels);
      benchmark::DoNotOptimize(labels.data);
    }
    total += std::chrono::duration<double, std::milli>(
                 std::chrono::steady_clock::now() - t0)
                 .count();
    ++n;
  }
  g_opencv_ms = total / std::max<int64_t>(1, n);
}
BENCHMARK(BM_Fh10_OpenCvGraphSegmentation)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  if (g_shared_ms > 0.0 && g_opencv_ms > 0.0) {
    std::printf(
        "FH, ten image thresholds, full resolution: shared edge list %.1f ms, "
        "OpenCV ximgproc %.1f ms, "
        "ratio %.1fx\n",
        g_shared_ms, g_opencv_ms, g_opencv_ms / g_shared_ms);
  }
  benchmark::Shutdown();
  return 0;
}
