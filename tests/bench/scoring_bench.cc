// Scoring and ranking benchmarks: ScoreRegionlets and
// RankRegionlets on the regionlets DiscoverStructures builds (default options)
// for the 3 synthetic bench frames and the 45 mOSD learn scenes
// (DISCERN_DATA_DIR; skipped without it). Inputs are built once, outside the
// timing; each iteration scores (or ranks) the next frame. Counters: median
// wall and process-CPU (all threads) ms per frame.
//
//   scoring_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
//   scoring_bench --digest   # FNV-1a digest of the outputs, 1 vs 2 threads
//
// --digest prints, per frame and over all frames, the digest of
// DiscoverStructures' structures (rank, score, modality, k, features, box,
// mask, counts, centroid, 3D box), scene labels and point labels, and of the
// complete ScoreRegionlets and RankRegionlets outputs for every regionlet;
// exit code 1 when 1 and 2 threads disagree or the structures' scores are not
// the scores of the ranked regionlets.

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "core/scoring/scoring.h"
#include "core/structure/ranking.h"
#include "core/structure/structure.h"
#include "tests/bench/bench_frames.h"
#include "tests/bench/bench_timing.h"

namespace {

using namespace discern;

struct Prepared {
  std::vector<bench::StructureInputs> inputs;
  std::vector<std::vector<scoring::RegionletScore>> scores;
  std::string error;
};

// Inputs (and scores, for the ranking) of every frame, built once.
Prepared Prepare(const std::vector<RgbdFrame>& frames) {
  Prepared p;
  structure::StructureOptions o;
  for (const RgbdFrame& f : frames) {
    absl::StatusOr<bench::StructureInputs> in =
        bench::BuildStructureInputs(f, o);
    if (!in.ok()) {
      p.error = std::string(in.status().message());
      return p;
    }
    absl::StatusOr<std::vector<scoring::RegionletScore>> s =
        scoring::ScoreRegionlets(in->data, in->regionlets,
                                 bench::ScoringOptionsFor(o));
    if (!s.ok()) {
      p.error = std::string(s.status().message());
      return p;
    }
    p.inputs.push_back(std::move(*in));
    p.scores.push_back(std::move(*s));
  }
  return p;
}

const Prepared& SyntheticInputs() {
  static const Prepared* p =
      new Prepared(Prepare(bench::SyntheticBenchFrames()));
  return *p;
}

const Prepared& MosdInputs() {
  static const Prepared* p = new Prepared(Prepare(bench::MosdLearnFrames(1)));
  return *p;
}

// Runs `run(frame index)` once per iteration over the frames in turn.
template <typename F>
void TimeFrames(benchmark::State& state, const Prepared& p, F&& run) {
  if (!p.error.empty()) {
    state.SkipWithError(p.error.c_str());
    return;
  }
  if (p.inputs.empty()) {
    state.SkipWithError("no frames (set DISCERN_DATA_DIR for mOSD)");
    return;
  }
  std::vector<double> wall, cpu;
  size_t i = 0;
  for (auto _ : state) {
    const size_t f = i++ % p.inputs.size();
    bool ok = false;
    bench::TimeCall(wall, cpu, [&] { ok = run(f); });
    if (!ok) {
      state.SkipWithError("scoring or ranking failed");
      return;
    }
  }
  bench::RecordMedians(state, wall, cpu);
}

void RunScore(benchmark::State& state, const Prepared& p) {
  structure::StructureOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  const scoring::ScoringOptions so = bench::ScoringOptionsFor(o);
  TimeFrames(state, p, [&](size_t f) {
    absl::StatusOr<std::vector<scoring::RegionletScore>> s =
        scoring::ScoreRegionlets(p.inputs[f].data, p.inputs[f].regionlets, so);
    benchmark::DoNotOptimize(s);
    return s.ok();
  });
}

void RunRank(benchmark::State& state, const Prepared& p) {
  const structure::StructureOptions o;
  const structure::RankingOptions ro = bench::RankingOptionsFor(o);
  TimeFrames(state, p, [&](size_t f) {
    absl::StatusOr<structure::Ranking> r = structure::RankRegionlets(
        p.inputs[f].regionlets, p.scores[f], p.inputs[f].data.image_size, ro);
    benchmark::DoNotOptimize(r);
    return r.ok();
  });
}

void BM_Score_Synthetic(benchmark::State& state) {
  RunScore(state, SyntheticInputs());
}
void BM_Score_Mosd(benchmark::State& state) { RunScore(state, MosdInputs()); }
void BM_Rank_Synthetic(benchmark::State& state) {
  RunRank(state, SyntheticInputs());
}
void BM_Rank_Mosd(benchmark::State& state) { RunRank(state, MosdInputs()); }

BENCHMARK(BM_Score_Synthetic)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Score_Mosd)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Rank_Synthetic)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Rank_Mosd)->Unit(benchmark::kMillisecond)->UseRealTime();

void DigestBox(bench::Fnv1a& d, const OrientedBox& b) {
  d.Pod(b.center);
  d.Pod(b.axes);
  d.Pod(b.extent);
}

