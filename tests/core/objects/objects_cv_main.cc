// objects_cv: k-fold cross-validation of the object segmentation's options
// over the mOSD learn set (DISCERN_DATA_DIR/mosd/learn); see object_cv.h.
// Prints each fold's choice, the pooled held-out figures (the results), the
// configuration chosen on all scenes (the defaults to ship) and the shipped
// defaults' figures on all scenes (in-sample once they are the chosen ones).
//
//   objects_cv --folds=5 --pipeline=structure_discovery
//     --grid="min_convexity=-0.1,0,0.1;above_min_m=0.008,0.012,0.016"
// (one command line)
//   objects_cv --clutter=30 --simple=30 --misses --train-clutter=20
// (--misses: also how each synthetic object is found or missed;
// --train-clutter=N: N synthetic clutter scenes of seeds 1001 on join every
// fold's selection set, never its held-out scenes; --tie-clutter=N (60): N
// such scenes decide only between configurations the learn folds score the
// same; --seed=S: the reported synthetic scenes are seeds S.., 1 on by
// default; a grid "A|B" chooses from B over A's choice, fold by fold)

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/synth/clutter_generator.h"
#include "core/synth/scene_generator.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/core/objects/object_cv.h"

namespace {

// How the defaults' object segmentation treats each ground-truth object of a
// synthetic scene: found (an object with IoU >= 0.5); merged (the object
// overlapping it most covers at least half of it), in the scene segmentation
// when the segment overlapping it most also holds 20 % of another object, else
// by the joining rules; split (several objects cover half of it); mostly
// uncovered, on the second surface or elsewhere. False objects have half their
// pixels on no ground-truth object.
struct Misses {
  int found = 0, merged_in_segment = 0, merged_by_joining = 0, split = 0,
      second_surface = 0, uncovered = 0, false_objects = 0;
};

void CountMisses(const discern::objects_cv::CvScene& s,
                 const discern::objects::ObjectOptions& options,
                 const std::set<int>& on_second, Misses& out) {
  absl::StatusOr<discern::objects::ObjectSegmentation> seg =
      discern::objects::SegmentObjects(s.frame, s.structures, s.labels, options,
                                       s.support);
  if (!seg.ok()) return;
  std::map<int, int> truth_area, object_area;
  std::map<std::pair<int, int>, int> truth_object, truth_segment;
  for (int y = 0; y < s.truth.rows; ++y) {
    for (int x = 0; x < s.truth.cols; ++x) {
      const int t = s.truth.at<int32_t>(y, x);
      const int o = seg->object_labels.at<int32_t>(y, x);
      const int l = s.labels.at<int32_t>(y, x);
      ++truth_area[t];
      if (o >= 0) {
        ++object_area[o];
        ++truth_object[{t, o}];
      }
      if (l >= 0) ++truth_segment[{t, l}];
    }
  }
  for (const auto& [t, area] : truth_area) {
    if (t < 2) continue;
    double best_iou = 0;
    int most = 0, covered = 0;
    for (const auto& [k, v] : truth_object) {
      if (k.first != t) continue;
      covered += v;
      most = std::max(most, v);
      best_iou = std::max(best_iou, static_cast<double>(v) /
                                        (area + object_area[k.second] - v));
    }
    if (best_iou >= 0.5) {
      ++out.found;
    } else if (2 * most >= area) {
      int segment = -1, segment_overlap = 0;
      for (const auto& [k, v] : truth_segment) {
        if (k.first == t && v > segment_overlap) {
          segment_overlap = v;
          segment = k.second;
        }
      }
      bool spans = false;
      for (const auto& [k, v] : truth_segment)
        spans |= k.second == segment && k.first >= 2 && k.first != t &&
                 5 * v >= truth_area[k.first];
      ++(spans ? out.merged_in_segment : out.merged_by_joining);
    } else if (2 * covered >= area) {
      ++out.split;
    } else {
      ++(on_second.count(t) ? out.second_surface : out.uncovered);
    }
  }
  for (const auto& [o, area] : object_area) {
    int background = 0;
    for (const auto& [k, v] : truth_object)
      if (k.second == o && k.first < 2) background += v;
    out.false_objects += 2 * background >= area;
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace discern::objects_cv;
  int folds = 5;
  // The grid the shipped defaults were chosen from (docs/objects.md). Each
  // axis lists its previous default first, and ties keep the first
  // configuration unless --tie-clutter's scenes decide. Later stages ('|')
  // are applied over the earlier ones' choice: the joining rules' probes and
  // continuity and an object's largest size, then the supports' footprints,
  // options that the learn set mostly scores the same.
  std::string grid_spec =
      "structure.diversity_iou=0.3,0.5,0.4,0.2;"
      "min_convexity=0,-0.05,-0.1;segment_min_above=0.35,0.5;"
      "above_min_m=0.006,0.008;keep_no_depth=1,2;support_band_cells=3,2;"
      "split_jump=0.08,0,0.05,0.12|"
      "probe_cells=4,3,2;max_relative_jump=0.03,0.05;"
      "object_max_extent_m=0.6,0.4|"
      "flat_normal_deg=45,30,60;second_support=1,0";
  Segmenter segmenter = Segmenter::kStructureDiscovery;
  std::string dump;
  int clutter = 0, simple = 0;  // synthetic scenes, scored with the choice
  // Synthetic clutter scenes in every fold's selection set (seeds from
  // kTrainSeed on, apart from the reported scenes' 1..clutter).
  int train_clutter = 0;
  // Synthetic clutter scenes that decide only between configurations the
  // learn set scores the same (the same seeds as --train-clutter's); the
  // shipped defaults were chosen with 60.
  int tie_clutter = 60;
  constexpr int kTrainSeed = 1001;
  // The reported synthetic scenes' first seed (--seed=S: seeds S..S+N-1).
  int first_seed = 1;
  bool misses = false;  // --misses: how each synthetic object fares
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--folds=", 0) == 0) {
      folds = std::atoi(a.c_str() + 8);
    } else if (a.rfind("--grid=", 0) == 0) {
      grid_spec = a.substr(7);
    } else if (a.rfind("--clutter=", 0) == 0) {
      clutter = std::atoi(a.c_str() + 10);
    } else if (a.rfind("--train-clutter=", 0) == 0) {
      train_clutter = std::atoi(a.c_str() + 16);
    } else if (a.rfind("--tie-clutter=", 0) == 0) {
      tie_clutter = std::atoi(a.c_str() + 14);
    } else if (a.rfind("--seed=", 0) == 0) {
      first_seed = std::atoi(a.c_str() + 7);
    } else if (a.rfind("--simple=", 0) == 0) {
      simple = std::atoi(a.c_str() + 9);
    } else if (a == "--misses") {
      misses = true;
    } else if (a.rfind("--dump=", 0) == 0) {
      dump = a.substr(7);
    } else if (a == "--pipeline=tabletop") {
      segmenter = Segmenter::kTabletop;
    } else if (a == "--pipeline=hough" || a == "--pipeline=hough_mean_shift") {
      segmenter = Segmenter::kHoughMeanShift;
    } else if (a != "--pipeline=structure_discovery") {
      std::cerr << "objects_cv: unknown argument " << a << "\n";
      return 2;
    }
  }
  const char* data = std::getenv("DISCERN_DATA_DIR");
  if (data == nullptr) {
    std::cerr << "objects_cv: set DISCERN_DATA_DIR (../shared/data)\n";
    return 2;
  }
  absl::StatusOr<std::vector<std::vector<Config>>> stages =
      ParseStages(grid_spec);
  if (!stages.ok()) {
    std::cerr << stages.status() << "\n";
    return 2;
  }
  const int selection_clutter_count = std::max(train_clutter, tie_clutter);
  if (first_seed < 1 || (selection_clutter_count > 0 &&
                         first_seed < kTrainSeed + selection_clutter_count &&
                         first_seed + clutter > kTrainSeed)) {
    std::cerr << "objects_cv: --seed: the reported scenes must not share "
                 "seeds with the selection scenes (from "
              << kTrainSeed << ")\n";
    return 2;
  }
  absl::StatusOr<std::vector<CvScene>> scenes =
      LoadMosd(std::string(data) + "/mosd/learn", segmenter);
  if (!scenes.ok()) {
    std::cerr << scenes.status() << "\n";
    return 1;
  }
  // Synthetic clutter scenes of seeds kTrainSeed.., apart from the reported
  // scenes' 1..clutter.
  // Generated and segmented once for both uses: --train-clutter takes the
  // first train_clutter, --tie-clutter the first tie_clutter.
  auto selection_clutter = [&](int count) {
    std::vector<CvScene> out;
    for (int i = 0; i < count; ++i) {
      absl::StatusOr<discern::synth::SyntheticScene> sc =
          discern::synth::GenerateClutterScene(
              {.seed = static_cast<uint64_t>(kTrainSeed + i)});
      if (!sc.ok()) continue;
      absl::StatusOr<CvScene> prepared =
          Prepare("train_clutter_" + std::to_string(kTrainSeed + i), "clutter",
                  std::move(sc->frame), sc->instance_labels, segmenter);
      if (prepared.ok()) out.push_back(*std::move(prepared));
    }
    return out;
  };
  const std::vector<CvScene> selection =
      selection_clutter(selection_clutter_count);
  auto first = [&](int count) {
    return absl::MakeConstSpan(selection).first(
        std::min<size_t>(count, selection.size()));
  };
  const absl::Span<const CvScene> train_only = first(train_clutter);
  const absl::Span<const CvScene> tie_break = first(tie_clutter);
  std::cout << scenes->size() << " scenes (+" << train_only.size()
            << " synthetic clutter scenes in every selection set, "
            << tie_break.size() << " to break its ties), configurations";
  for (size_t i = 0; i < stages->size(); ++i)
    std::cout << (i == 0 ? " " : " then ") << (*stages)[i].size();
  std::cout << ", " << folds << " folds\n";
  absl::StatusOr<CvResult> r =
      CrossValidateStages(*scenes, *stages, folds, train_only, tie_break);
  if (!r.ok()) {
    std::cerr << r.status() << "\n";
    return 1;
  }
  for (int f = 0; f < r->folds; ++f)
    std::cout << "fold " << f << " chose " << ConfigName(r->chosen[f]) << "\n";
  std::cout << FormatPooled("held-out (the result)", r->held_out) << "\n";
  for (const auto& [cat, p] : r->held_out_by_category)
    std::cout << FormatPooled("  held-out " + cat, p) << "\n";
  std::cout << "chosen on all scenes: " << ConfigName(r->chosen_on_all) << "\n";
  std::cout << FormatPooled("chosen, in-sample", r->in_sample) << "\n";
  std::cout << FormatPooled("shipped defaults, all scenes", r->defaults)
            << "\n";
  // Synthetic scenes, never tuned on: the figures of the configuration chosen
  // on all learn scenes (the defaults, once shipped).
  absl::StatusOr<discern::objects::ObjectOptions> chosen =
      Apply(r->chosen_on_all);
  absl::StatusOr<discern::structure::StructureOptions> chosen_structure =
      ApplyStructure(r->chosen_on_all);
  if (!chosen.ok() || !chosen_structure.ok()) {
    std::cerr << (chosen.ok() ? chosen_structure.status() : chosen.status())
              << "\n";
    return 1;
  }
  for (const auto& [count, is_clutter] :
       {std::pair{simple, false}, std::pair{clutter, true}}) {
    std::vector<CvScene> synth_scenes;
    Misses missed;
    for (int i = first_seed; i < first_seed + count; ++i) {
      absl::StatusOr<discern::synth::SyntheticScene> sc =
          is_clutter ? discern::synth::GenerateClutterScene(
                           {.seed = static_cast<uint64_t>(i)})
                     : discern::synth::GenerateScene(
                           {.seed = static_cast<uint64_t>(i)});
      if (!sc.ok()) continue;
      absl::StatusOr<CvScene> prepared =
          Prepare((is_clutter ? "clutter_" : "synthetic_") + std::to_string(i),
                  is_clutter ? "clutter" : "synthetic", std::move(sc->frame),
                  sc->instance_labels, segmenter, *chosen_structure);
      if (prepared.ok() && misses) {
        // Objects on the second surface, or stacked on one that is.
        std::set<int> on_second;
        for (bool grew = true; grew;) {
          grew = false;
          for (const discern::synth::SceneObject& o : sc->objects)
            if (!on_second.count(o.id) &&
                (o.resting_on == 0 || on_second.count(o.resting_on)))
              grew = on_second.insert(o.id).second;
        }
        CountMisses(*prepared, *chosen, on_second, missed);
      }
      if (prepared.ok()) synth_scenes.push_back(*std::move(prepared));
    }
    std::vector<SceneScore> scores;
    for (const CvScene& sc : synth_scenes) {
      absl::StatusOr<SceneScore> one = Score(sc, *chosen);
      if (one.ok()) scores.push_back(*one);
    }
    std::vector<const SceneScore*> ptrs;
    for (const SceneScore& sc : scores) ptrs.push_back(&sc);
    if (!ptrs.empty())
      std::cout << FormatPooled(is_clutter ? "synthetic clutter, chosen"
                                           : "synthetic simple, chosen",
                                Pool(ptrs))
                << "\n";
    if (misses && !ptrs.empty()) {
      std::cout << "  objects: found " << missed.found << ", merged in the "
                << "scene segmentation " << missed.merged_in_segment
                << ", merged by joining " << missed.merged_by_joining
                << ", split " << missed.split << ", on the second surface "
                << missed.second_surface << ", uncovered " << missed.uncovered
                << "; false objects " << missed.false_objects << "\n";
    }
    if (!dump.empty()) {
      for (const CvScene& sc : synth_scenes) scenes->push_back(sc);
    }
  }
  // --dump=DIR: each scene's colour image with the chosen configuration's
  // objects filled and the ground-truth objects outlined.
  if (!dump.empty()) {
    absl::StatusOr<discern::objects::ObjectOptions> o = Apply(r->chosen_on_all);
    for (const CvScene& given : *scenes) {
      if (std::getenv("ONLY") && given.name != std::getenv("ONLY")) continue;
      // The learn scenes again with the chosen structure options (the
      // synthetic ones were prepared with them).
      absl::StatusOr<CvScene> again = given;
      if (!StructurePart(r->chosen_on_all).empty() &&
          given.name.rfind("learn", 0) == 0)
        again = Reprepare(given, *chosen_structure);
      if (!again.ok()) continue;
      const CvScene& s = *again;
      absl::StatusOr<discern::objects::ObjectSegmentation> seg =
          discern::objects::SegmentObjects(s.frame, s.structures, s.labels, *o,
                                           s.support);
      if (!seg.ok()) continue;
      cv::Mat bgr;
      cv::cvtColor(s.frame.color, bgr, cv::COLOR_RGB2BGR);
      for (int y = 0; y < bgr.rows; ++y)
        for (int x = 0; x < bgr.cols; ++x) {
          const int k = seg->object_labels.at<int32_t>(y, x);
          if (k < 0) continue;
          static const cv::Vec3b kPalette[] = {
              {255, 0, 0},   {0, 200, 0},   {0, 0, 255},   {255, 0, 255},
              {0, 255, 255}, {255, 255, 0}, {128, 0, 255}, {0, 128, 255}};
          const cv::Vec3b c = kPalette[k % 8];
          bgr.at<cv::Vec3b>(y, x) = bgr.at<cv::Vec3b>(y, x) * 0.3 + c * 0.7;
        }
      for (int id = 2; id < 40; ++id) {
        cv::Mat m = s.truth == id;
        if (cv::countNonZero(m) == 0) continue;
        std::vector<std::vector<cv::Point>> contours;
        cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        cv::drawContours(bgr, contours, -1, cv::Scalar(255, 255, 255), 1);
      }
      cv::imwrite(dump + "/" + s.name + ".png", bgr);
      // The colour image as given and the scene segmentation it was cut from
      // (one colour a segment), to tell the joining rules' merges from the
      // segmentation's.
      cv::Mat given_bgr, segments(s.labels.size(), CV_8UC3, cv::Scalar::all(0));
      cv::cvtColor(s.frame.color, given_bgr, cv::COLOR_RGB2BGR);
      cv::imwrite(dump + "/" + s.name + "_color.png", given_bgr);
      for (int y = 0; y < s.labels.rows; ++y)
        for (int x = 0; x < s.labels.cols; ++x) {
          const uint32_t l = static_cast<uint32_t>(s.labels.at<int32_t>(y, x));
          if (s.labels.at<int32_t>(y, x) < 0) continue;
          const uint32_t h = (l + 1) * 2654435761u;
          segments.at<cv::Vec3b>(y, x) = {static_cast<uint8_t>(h >> 24),
                                          static_cast<uint8_t>(h >> 16),
                                          static_cast<uint8_t>(h >> 8)};
        }
      cv::imwrite(dump + "/" + s.name + "_segments.png", segments);
    }
  }
  return 0;
}
