// Roles and the object segmentation (core/objects), per 640x480 frame:
//   BM_Objects_*            SegmentObjects alone on the frame's structure
//                           discovery result (computed once), with the
//                           sub-stage medians as counters; split:0 is the
//                           same without the cut of parts at depth jumps
//                           (split_jump 0), the reference for its cost;
//   BM_ObjectsColour_*      the same with the opt-in colour regions
//                           (color_split_k 2000), for their cost;
//   BM_Structure_* and      structure discovery alone and followed by
//   BM_StructureObjects_*   SegmentObjects, in the same process, so that the
//                           difference of their medians is the added cost per
//                           frame (the pipeline runs the two back to back).
// On mOSD learn scenes (DISCERN_DATA_DIR; skipped without it), synthetic
// frames and synthetic clutter (BM_Objects_Clutter).
// With discern-server's freed-memory policy (tests/bench/memory_policy.h).
//
//   objects_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
//   objects_bench --digest   # digest of SegmentObjects' results, 1 vs 2
//   threads

#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/eval/dataset_evaluation.h"
#include "core/objects/object_segmentation.h"
#include "core/structure/structure.h"
#include "core/synth/clutter_generator.h"
#include "tests/bench/bench_frames.h"
#include "tests/bench/digest.h"
#include "tests/bench/memory_policy.h"

namespace {

using namespace discern;

struct Item {
  RgbdFrame frame;
  structure::StructureResult result;
};

std::vector<Item> Prepare(std::vector<RgbdFrame> frames) {
  std::vector<Item> out;
  for (RgbdFrame& f : frames) {
    absl::StatusOr<structure::StructureResult> r =
        structure::DiscoverStructures(f);
    if (r.ok()) out.push_back({std::move(f), *std::move(r)});
  }
  return out;
}

const std::vector<Item>& Synthetic() {
  static const std::vector<Item>* items =
      new std::vector<Item>(Prepare(bench::SyntheticBenchFrames()));
  return *items;
}

// Synthetic clutter scenes of seeds 1, 2, 3 (8-20 objects, touching,
// stacked, on a second surface; docs/synthetic-scenes.md).
const std::vector<Item>& Clutter() {
  static const std::vector<Item>* items = [] {
    std::vector<RgbdFrame> frames;
    for (uint64_t seed : {1, 2, 3})
      frames.push_back(synth::GenerateClutterScene({.seed = seed})->frame);
    return new std::vector<Item>(Prepare(std::move(frames)));
  }();
  return *items;
}

// Five learn scenes, one every nine, over the four categories (as
// structure_bench).
const std::vector<Item>& Mosd() {
  static const std::vector<Item>* items =
      new std::vector<Item>(Prepare(bench::MosdLearnFrames(9)));
  return *items;
}

void RunObjects(benchmark::State& state, const std::vector<Item>& items,
                double color_split_k = 0.0) {
  if (items.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  objects::ObjectOptions options;
  if (state.range(0) == 0) options.split_jump = 0.0;
  options.color_split_k = color_split_k;
  std::map<std::string, std::vector<double>> stage_ms;
  size_t i = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const Item& item = items[i++ % items.size()];
    std::vector<Structure> structures = item.result.structures;
    state.ResumeTiming();
    absl::StatusOr<objects::ObjectSegmentation> seg = objects::SegmentObjects(
        item.frame, std::move(structures), item.result.scene_labels, options);
    if (!seg.ok()) {
      state.SkipWithError(std::string(seg.status().message()).c_str());
      return;
    }
    for (const StageTiming& t : seg->timings) stage_ms[t.stage].push_back(t.ms);
    benchmark::DoNotOptimize(seg->object_count);
  }
  for (auto& [stage, ms] : stage_ms)
    state.counters[stage + "_ms"] = eval::MedianMs(ms);
}

void RunStructure(benchmark::State& state, const std::vector<Item>& items,
                  bool with_objects) {
  if (items.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  structure::StructureOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  size_t i = 0;
  for (auto _ : state) {
    const Item& item = items[i++ % items.size()];
    absl::StatusOr<structure::StructureResult> r =
        structure::DiscoverStructures(item.frame, options);
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    if (with_objects) {
      absl::StatusOr<objects::ObjectSegmentation> seg = objects::SegmentObjects(
          item.frame, std::move(r->structures), r->scene_labels);
      if (!seg.ok()) {
        state.SkipWithError(std::string(seg.status().message()).c_str());
        return;
      }
      benchmark::DoNotOptimize(seg->object_count);
    }
    benchmark::DoNotOptimize(r->structures.data());
  }
}

void BM_Objects_Mosd(benchmark::State& s) { RunObjects(s, Mosd()); }
void BM_Objects_Synthetic(benchmark::State& s) { RunObjects(s, Synthetic()); }
void BM_Objects_Clutter(benchmark::State& s) { RunObjects(s, Clutter()); }
// The same with the opt-in colour regions (color_split_k 2000).
void BM_ObjectsColour_Mosd(benchmark::State& s) {
  RunObjects(s, Mosd(), 2000.0);
}
void BM_ObjectsColour_Clutter(benchmark::State& s) {
  RunObjects(s, Clutter(), 2000.0);
}
void BM_Structure_Mosd(benchmark::State& s) { RunStructure(s, Mosd(), false); }
void BM_StructureObjects_Mosd(benchmark::State& s) {
  RunStructure(s, Mosd(), true);
}
void BM_Structure_Synthetic(benchmark::State& s) {
  RunStructure(s, Synthetic(), false);
}
void BM_StructureObjects_Synthetic(benchmark::State& s) {
  RunStructure(s, Synthetic(), true);
}

BENCHMARK(BM_Objects_Mosd)
    ->ArgName("split")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Objects_Synthetic)
    ->ArgName("split")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Objects_Clutter)
    ->ArgName("split")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ObjectsColour_Mosd)
    ->ArgName("split")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ObjectsColour_Clutter)
    ->ArgName("split")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Structure_Mosd)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_StructureObjects_Mosd)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Structure_Synthetic)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_StructureObjects_Synthetic)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// FNV-1a over everything SegmentObjects returns but the timings: every