uint64_t DigestStructures(const structure::StructureResult& r) {
  bench::Fnv1a d;
  d.Pod(static_cast<uint64_t>(r.structures.size()));
  for (const Structure& s : r.structures) {
    d.Pod(s.rank);
    d.Pod(s.score);
    d.Pod(static_cast<int>(s.modality));
    d.Pod(s.threshold_k);
    d.Pod(static_cast<uint64_t>(s.features.size()));
    for (const auto& [name, value] : s.features) {
      d.Str(name);
      d.Pod(value);
    }
    d.Pod(s.box);
    for (int y = 0; y < s.mask.rows; ++y)
      d.Bytes(s.mask.ptr<uint8_t>(y), static_cast<size_t>(s.mask.cols));
    d.Pod(s.pixel_count);
    d.Pod(s.point_count);
    d.Pod(s.centroid);
    DigestBox(d, s.box3d);
    d.Pod(s.detection);
  }
  d.Bytes(r.scene_labels.ptr<int32_t>(0), r.scene_labels.total() * 4);
  d.Vec(r.point_labels);
  return d.h;
}

uint64_t DigestScores(const std::vector<scoring::RegionletScore>& scores) {
  bench::Fnv1a d;
  d.Pod(static_cast<uint64_t>(scores.size()));
  for (const scoring::RegionletScore& s : scores) {
    d.Pod(s.log_score);
    d.Pod(static_cast<uint64_t>(s.features.size()));
    for (const auto& [name, value] : s.features) {
      d.Str(name);
      d.Pod(value);
    }
    d.Pod(s.centroid);
    DigestBox(d, s.box3d);
    d.Pod(s.plane_normal);
    d.Pod(s.plane_rms_m);
  }
  return d.h;
}

uint64_t DigestRanking(const structure::Ranking& r) {
  bench::Fnv1a d;
  d.Vec(r.order);
  d.Vec(r.score_position);
  d.Vec(r.demoted);
  d.Vec(r.demoted_by_rank);
  d.Vec(r.demoted_by_iou);
  d.Vec(r.covered_fraction);
  d.Pod(r.kept);
  d.Vec(r.owner);
  d.Vec(r.owned_pixels);
  return d.h;
}

// Whether the structures are the ranked regionlets (each structure's score is
// the log score of the regionlet at its rank), i.e. whether the benchmark's
// inputs are DiscoverStructures' own.
bool SameAsDiscover(const structure::StructureResult& result,
                    const std::vector<scoring::RegionletScore>& scores,
                    const structure::Ranking& ranking, int max_structures) {
  const int n = static_cast<int>(ranking.order.size());
  size_t next = 0;
  for (int rank = 0; rank < n; ++rank) {
    if (rank >= max_structures && ranking.owned_pixels[rank] == 0) continue;
    if (next >= result.structures.size() ||
        result.structures[next].score != scores[ranking.order[rank]].log_score)
      return false;
    ++next;
  }
  return next == result.structures.size();
}

int PrintDigests() {
  std::vector<RgbdFrame> frames = bench::SyntheticBenchFrames();
  for (RgbdFrame& f : bench::MosdLearnFrames(1)) frames.push_back(std::move(f));
  bench::Fnv1a all[3];
  int status = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    uint64_t h[2][3] = {};
    for (int t = 1; t <= 2; ++t) {
      structure::StructureOptions o;
      o.num_threads = t;
      absl::StatusOr<structure::StructureResult> result =
          structure::DiscoverStructures(frames[i], o);
      absl::StatusOr<bench::StructureInputs> in =
          bench::BuildStructureInputs(frames[i], o);
      if (!result.ok() || !in.ok()) {
        std::printf(
            "frame %zu: %s\n", i,
            std::string((result.ok() ? in.status() : result.status()).message())
                .c_str());
        return 1;
      }
      absl::StatusOr<std::vector<scoring::RegionletScore>> scores =
          scoring::ScoreRegionlets(in->data, in->regionlets,
                                   bench::ScoringOptionsFor(o));
      if (!scores.ok()) return 1;
      absl::StatusOr<structure::Ranking> ranking = structure::RankRegionlets(
          in->regionlets, *scores, in->data.image_size,
          bench::RankingOptionsFor(o));
      if (!ranking.ok()) return 1;
      if (!SameAsDiscover(*result, *scores, *ranking, o.max_structures)) {
        std::printf("frame %zu: structures are not the ranked regionlets\n", i);
        status = 1;
      }
      h[t - 1][0] = DigestStructures(*result);
      h[t - 1][1] = DigestScores(*scores);
      h[t - 1][2] = DigestRanking(*ranking);
    }
    const bool same = std::memcmp(h[0], h[1], sizeof(h[0])) == 0;
    std::printf(
        "frame %zu: structures %016llx scores %016llx ranking %016llx%s\n", i,
        static_cast<unsigned long long>(h[0][0]),
        static_cast<unsigned long long>(h[0][1]),
        static_cast<unsigned long long>(h[0][2]),
        same ? "" : " (2 threads differ)");
    if (!same) status = 1;
    for (int k = 0; k < 3; ++k) all[k].Pod(h[0][k]);
  }
  std::printf(
      "all %zu frames: structures %016llx scores %016llx ranking %016llx\n",
      frames.size(), static_cast<unsigned long long>(all[0].h),
      static_cast<unsigned long long>(all[1].h),
      static_cast<unsigned long long>(all[2].h));
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--digest") == 0) return PrintDigests();
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
