// Median times of the two plane pipelines on 640x480 frames: a synthetic
// registered-Kinect tabletop scene, and (when DISCERN_DATA_DIR holds the data)
// the mOSD learn scenes 0, 20 and 40. Run:
//   build/tests/bench/planes_bench --benchmark_repetitions=9
//   --benchmark_report_aggregates_only=true

#include <cstdlib>
#include <filesystem>
#include <string>

#include "benchmark/benchmark.h"
#include "core/io/mosd.h"
#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#include "core/synth/scene_generator.h"

namespace discern::planes {
namespace {

const RgbdFrame* SyntheticFrame() {
  static const RgbdFrame* frame = [] {
    absl::StatusOr<synth::SyntheticScene> scene =
        synth::GenerateScene({.seed = 3});
    return scene.ok() ? new RgbdFrame(scene->frame) : nullptr;
  }();
  return frame;
}

const RgbdFrame* MosdFrame(int index) {
  const char* dir = std::getenv("DISCERN_DATA_DIR");
  if (dir == nullptr) return nullptr;
  const std::string path =
      std::string(dir) + "/mosd/learn/learn" + std::to_string(index) + ".pcd";
  if (!std::filesystem::exists(path)) return nullptr;
  absl::StatusOr<io::MosdScene> scene = io::ReadMosdScene(path);
  return scene.ok() ? new RgbdFrame(scene->frame) : nullptr;
}

const RgbdFrame* Frame(int which) {
  static const RgbdFrame* mosd[3] = {MosdFrame(0), MosdFrame(20),
                                     MosdFrame(40)};
  return which == 0 ? SyntheticFrame() : mosd[which - 1];
}

const char* kNames[] = {"synthetic", "mosd_learn0", "mosd_learn20",
                        "mosd_learn40"};

template <typename Segment>
void Run(benchmark::State& state, Segment segment) {
  const RgbdFrame* frame = Frame(static_cast<int>(state.range(0)));
  if (frame == nullptr) {
    state.SkipWithError(
        "frame unavailable (set DISCERN_DATA_DIR for the mOSD frames)");
    return;
  }
  state.SetLabel(kNames[state.range(0)]);
  size_t clusters = 0;
  for (auto _ : state) {
    absl::StatusOr<PlaneSegmentation> seg = segment(*frame);
    if (!seg.ok()) {
      state.SkipWithError(std::string(seg.status().message()).c_str());
      return;
    }
    clusters = seg->clusters.size();
    benchmark::DoNotOptimize(seg->labels.data);
  }
  state.counters["clusters"] = static_cast<double>(clusters);
}

void BM_HoughMeanShift(benchmark::State& state) {
  Run(state, [](const RgbdFrame& f) { return SegmentHoughMeanShift(f); });
}
void BM_Tabletop(benchmark::State& state) {
  Run(state, [](const RgbdFrame& f) { return SegmentTabletop(f); });
}
BENCHMARK(BM_HoughMeanShift)
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();
BENCHMARK(BM_Tabletop)
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace discern::planes

BENCHMARK_MAIN();
