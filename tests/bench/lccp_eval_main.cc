// lccp_eval: the quality of PCL's LCCP (supervoxels + LCCPSegmentation with
// the parameters of PCL's RGB-D example, tests/bench/lccp_baseline.h) as a
// baseline for structure discovery, scored with core/eval as structure
// discovery's scene segmentation is: per set a table of found rates (an
// object is found when some LCCP segment has mask IoU >= 0.5 with it; box:
// PASCAL IoU >= 0.5), and the UOIS overlap / boundary metrics of LCCP's
// object-sized segments (LccpObjectLabels: this baseline's rule, not PCL's).
// Sets: every mOSD learn scene (DISCERN_DATA_DIR/mosd/learn), synthetic
// simple scenes (GenerateScene seeds 1..N) and synthetic clutter scenes
// (GenerateClutterScene seeds 1..N). Time = supervoxels + LCCP per frame.
//
//   DISCERN_DATA_DIR=../shared/data build/tests/bench/lccp_eval
//   lccp_eval --mosd-step=15 --simple=0 --clutter=0 --check   # the ctest
//
// --check exits 1 unless every set's figures are sane (see CheckSane), and 77
// (a skip for ctest) when the learn set is asked for and DISCERN_DATA_DIR is
// unset.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "core/eval/dataset_evaluation.h"
#include "core/eval/metrics.h"
#include "core/eval/uois_metrics.h"
#include "core/io/mosd.h"
#include "core/synth/clutter_generator.h"
#include "core/synth/scene_generator.h"
#include "tests/bench/lccp_baseline.h"

namespace {

using namespace discern;

struct Set {
  std::string name;
  eval::DatasetEvaluation eval;
  int scenes = 0;
};

// Segments one frame with LCCP and adds its evaluation to `set`.
absl::Status AddFrame(const RgbdFrame& frame, const cv::Mat& truth,
                      const std::string& category, Set& set) {
  absl::StatusOr<bench::LccpInput> in = bench::PrepareLccpInput(frame);
  if (!in.ok()) return in.status();
  const auto t0 = std::chrono::steady_clock::now();
  absl::StatusOr<std::vector<uint32_t>> labels = bench::RunLccp(*in);
  const double ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - t0)
                        .count();
  if (!labels.ok()) return labels.status();
  const cv::Mat segments = bench::LccpPixelLabels(*in, *labels);
  eval::GroundTruth gt{.object_labels = truth, .category = category};
  absl::StatusOr<eval::FrameEvaluation> e =
      eval::EvaluateFrame(gt, {}, segments);
  if (!e.ok()) return e.status();
  absl::StatusOr<eval::UoisMetrics> u =
      eval::EvaluateUois(truth, bench::LccpObjectLabels(segments));
  if (!u.ok()) return u.status();
  e->uois = *u;
  set.eval.Add(*e, ms);
  ++set.scenes;
  return absl::OkStatus();
}

// One parseable line per set (scripts/bench_report.py reads it), rates in %.
void PrintSummary(const Set& set) {
  const eval::EvalSummaryRow r = eval::Summarize(set.eval).overall;
  std::printf(
      "lccp %s | scenes %d objects %d | found mask/box %.1f %.1f | "
      "segment precision %.1f | mean best IoU %.1f | over/under %d %d | "
      "overlap P/R/F %.1f %.1f %.1f | boundary P/R/F %.1f %.1f %.1f | "
      "%%75 %.1f | median/p95 ms %.0f %.0f\n",
      set.name.c_str(), r.frames, r.objects, 100 * r.found_mask_rate,
      100 * r.found_box_rate, 100 * r.segment_precision,
      100 * r.mean_segmentation_mask_iou, r.over_segmented_objects,
      r.under_segmented_objects, 100 * r.uois_overlap_precision,
      100 * r.uois_overlap_recall, 100 * r.uois_overlap_f,
      100 * r.uois_boundary_precision, 100 * r.uois_boundary_recall,
      100 * r.uois_boundary_f, 100 * r.uois_075, r.median_ms, r.p95_ms);
}

