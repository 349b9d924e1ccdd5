// Structure discovery benchmarks (figures in docs/performance.md and
// docs/structure-discovery.md): DiscoverStructures end to end with per-stage
// medians (BM_Structure_*), the geometry/segmentation/regionlet stages alone
// with wall and process-CPU medians (BM_Stages_*), on synthetic 640x480 frames
// and on mOSD learn scenes (DISCERN_DATA_DIR; skipped without it), and the ten
// image thresholds k = 50..500 of Felzenszwalb-Huttenlocher with the shared
// sorted edge list against OpenCV's ximgproc GraphSegmentation on the same
// frames (sigma 0.5, min size 50, full resolution, equal thread counts; also
// on OpenCV's own graph), ratios printed at the end; and the two run back to
// back on each frame (BM_Fh10_PairedWithOpenCv: the median of the per-frame
// ratios, which the machine's changes of speed between minutes do not bias).
//
//   structure_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
//   structure_bench --digest   # output digest of the stages, 1 vs 2 threads
//   structure_bench --result-digest   # digest of DiscoverStructures' results

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/io/mosd.h"
#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "core/segmentation/graph_segmentation.h"
#include "core/segmentation/image_graph.h"
#include "core/segmentation/parallel.h"
#include "core/segmentation/range_graph.h"
#include "core/structure/structure.h"
#include "core/synth/scene_generator.h"
#include "opencv2/core.hpp"
#include "opencv2/imgproc.hpp"
#include "opencv2/ximgproc/segmentation.hpp"
#include "tests/bench/bench_frames.h"
#include "tests/bench/bench_timing.h"
#include "tests/bench/console_format.h"
#include "tests/bench/digest.h"
#include "tests/bench/median_counters_reporter.h"
#include "tests/bench/memory_policy.h"

