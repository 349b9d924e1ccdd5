// File: tests/bench/bench_frames.h
//
// Frames and structure-discovery inputs shared by the benchmarks: the three
// synthetic bench frames (seeds 1-3, 640x480), the mOSD learn scenes
// (DISCERN_DATA_DIR; none without it), the stages of DiscoverStructures up to
// the regionlets (BuildStructureInputs, the way core/structure runs them), the
// scoring and ranking options DiscoverStructures derives from
// StructureOptions; the FNV-1a digest is tests/bench/digest.h's.
//
//   const std::vector<RgbdFrame>& frames = bench::MosdLearnFrames(1);
//   absl::StatusOr<bench::StructureInputs> in =
//       bench::BuildStructureInputs(frames[0], {});

#ifndef DISCERN_TESTS_BENCH_BENCH_FRAMES_H_
#define DISCERN_TESTS_BENCH_BENCH_FRAMES_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/io/mosd.h"
#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "core/scoring/scoring.h"
#include "core/segmentation/graph_segmentation.h"
#include "core/segmentation/image_graph.h"
#include "core/segmentation/range_graph.h"
#include "core/structure/internal/options_internal.h"
#include "core/structure/ranking.h"
#include "core/structure/structure.h"
#include "core/synth/scene_generator.h"
#include "opencv2/imgproc.hpp"
#include "tests/bench/digest.h"

namespace discern::bench {

// Synthetic scenes of seeds 1, 2, 3.
inline const std::vector<RgbdFrame>& SyntheticBenchFrames() {
  static const std::vector<RgbdFrame>* frames = [] {
    auto* v = new std::vector<RgbdFrame>;
    for (uint64_t seed : {1, 2, 3})
      v->push_back(synth::GenerateScene({.seed = seed})->frame);
    return v;
  }();
  return *frames;
}

// Every `step`-th mOSD learn scene (step 1: all 45), in ListMosdScenes order;
// empty without DISCERN_DATA_DIR.
inline std::vector<RgbdFrame> MosdLearnFrames(int step) {
  std::vector<RgbdFrame> v;
  const char* dir = std::getenv("DISCERN_DATA_DIR");
  if (dir == nullptr) return v;
  const std::vector<std::string> paths =
      io::ListMosdScenes(std::string(dir) + "/mosd/learn");
  for (size_t i = 0; i < paths.size(); i += std::max(1, step)) {
    absl::StatusOr<io::MosdScene> s = io::ReadMosdScene(paths[i]);
    if (s.ok()) v.push_back(std::move(s->frame));
  }
  return v;
}

// The scoring and ranking options DiscoverStructures uses for `o` (its own
// mapping, core/structure/internal/options_internal.h).
inline scoring::ScoringOptions ScoringOptionsFor(
    const structure::StructureOptions& o) {
  return structure::ScoringOptionsOf(o);
}

inline structure::RankingOptions RankingOptionsFor(
    const structure::StructureOptions& o) {
  return structure::RankingOptionsOf(o);
}

// What scoring and ranking take: the frame data and the regionlets.
struct StructureInputs {
  regionlets::FrameData data;
  std::vector<regionlets::Regionlet> regionlets;
};

// PrepareFrame, image graph at image_scale, range graph, every threshold of
// both modalities, BuildRegionlets (image labels at the graph's resolution):
// DiscoverStructures' stages before scoring (both modalities on).
inline absl::StatusOr<StructureInputs> BuildStructureInputs(
    const RgbdFrame& frame, const structure::StructureOptions& o) {
  absl::StatusOr<regionlets::FrameData> data =
      regionlets::PrepareFrame(frame, structure::FrameDataOptionsOf(o));
  if (!data.ok()) return data.status();
  StructureInputs in;
  in.data = std::move(*data);
  const int width = in.data.image_size.width,
            height = in.data.image_size.height;
  cv::Mat small = in.data.rgb;
  if (o.image_scale < 1.0) {
    cv::resize(
        in.data.rgb, small,
        cv::Size(
            std::max(1, static_cast<int>(std::lround(width * o.image_scale))),
            std::max(1, static_cast<int>(std::lround(height * o.image_scale)))),
        0, 0, cv::INTER_AREA);
  }
  absl::StatusOr<segmentation::SortedGraph> ig = segmentation::BuildImageGraph(
      small, {.smoothing_sigma_px = o.image_smoothing_sigma_px});
  if (!ig.ok()) return ig.status();
  absl::StatusOr<segmentation::RangeGraph> rg = segmentation::BuildRangeGraph(
      in.data.cloud, structure::RangeGraphOptionsOf(o));
  if (!rg.ok()) return rg.status();
  const double area_scale = static_cast<double>(small.total()) /
                            (static_cast<double>(width) * height);
  std::vector<segmentation::ThresholdJob> jobs;
  std::vector<double> job_k;
  for (double k : segmentation::ThresholdRange(o.image_k_min, o.image_k_max,
                                               o.image_k_step)) {
    jobs.push_back({&*ig, k * area_scale,
                    std::max(1, static_cast<int>(std::lround(
                                    o.image_min_segment_px * area_scale)))});
    job_k.push_back(k);
  }
  const size_t num_image = jobs.size();
  for (double k : segmentation::ThresholdRange(o.range_k_min, o.range_k_max,
                                               o.range_k_step)) {
    jobs.push_back({&rg->graph, k, o.range_min_segment_points});
    job_k.push_back(k);
  }
  absl::StatusOr<std::vector<segmentation::Segmentation>> segs =
      segmentation::SegmentJobs(jobs, o.num_threads);
  if (!segs.ok()) return segs.status();
  // Image labels stay at the graph's resolution (SegmentationInput::
  // label_size), as DiscoverStructures passes them.
  std::vector<regionlets::SegmentationInput> inputs;
  for (size_t j = 0; j < segs->size(); ++j) {
    (*segs)[j].k = job_k[j];
    const bool image = j < num_image;
    inputs.push_back({image ? Modality::kImage : Modality::kRange, &(*segs)[j],
                      image ? small.size() : cv::Size()});
  }
  absl::StatusOr<std::vector<regionlets::Regionlet>> regs =
      regionlets::BuildRegionlets(in.data, inputs,
                                  structure::RegionletOptionsOf(o));
  if (!regs.ok()) return regs.status();
  in.regionlets = std::move(*regs);
  return in;
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_BENCH_FRAMES_H_