// Sane: every frame scored, objects present, every rate in [0, 1], and LCCP
// doing real work: it finds some object by mask (at least a quarter of
// them) and its object segments overlap the objects (overlap F >= 0.2).
bool CheckSane(const Set& set, int expected_scenes) {
  const eval::EvalSummaryRow r = eval::Summarize(set.eval).overall;
  bool ok = r.frames == expected_scenes && r.objects > 0 &&
            r.uois_frames == expected_scenes;
  for (double v : {r.found_mask_rate, r.found_box_rate, r.segment_precision,
                   r.uois_overlap_precision, r.uois_overlap_recall,
                   r.uois_overlap_f, r.uois_boundary_f, r.uois_075})
    ok = ok && v >= 0.0 && v <= 1.0;
  ok = ok && r.found_mask_rate >= 0.25 && r.uois_overlap_f >= 0.2;
  if (!ok)
    std::fprintf(stderr, "lccp_eval: %s fails the sanity check\n",
                 set.name.c_str());
  return ok;
}

bool ParseInt(const std::string& arg, const char* flag, int& out) {
  const std::string prefix = std::string(flag) + "=";
  if (arg.rfind(prefix, 0) != 0) return false;
  if (!absl::SimpleAtoi(arg.substr(prefix.size()), &out) || out < 0) {
    std::fprintf(stderr, "%s: want a non-negative integer\n", arg.c_str());
    std::exit(2);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int mosd_step = 1, simple = 30, clutter = 30;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--check") {
      check = true;
    } else if (!ParseInt(a, "--mosd-step", mosd_step) &&
               !ParseInt(a, "--simple", simple) &&
               !ParseInt(a, "--clutter", clutter)) {
      std::fprintf(stderr,
                   "usage: lccp_eval [--mosd-step=N (0: no learn set)] "
                   "[--simple=N] [--clutter=N] [--check]\n");
      return 2;
    }
  }
  std::vector<Set> sets;
  std::vector<int> expected;
  if (mosd_step > 0) {
    const char* dir = std::getenv("DISCERN_DATA_DIR");
    if (dir == nullptr) {
      std::fprintf(stderr,
                   "lccp_eval: DISCERN_DATA_DIR unset, no mOSD learn set\n");
      if (check) return 77;
    } else {
      Set set;
      set.name = "mOSD learn";
      const std::vector<std::string> paths =
          io::ListMosdScenes(std::string(dir) + "/mosd/learn");
      int n = 0;
      for (size_t i = 0; i < paths.size(); i += mosd_step, ++n) {
        absl::StatusOr<io::MosdScene> s = io::ReadMosdScene(paths[i]);
        absl::Status st =
            s.ok() ? AddFrame(s->frame, s->object_labels, s->category, set)
                   : s.status();
        if (!st.ok()) {
          std::cerr << paths[i] << ": " << st << "\n";
          return 1;
        }
      }
      if (n == 0) {
        std::cerr << "lccp_eval: no scenes under " << dir << "/mosd/learn\n";
        return 1;
      }
      sets.push_back(std::move(set));
      expected.push_back(n);
    }
  }
  for (int clutter_set = 0; clutter_set < 2; ++clutter_set) {
    const int seeds = clutter_set ? clutter : simple;
    if (seeds == 0) continue;
    Set set;
    set.name = clutter_set ? "synthetic clutter" : "synthetic simple";
    for (uint64_t seed = 1; seed <= static_cast<uint64_t>(seeds); ++seed) {
      absl::StatusOr<synth::SyntheticScene> s =
          clutter_set ? synth::GenerateClutterScene({.seed = seed})
                      : synth::GenerateScene({.seed = seed});
      absl::Status st = s.ok()
                            ? AddFrame(s->frame, s->instance_labels,
                                       clutter_set ? "clutter" : "simple", set)
                            : s.status();
      if (!st.ok()) {
        std::cerr << set.name << " seed " << seed << ": " << st << "\n";
        return 1;
      }
    }
    sets.push_back(std::move(set));
    expected.push_back(seeds);
  }
  bool sane = true;
  for (size_t i = 0; i < sets.size(); ++i) {
    std::cout << "== " << sets[i].name << "\n"
              << eval::FormatTable(sets[i].eval);
    std::cout.flush();
    PrintSummary(sets[i]);
    std::fflush(stdout);
    if (check) sane = CheckSane(sets[i], expected[i]) && sane;
  }
  return sane ? 0 : 1;
}