namespace {

using namespace discern;

// Five learn scenes, one every nine, spread over the four categories.
const std::vector<RgbdFrame>& MosdFrames() {
  static const std::vector<RgbdFrame>* frames =
      new std::vector<RgbdFrame>(bench::MosdLearnFrames(9));
  return *frames;
}

// End to end; counters are the per-stage medians over the iterations.
void RunStructure(benchmark::State& state,
                  const std::vector<RgbdFrame>& frames) {
  if (frames.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  structure::StructureOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  std::map<std::string, std::vector<double>> stage_ms;
  size_t i = 0;
  for (auto _ : state) {
    absl::StatusOr<structure::StructureResult> r =
        structure::DiscoverStructures(frames[i++ % frames.size()], options);
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    for (const StageTiming& t : r->timings) stage_ms[t.stage].push_back(t.ms);
    benchmark::DoNotOptimize(r->structures.data());
  }
  for (auto& [stage, ms] : stage_ms)
    state.counters[stage + "_ms"] = eval::MedianMs(ms);
}

void BM_Structure_Synthetic(benchmark::State& state) {
  RunStructure(state, bench::SyntheticBenchFrames());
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

// The stages of core/geometry, core/segmentation and core/regionlets, run the
// way DiscoverStructures runs them with default options (half-resolution image
// graph, both graphs, 20 thresholds in one parallel pass, regionlets reading
// the half-resolution image labels directly), with their own timings.
struct StageRun {
  regionlets::FrameData data;
  std::vector<segmentation::Segmentation> segs;
  // Per segmentation: the image segmentations' label image size (half
  // resolution), empty for range segmentations.
  std::vector<cv::Size> label_sizes;
  std::vector<regionlets::Regionlet> regionlets;
  segmentation::RangeGraph range_graph;
  double prepare_ms = 0, image_graph_ms = 0, range_graph_ms = 0,
         segmentation_ms = 0, regionlets_ms = 0;
  // Process CPU time (all threads) of the same stages: robust to a loaded
  // machine, where wall times are inflated.
  double prepare_cpu_ms = 0, image_graph_cpu_ms = 0, range_graph_cpu_ms = 0,
         segmentation_cpu_ms = 0, regionlets_cpu_ms = 0;
  // CPU time of the calling thread alone in each stage (same order): the
  // main thread is one of the workers of every parallel pass, so main / all
  // near 1 / threads means the stage kept every thread busy, near 1 that it
  // ran serially; like CPU time, robust to a loaded machine.
  double main_cpu_ms[5] = {0, 0, 0, 0, 0};
};

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - t0)
      .count();
}

absl::StatusOr<StageRun> RunStages(const RgbdFrame& frame, int threads) {
  const structure::StructureOptions o;
  StageRun run;
  auto t0 = std::chrono::steady_clock::now();
  double c0 = bench::ProcessCpuMs(), m0 = bench::ThreadCpuMs();
  regionlets::FrameDataOptions fo;
  fo.range_target_width = o.range_target_width;
  fo.visibility_relative_jump = static_cast<float>(o.visibility_relative_jump);
  fo.paint.spacing_factor = static_cast<float>(o.paint_spacing_factor);
  fo.paint.max_radius_px = static_cast<float>(o.paint_max_radius_px);
  fo.paint.max_relative_jump = static_cast<float>(o.range_max_relative_jump);
  absl::StatusOr<regionlets::FrameData> data =
      regionlets::PrepareFrame(frame, fo);
  if (!data.ok()) return data.status();
  run.data = std::move(*data);
  run.prepare_ms = MsSince(t0);
  run.prepare_cpu_ms = bench::ProcessCpuMs() - c0;
  run.main_cpu_ms[0] = bench::ThreadCpuMs() - m0;

  t0 = std::chrono::steady_clock::now();
  c0 = bench::ProcessCpuMs();
  m0 = bench::ThreadCpuMs();
  const int width = run.data.image_size.width,
            height = run.data.image_size.height;
  cv::Mat small;
  cv::resize(run.data.rgb, small,
             cv::Size(static_cast<int>(std::lround(width * o.image_scale)),
                      static_cast<int>(std::lround(height * o.image_scale))),
             0, 0, cv::INTER_AREA);
  absl::StatusOr<segmentation::SortedGraph> ig = segmentation::BuildImageGraph(
      small, {.smoothing_sigma_px = o.image_smoothing_sigma_px});
  if (!ig.ok()) return ig.status();
  run.image_graph_ms = MsSince(t0);
  run.image_graph_cpu_ms = bench::ProcessCpuMs() - c0;
  run.main_cpu_ms[1] = bench::ThreadCpuMs() - m0;
  t0 = std::chrono::steady_clock::now();
  c0 = bench::ProcessCpuMs();
  m0 = bench::ThreadCpuMs();
  segmentation::RangeGraphOptions ro;
  ro.max_neighbors = o.range_max_neighbors;
  ro.window_radius_cells = o.range_window_radius_cells;
  ro.max_relative_jump = static_cast<float>(o.range_max_relative_jump);
  ro.normal_weight = static_cast<float>(o.range_normal_weight);
  ro.feature_scale = static_cast<float>(o.range_feature_scale);
  ro.concavity_weight = static_cast<float>(o.range_concavity_weight);
  ro.num_threads = threads;
  absl::StatusOr<segmentation::RangeGraph> rg =
      segmentation::BuildRangeGraph(run.data.cloud, ro);
  if (!rg.ok()) return rg.status();
  run.range_graph = std::move(*rg);
  run.range_graph_ms = MsSince(t0);
  run.range_graph_cpu_ms = bench::ProcessCpuMs() - c0;
  run.main_cpu_ms[2] = bench::ThreadCpuMs() - m0;

  t0 = std::chrono::steady_clock::now();
  c0 = bench::ProcessCpuMs();
  m0 = bench::ThreadCpuMs();
  const double area_scale = static_cast<double>(small.total()) /
                            (static_cast<double>(width) * height);
  std::vector<segmentation::ThresholdJob> jobs;
  std::vector<regionlets::SegmentationInput> inputs;
  for (double k : segmentation::ThresholdRange(o.image_k_min, o.image_k_max,
                                               o.image_k_step)) {
    jobs.push_back({&*ig, k * area_scale,
                    std::max(1, static_cast<int>(std::lround(
                                    o.image_min_segment_px * area_scale)))});
  }
  const size_t num_image = jobs.size();
  for (double k : segmentation::ThresholdRange(o.range_k_min, o.range_k_max,
                                               o.range_k_step)) {
    jobs.push_back({&run.range_graph.graph, k, o.range_min_segment_points});
  }
  absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
      segmentation::SegmentJobs(jobs, threads);
  if (!segs.ok()) return segs.status();
  run.segs = std::move(*segs);
  // Image labels stay at the graph's resolution, as in DiscoverStructures.
  for (size_t j = 0; j < run.segs.size(); ++j) {
    run.label_sizes.push_back(j < num_image ? small.size() : cv::Size());
    inputs.push_back({j < num_image ? Modality::kImage : Modality::kRange,
                      &run.segs[j], run.label_sizes[j]});
  }
  run.segmentation_ms = MsSince(t0);
  run.segmentation_cpu_ms = bench::ProcessCpuMs() - c0;
  run.main_cpu_ms[3] = bench::ThreadCpuMs() - m0;

  t0 = std::chrono::steady_clock::now();
  c0 = bench::ProcessCpuMs();
  m0 = bench::ThreadCpuMs();
  regionlets::RegionletOptions reg;
  reg.min_pixels = o.min_regionlet_pixels;
  reg.min_points = o.min_regionlet_points;
  reg.subregionlet_divisor = o.subregionlet_divisor;
  reg.min_cell_fill = static_cast<float>(o.min_cell_fill);
  reg.min_cell_points = o.min_cell_points;
  reg.merge_iou = o.merge_iou;
  reg.num_threads = threads;
  absl::StatusOr<std::vector<regionlets::Regionlet>> regs =
      regionlets::BuildRegionlets(run.data, inputs, reg);
  if (!regs.ok()) return regs.status();
  run.regionlets = std::move(*regs);
  run.regionlets_ms = MsSince(t0);
  run.regionlets_cpu_ms = bench::ProcessCpuMs() - c0;
  run.main_cpu_ms[4] = bench::ThreadCpuMs() - m0;
  return run;
}

// The stages alone (no scoring or ranking); counters are per-stage medians.
void RunStageBench(benchmark::State& state,
                   const std::vector<RgbdFrame>& frames) {
  if (frames.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  std::vector<double> prep, ig, rg, seg, reg, cpu[5], main_cpu[5];
  size_t i = 0;
  for (auto _ : state) {
    absl::StatusOr<StageRun> r = RunStages(frames[i++ % frames.size()],
                                           static_cast<int>(state.range(0)));
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    prep.push_back(r->prepare_ms);
    ig.push_back(r->image_graph_ms);
    rg.push_back(r->range_graph_ms);
    seg.push_back(r->segmentation_ms);
    reg.push_back(r->regionlets_ms);
    cpu[0].push_back(r->prepare_cpu_ms);
    cpu[1].push_back(r->image_graph_cpu_ms);
    cpu[2].push_back(r->range_graph_cpu_ms);
    cpu[3].push_back(r->segmentation_cpu_ms);
    cpu[4].push_back(r->regionlets_cpu_ms);
    for (int k = 0; k < 5; ++k) main_cpu[k].push_back(r->main_cpu_ms[k]);
    benchmark::DoNotOptimize(r->regionlets.data());
  }
  state.counters["prepare_frame_ms"] = eval::MedianMs(prep);
  state.counters["image_graph_ms"] = eval::MedianMs(ig);
  state.counters["range_graph_ms"] = eval::MedianMs(rg);
  state.counters["segmentation_ms"] = eval::MedianMs(seg);
  state.counters["regionlets_ms"] = eval::MedianMs(reg);
  state.counters["prepare_frame_cpu"] = eval::MedianMs(cpu[0]);
  state.counters["image_graph_cpu"] = eval::MedianMs(cpu[1]);
  state.counters["range_graph_cpu"] = eval::MedianMs(cpu[2]);
  state.counters["segmentation_cpu"] = eval::MedianMs(cpu[3]);
  state.counters["regionlets_cpu"] = eval::MedianMs(cpu[4]);
  state.counters["prepare_frame_main"] = eval::MedianMs(main_cpu[0]);
  state.counters["image_graph_main"] = eval::MedianMs(main_cpu[1]);
  state.counters["range_graph_main"] = eval::MedianMs(main_cpu[2]);
  state.counters["segmentation_main"] = eval::MedianMs(main_cpu[3]);
  state.counters["regionlets_main"] = eval::MedianMs(main_cpu[4]);
}

void BM_Stages_Synthetic(benchmark::State& state) {
  RunStageBench(state, bench::SyntheticBenchFrames());
}
void BM_Stages_Mosd(benchmark::State& state) {
  RunStageBench(state, MosdFrames());
}
BENCHMARK(BM_Stages_Synthetic)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Stages_Mosd)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

using Digest = bench::Fnv1a;

// FNV-1a over the stages' complete outputs: the range graph (features,
// normals, sorted edges), every segmentation's labels and every regionlet
// (pixels, points, box, neighbours, sub-regionlets, merge counts). Speed
// changes in these stages must leave it unchanged.
uint64_t DigestOf(const StageRun& r) {
  Digest d;
  d.Vec(r.range_graph.features);
  d.Vec(r.range_graph.normals);
  d.Vec(r.range_graph.graph.active);
  // The edges as vertex pairs in visiting order, whatever the graph's form
  // (organized clouds give a grid graph).
  for (const segmentation::GraphEdge& e :
       segmentation::ExpandEdges(r.range_graph.graph)) {
    d.Int(e.a);
    d.Int(e.b);
    d.Int(e.weight_q);
  }
  // Image labels are hashed as the full-resolution label images they stand
  // for (each colour pixel reads its label pixel through BuildRegionlets'
  // nearest-centre map), so the digest is the one of the tree that copied
  // them to full resolution before BuildRegionlets.
  const int width = r.data.image_size.width, height = r.data.image_size.height;
  for (size_t j = 0; j < r.segs.size(); ++j) {
    const segmentation::Segmentation& s = r.segs[j];
    d.Int(s.num_segments);
    const cv::Size ls = r.label_sizes[j];
    if (ls.empty() || ls == r.data.image_size) {
      d.Vec(s.labels);
      continue;
    }
    std::vector<int32_t> full(static_cast<size_t>(width) * height);
    for (int y = 0; y < height; ++y) {
      const int sy = std::min(ls.height - 1,
                              static_cast<int>((y + 0.5) * ls.height / height));
      for (int x = 0; x < width; ++x) {
        const int sx = std::min(ls.width - 1,
                                static_cast<int>((x + 0.5) * ls.width / width));
        full[static_cast<size_t>(y) * width + x] =
            s.labels[static_cast<size_t>(sy) * ls.width + sx];
      }
    }
    d.Vec(full);
  }
  for (const regionlets::Regionlet& g : r.regionlets) {
    d.Int(static_cast<int>(g.modality));
    d.Int(g.segmentation);
    d.Int(g.segment);
    d.Int(g.merged_count);
    d.Vec(g.pixels);
    d.Vec(g.points);
    d.Int(g.box.x_min);
    d.Int(g.box.y_min);
    d.Int(g.box.x_max);
    d.Int(g.box.y_max);
    d.Vec(g.neighbors);
    d.Int(g.cell_size_px);
    for (const regionlets::SubRegionlet& c : g.subregionlets) {
      d.Int(c.grid_x);
      d.Int(c.grid_y);
      d.Int(c.cell.x_min);
      d.Int(c.cell.y_min);
      d.Int(c.cell.x_max);
      d.Int(c.cell.y_max);
      d.Int(c.pixel_begin);
      d.Int(c.pixel_end);
      d.Int(c.point_begin);
      d.Int(c.point_end);
      d.Vec(c.neighbors);
    }
  }
  return d.h;
}

// The frames of --digest and --result-digest: the synthetic bench frames, then
// every mOSD learn scene (when DISCERN_DATA_DIR is set).
std::vector<RgbdFrame> DigestFrames() {
  std::vector<RgbdFrame> frames = bench::SyntheticBenchFrames();
  for (RgbdFrame& f : bench::MosdLearnFrames(1)) frames.push_back(std::move(f));
  return frames;
}

// structure_bench --digest: the digest of every synthetic bench frame and of
// every mOSD learn scene, with 1 and 2 threads; returns 1 when the thread
// counts disagree.
int PrintDigests() {
  const std::vector<RgbdFrame> frames = DigestFrames();
  return bench::PrintThreadDigests(
      frames.size(), [&](size_t i, int threads) -> absl::StatusOr<uint64_t> {
        absl::StatusOr<StageRun> r = RunStages(frames[i], threads);
        if (!r.ok()) return r.status();
        return DigestOf(*r);
      });
}

// FNV-1a over everything DiscoverStructures returns except the timings: every
// structure's rank, score, modality, k, feature names and values, boxes, mask,
// counts, centroid and oriented box, the scene labels and the point labels.
uint64_t ResultDigestOf(const structure::StructureResult& r) {
  Digest d;
  d.Int(static_cast<int64_t>(r.structures.size()));
  for (const Structure& s : r.structures) bench::HashStructure(d, s);
  d.Mat32(r.scene_labels);
  d.Vec(r.point_labels);
  return d.h;
}

// structure_bench --result-digest: the digest of DiscoverStructures' results
// (default options) on every frame of --digest, with 1 and 2 threads; returns
// 1 when the thread counts disagree.
int PrintResultDigests() {
  const std::vector<RgbdFrame> frames = DigestFrames();
  return bench::PrintThreadDigests(
      frames.size(), [&](size_t i, int threads) -> absl::StatusOr<uint64_t> {
        structure::StructureOptions options;
        options.num_threads = threads;
        absl::StatusOr<structure::StructureResult> r =
            structure::DiscoverStructures(frames[i], options);
        if (!r.ok()) return r.status();
        return ResultDigestOf(*r);
      });
}

// The frames the FH comparison runs on: mOSD when present, else synthetic.
const std::vector<RgbdFrame>& FhFrames() {
  return MosdFrames().empty() ? bench::SyntheticBenchFrames() : MosdFrames();
}

template <typename F>
void TimeFh(benchmark::State& state, F&& run) {
  std::vector<double> wall, cpu;
  size_t i = 0;
  for (auto _ : state) {
    const RgbdFrame& f = FhFrames()[i++ % FhFrames().size()];
    bench::TimeCall(wall, cpu, [&] { run(f); });
  }
  bench::RecordMedians(state, wall, cpu);
}

// OpenCV ximgproc's graph, built the way its GraphSegmentationImpl builds it:
// the image as float, GaussianBlur with Size(0, 0) (a 5x5 kernel at sigma
// 0.5, OpenCV's default border), then from every pixel an edge to each of its
// 4-neighbours (so every 4-neighbour pair twice: 4 edges per pixel, as many as
// our 8-neighbour graph has), weight the RGB distance. Quantised and sorted
// like ours, for the same-graph comparison.
segmentation::SortedGraph OpenCvStyleGraph(const cv::Mat& rgb) {
  cv::Mat f, blurred;
  rgb.convertTo(f, CV_32F);
  cv::GaussianBlur(f, blurred, cv::Size(0, 0), 0.5, 0.5);
  const int w = blurred.cols, h = blurred.rows;
  const float inv_q = 8.0f;  // ImageGraphOptions' default quantum 1/8
  std::vector<segmentation::GraphEdge> edges;
  edges.reserve(static_cast<size_t>(w) * h * 4);
  const int dy[4] = {-1, 0, 1, 0}, dx[4] = {0, -1, 0, 1};
  for (int y = 0; y < h; ++y) {
    const float* p = blurred.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      for (int d = 0; d < 4; ++d) {
        const int y2 = y + dy[d], x2 = x + dx[d];
        if (y2 < 0 || y2 >= h || x2 < 0 || x2 >= w) continue;
        const float* q = blurred.ptr<float>(y2) + 3 * x2;
        float sum = 0.0f;
        for (int c = 0; c < 3; ++c) {
          const float diff = p[3 * x + c] - q[c];
          sum += diff * diff;
        }
        edges.push_back(
            {static_cast<uint32_t>(y * w + x),
             static_cast<uint32_t>(y2 * w + x2),
             static_cast<uint32_t>(std::lround(std::sqrt(sum) * inv_q))});
      }
    }
  }
  return segmentation::SortEdges(w * h, std::move(edges), 1.0f / inv_q);
}