// structure (objects first) with its role, the object count, the object and
// scene label images and the support surface.
uint64_t DigestOf(const objects::ObjectSegmentation& seg) {
  bench::Fnv1a d;
  d.Int(seg.object_count);
  d.Int(static_cast<int64_t>(seg.structures.size()));
  for (const Structure& s : seg.structures) {
    bench::HashStructure(d, s);
    d.Int(static_cast<int>(s.role));
  }
  d.Mat32(seg.object_labels);
  d.Mat32(seg.labels);
  d.Int(seg.support.found);
  d.Bytes(seg.support.plane.data(), sizeof(float) * 4);
  d.Int(seg.support.inlier_cells);
  return d.h;
}

// objects_bench --digest: the digest of SegmentObjects' results (default
// options) on the synthetic and clutter bench frames and every mOSD learn
// scene, each on
// its DiscoverStructures result, with 1 and 2 threads;
// returns 1 when the thread counts disagree.
int PrintDigests() {
  std::vector<const Item*> items;
  for (const Item& item : Synthetic()) items.push_back(&item);
  for (const Item& item : Clutter()) items.push_back(&item);
  const std::vector<Item> learn = Prepare(bench::MosdLearnFrames(1));
  for (const Item& item : learn) items.push_back(&item);
  return bench::PrintThreadDigests(
      items.size(), [&](size_t i, int threads) -> absl::StatusOr<uint64_t> {
        objects::ObjectOptions options;
        options.num_threads = threads;
        absl::StatusOr<objects::ObjectSegmentation> seg =
            objects::SegmentObjects(items[i]->frame,
                                    items[i]->result.structures,
                                    items[i]->result.scene_labels, options);
        if (!seg.ok()) return seg.status();
        return DigestOf(*seg);
      });
}

}  // namespace

int main(int argc, char** argv) {
  if (int rc = discern::bench::ApplyServerMemoryPolicy(argc, argv)) return rc;
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--digest") == 0) return PrintDigests();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