// Ten thresholds k = 50..500, one graph and one sorted edge list, full
// resolution, sigma 0.5, min size 50; Arg = threads (for the graph and the
// threshold passes).
void OursFh10(const RgbdFrame& f, int threads) {
  const std::vector<double> ks = segmentation::ThresholdRange(50, 500, 50);
  absl::StatusOr<segmentation::SortedGraph> g =
      segmentation::BuildImageGraph(ColorAsRgb(f), {.num_threads = threads});
  if (!g.ok()) std::abort();  // bench frames are valid images
  absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
      segmentation::SegmentThresholds(
          *g, ks, {.min_segment_size = 50, .num_threads = threads});
  if (!segs.ok()) std::abort();
  benchmark::DoNotOptimize(segs->data());
}
void BM_Fh10_SharedEdgeList(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  TimeFh(state, [&](const RgbdFrame& f) { OursFh10(f, threads); });
}
BENCHMARK(BM_Fh10_SharedEdgeList)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The ten range thresholds of DiscoverStructures on the synthetic bench
// frames' range graphs (organized clouds: the grid form), against the same
// edges in the same order as an explicit edge list (the form unorganized
// clouds get): the same segments (range_graph_test), one thread, so the ratio
// is the per-pass cost of the two forms. Run with
// --benchmark_enable_random_interleaving for an A/B in one process.
struct RangeGraphForms {
  std::vector<segmentation::SortedGraph> grid, list;
};
const RangeGraphForms& SyntheticRangeGraphs() {
  static const RangeGraphForms* forms = [] {
    auto* f = new RangeGraphForms;
    for (const RgbdFrame& frame : bench::SyntheticBenchFrames()) {
      absl::StatusOr<StageRun> r = RunStages(frame, 1);
      if (!r.ok()) continue;
      const segmentation::SortedGraph& g = r->range_graph.graph;
      f->list.push_back(segmentation::SortEdges(g.num_vertices,
                                                segmentation::ExpandEdges(g),
                                                g.weight_quantum, g.active));
      f->grid.push_back(std::move(r->range_graph.graph));
    }
    return f;
  }();
  return *forms;
}
void BM_RangeFh10(benchmark::State& state) {
  const structure::StructureOptions o;
  const std::vector<double> ks = segmentation::ThresholdRange(
      o.range_k_min, o.range_k_max, o.range_k_step);
  const RangeGraphForms& forms = SyntheticRangeGraphs();
  const std::vector<segmentation::SortedGraph>& graphs =
      state.range(0) == 0 ? forms.grid : forms.list;
  std::vector<double> wall, cpu;
  size_t i = 0;
  for (auto _ : state) {
    bench::TimeCall(wall, cpu, [&] {
      absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
          segmentation::SegmentThresholds(
              graphs[i++ % graphs.size()], ks,
              {.min_segment_size = o.range_min_segment_points,
               .num_threads = 1});
      benchmark::DoNotOptimize(segs->data());
    });
  }
  bench::RecordMedians(state, wall, cpu);
}
BENCHMARK(BM_RangeFh10)
    ->ArgName("edge_list")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The same on OpenCV's own graph (4-neighbour pairs twice): same graph, same
// blur, only the shared sort and our union-find pass differ.
void BM_Fh10_SharedEdgeListOnOpenCvGraph(benchmark::State& state) {
  const std::vector<double> ks = segmentation::ThresholdRange(50, 500, 50);
  const int threads = static_cast<int>(state.range(0));
  TimeFh(state, [&](const RgbdFrame& f) {
    const segmentation::SortedGraph g = OpenCvStyleGraph(ColorAsRgb(f));
    absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
        segmentation::SegmentThresholds(
            g, ks, {.min_segment_size = 50, .num_threads = threads});
    benchmark::DoNotOptimize(segs->data());
  });
}
BENCHMARK(BM_Fh10_SharedEdgeListOnOpenCvGraph)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// OpenCV's GraphSegmentation, once per threshold (it blurs, builds and sorts
// its graph every time); with 2 threads the ten calls are shared out like our
// ten passes.
void OpenCvFh10(const RgbdFrame& f, int threads) {
  const std::vector<double> ks = segmentation::ThresholdRange(50, 500, 50);
  const cv::Mat img = ColorAsRgb(f);
  segmentation::ParallelFor(static_cast<int>(ks.size()), threads, [&](int t) {
    cv::Ptr<cv::ximgproc::segmentation::GraphSegmentation> gs =
        cv::ximgproc::segmentation::createGraphSegmentation(
            0.5, static_cast<float>(ks[t]), 50);
    cv::Mat labels;
    gs->processImage(img, labels);
    benchmark::DoNotOptimize(labels.data);
  });
}
void BM_Fh10_OpenCvGraphSegmentation(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  TimeFh(state, [&](const RgbdFrame& f) { OpenCvFh10(f, threads); });
}
BENCHMARK(BM_Fh10_OpenCvGraphSegmentation)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Ours and OpenCV's ten runs on the same frame back to back (which goes first
// alternates), so that both meet the host in the same state: this VM's host
// changes speed from minute to minute, and separate benchmarks' medians
// compare different minutes. Counters: the medians over the iterations of the
// per-frame ratios OpenCV / ours (ratio_wall, ratio_cpu) and of both walls.
void BM_Fh10_PairedWithOpenCv(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  std::vector<double> ratio_wall, ratio_cpu, ours_wall, opencv_wall;
  size_t i = 0;
  for (auto _ : state) {
    const RgbdFrame& f = FhFrames()[i % FhFrames().size()];
    double wall[2], cpu[2];
    for (size_t s = 0; s < 2; ++s) {
      const size_t which = (s + i) & 1;  // 0 ours, 1 OpenCV
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = bench::ProcessCpuMs();
      if (which == 0) {
        OursFh10(f, threads);
      } else {
        OpenCvFh10(f, threads);
      }
      cpu[which] = bench::ProcessCpuMs() - c0;
      wall[which] = MsSince(t0);
    }
    ++i;
    ratio_wall.push_back(wall[1] / wall[0]);
    ratio_cpu.push_back(cpu[1] / cpu[0]);
    ours_wall.push_back(wall[0]);
    opencv_wall.push_back(wall[1]);
  }
  state.counters["ratio_wall"] = eval::MedianMs(ratio_wall);
  state.counters["ratio_cpu"] = eval::MedianMs(ratio_cpu);
  state.counters["ours_wall_ms"] = eval::MedianMs(ours_wall);
  state.counters["opencv_wall_ms"] = eval::MedianMs(opencv_wall);
}
BENCHMARK(BM_Fh10_PairedWithOpenCv)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// For each thread count, ours against OpenCV: the median over the
// repetitions of each benchmark's per-repetition median, wall and CPU, and
// the ratios of those medians (OpenCV / ours: above 1 means ours is faster).
void PrintFhRatios(const bench::MedianCountersReporter& reporter) {
  for (const char* t : {"1", "2"}) {
    const auto ocv =
        reporter.Of(std::string("BM_Fh10_OpenCvGraphSegmentation/") + t);
    if (ocv.repetitions == 0) continue;
    for (const char* ours :
         {"BM_Fh10_SharedEdgeList", "BM_Fh10_SharedEdgeListOnOpenCvGraph"}) {
      const auto mine = reporter.Of(std::string(ours) + "/" + t);
      if (mine.repetitions == 0) continue;
      std::printf(
          "FH, ten thresholds, full resolution, %s thread(s), medians over "
          "%zu / %zu repetitions: %s wall %.1f ms, CPU %.1f ms; OpenCV "
          "ximgproc wall %.1f ms, CPU %.1f ms; ratio of wall medians %.2fx, "
          "ratio of CPU medians %.2fx\n",
          t, mine.repetitions, ocv.repetitions, ours, mine.wall_ms, mine.cpu_ms,
          ocv.wall_ms, ocv.cpu_ms, ocv.wall_ms / mine.wall_ms,
          ocv.cpu_ms / mine.cpu_ms);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  // The service's freed-memory policy (tests/bench/memory_policy.h).
  if (int rc = discern::bench::ApplyServerMemoryPolicy(argc, argv)) return rc;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--digest") == 0) return PrintDigests();
    if (std::strcmp(argv[i], "--result-digest") == 0)
      return PrintResultDigests();
  }
  // The console output goes through MedianCountersReporter (to collect the
  // FH repetitions); another --benchmark_format gets its own reporter and no
  // ratios.
  const bool console = discern::bench::ConsoleFormatRequested(argc, argv);
  benchmark::Initialize(&argc, argv);
  if (console) {
    discern::bench::MedianCountersReporter reporter("BM_Fh10_");
    benchmark::RunSpecifiedBenchmarks(&reporter);
    PrintFhRatios(reporter);
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  return 0;
}
