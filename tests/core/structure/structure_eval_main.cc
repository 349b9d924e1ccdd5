// structure_eval: runs DiscoverStructures on the whole mOSD learn set (from
// DISCERN_DATA_DIR) and on a fixed set of synthetic scenes, once per
// configuration given on the command line, and prints the found rates (scene
// segmentation, mask IoU and PASCAL box), recall@10 and median time, overall
// and per category. Used to choose the defaults on the whole learn set (never
// per scene).
//
//   structure_eval "" "merge_iou=0.8,w_color=2"      # "" = the defaults
//   structure_eval --synthetic-only ...
//   structure_eval --seeds=24 ...                     # synthetic seeds 1..N
//   (default 12)
// STRUCTURE_EVAL_VERBOSE=1 prints per-frame timings; STRUCTURE_EVAL_TOP=N the
// top N structures and every object's best IoUs; STRUCTURE_EVAL_DUMP=dir writes
// images.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "core/eval/dataset_evaluation.h"
#include "core/eval/metrics.h"
#include "core/io/mosd.h"
#include "core/structure/structure.h"
#include "core/structure/structure_options.h"
#include "core/synth/scene_generator.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace {

struct Item {
  std::string name;
  discern::RgbdFrame frame;
  cv::Mat labels;
  std::string category;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace discern;
  bool synthetic_only = false, mosd_only = false;
  int seeds = 12;
  std::vector<std::string> configs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--synthetic-only") {
      synthetic_only = true;
    } else if (a.rfind("--seeds=", 0) == 0) {
      seeds = std::atoi(a.c_str() + 8);
    } else if (a == "--mosd-only") {
      mosd_only = true;
    } else {
      configs.push_back(a);
    }
  }
  if (configs.empty()) configs.push_back("");
  std::vector<Item> items;
  if (!synthetic_only) {
    const char* dir = std::getenv("DISCERN_DATA_DIR");
    if (dir != nullptr) {
      for (const std::string& path :
           io::ListMosdScenes(std::string(dir) + "/mosd/learn")) {
        absl::StatusOr<io::MosdScene> s = io::ReadMosdScene(path);
        if (!s.ok()) {
          std::cerr << path << ": " << s.status() << "\n";
          return 1;
        }
        items.push_back(
            {path, s->frame, s->object_labels, "mosd_" + s->category});
      }
    }
  }
  if (!mosd_only) {
    for (uint64_t seed = 1; seed <= static_cast<uint64_t>(seeds); ++seed) {
      absl::StatusOr<synth::SyntheticScene> s =
          synth::GenerateScene({.seed = seed});
      if (!s.ok()) {
        std::cerr << "seed " << seed << ": " << s.status() << "\n";
        return 1;
      }
      items.push_back({"seed" + std::to_string(seed), s->frame,
                       s->instance_labels, "synthetic"});
    }
  }
  std::cerr << items.size() << " frames\n";
  for (const std::string& config : configs) {
    structure::StructureOptions options;
    for (absl::string_view kv :
         absl::StrSplit(config, ',', absl::SkipEmpty())) {
      std::vector<std::string> p = absl::StrSplit(kv, '=');
      double v = 0;
      if (p.size() != 2 || !absl::SimpleAtod(p[1], &v)) {
        std::cerr << "bad override " << kv << "\n";
        return 1;
      }
      if (absl::Status s = structure::SetStructureOption(options, p[0], v);
          !s.ok()) {
        std::cerr << s << "\n";
        return 1;
      }
    }
    eval::DatasetEvaluation mosd, synthetic;
    for (const Item& item : items) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::clock_t c0 = std::clock();
      absl::StatusOr<structure::StructureResult> r =
          structure::DiscoverStructures(item.frame, options);
      const double ms = std::chrono::duration<double, std::milli>(
                            std::chrono::steady_clock::now() - t0)
                            .count();
      const double cpu_ms =
          1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      if (!r.ok()) {
        std::cerr << item.name << ": " << r.status() << "\n";
        return 1;
      }
      eval::GroundTruth gt{.object_labels = item.labels,
                           .category = item.category};
      absl::StatusOr<eval::FrameEvaluation> e =
          eval::EvaluateFrame(gt, r->structures, r->scene_labels);
      if (!e.ok()) {
        std::cerr << item.name << ": " << e.status() << "\n";
        return 1;
      }
      if (std::getenv("STRUCTURE_EVAL_VERBOSE")) {
        std::cerr << item.name << " found " << e->found_mask << "/"
                  << e->objects.size() << " " << ms << " ms wall, " << cpu_ms
                  << " ms cpu:";
        for (const StageTiming& t : r->timings)
          std::cerr << " " << t.stage << "=" << t.ms;
        std::cerr << " structures=" << r->structures.size() << "\n";
      }
      if (const char* top = std::getenv("STRUCTURE_EVAL_TOP")) {
        // The top structures: score, size, source, and the ground-truth label
        // (1 table, >= 2 objects) they overlap best with its mask IoU.
        double max_label = 0;
        cv::minMaxLoc(item.labels, nullptr, &max_label);
        const int nl = static_cast<int>(max_label) + 1;
        std::vector<int> label_px(nl, 0);
        for (int y = 0; y < item.labels.rows; ++y)
          for (int x = 0; x < item.labels.cols; ++x)
            if (int l = item.labels.at<int32_t>(y, x); l > 0) ++label_px[l];
        const size_t ntop =
            std::min<size_t>(std::atoi(top), r->structures.size());
        for (size_t k = 0; k < ntop; ++k) {
          const Structure& st = r->structures[k];
          std::vector<int> inter(nl, 0);
          for (int y = 0; y < st.mask.rows; ++y)
            for (int x = 0; x < st.mask.cols; ++x)
              if (st.mask.at<uint8_t>(y, x)) {
                const int l =
                    item.labels.at<int32_t>(y + st.box.y_min, x + st.box.x_min);
                if (l > 0) ++inter[l];
              }
          int best = 0;
          double best_iou = 0;
          for (int l = 1; l < nl; ++l) {
            if (label_px[l] == 0) continue;
            const double iou = static_cast<double>(inter[l]) /
                               (label_px[l] + st.pixel_count - inter[l]);
            if (iou > best_iou) best_iou = iou, best = l;
          }
          std::cerr << "  #" << k << " score=" << st.score
                    << " px=" << st.pixel_count << " mod=" << int(st.modality)
                    << " k=" << st.threshold_k << " best_label=" << best
                    << " iou=" << best_iou;
          for (const auto& [name, v] : st.features)
            if (name == "log_phi_regionlet" || name == "log_children" ||
                name == "subregionlets" || name == "score_position" ||
                name == "demoted" || name == "plane_rms_m")
              std::cerr << " " << name << "=" << v;
          std::cerr << " c=" << st.centroid.transpose()
                    << " n=" << st.box3d.axes.col(2).transpose();
          std::cerr << "\n";
        }
        for (const eval::ObjectEvaluation& ob : e->objects) {
          std::cerr << "  object " << ob.id << " px=" << ob.pixel_count
                    << " seg_iou=" << ob.segmentation_mask_iou
                    << " struct_iou=" << ob.structures_mask_iou
                    << " first_match=" << ob.first_mask_match << "\n";
          if (ob.found_mask) continue;
          // A missed object: the structures holding a tenth of it, with the
          // share of it they own in the scene segmentation.
          for (size_t k = 0; k < r->structures.size(); ++k) {
            const Structure& st = r->structures[k];
            int inter = 0, owned = 0;
            for (int y = 0; y < st.mask.rows; ++y)
              for (int x = 0; x < st.mask.cols; ++x) {
                if (!st.mask.at<uint8_t>(y, x) ||
                    item.labels.at<int32_t>(y + st.box.y_min,
                                            x + st.box.x_min) != ob.id)
                  continue;
                ++inter;
                owned += r->scene_labels.at<int32_t>(y + st.box.y_min,
                                                     x + st.box.x_min) ==
                         static_cast<int>(k);
              }
            if (inter < 0.1 * ob.pixel_count) continue;
            std::cerr << "    #" << k << " score=" << st.score
                      << " px=" << st.pixel_count << " mod=" << int(st.modality)
                      << " k=" << st.threshold_k << " iou="
                      << static_cast<double>(inter) /
                             (ob.pixel_count + st.pixel_count - inter)
                      << " share="
                      << static_cast<double>(inter) / ob.pixel_count
                      << " owned_share="
                      << static_cast<double>(owned) / ob.pixel_count;
            for (const auto& [name, v] : st.features)
              if (name == "log_phi_regionlet" || name == "log_children" ||
                  name == "subregionlets" || name == "score_position" ||
                  name == "demoted" || name == "covered_fraction")
                std::cerr << " " << name << "=" << v;
            std::cerr << "\n";
          }
        }
      }
      if (const char* dump = std::getenv("STRUCTURE_EVAL_DUMP")) {
        // Scene segmentation (top 10 structures bright) beside the colour
        // image, for inspection.
        cv::Mat vis = synth::ColorizeLabels(r->scene_labels + 2);
        cv::Mat rgb = item.frame.color.clone(), out;
        for (size_t k = 0; k < std::min<size_t>(10, r->structures.size());
             ++k) {
          const Structure& st = r->structures[k];
          cv::rectangle(rgb,
                        cv::Rect(st.box.x_min, st.box.y_min, st.box.width(),
                                 st.box.height()),
                        cv::Scalar(255, 255 - 25 * k, 0), 2);
        }
        cv::hconcat(rgb, vis, out);
        cv::cvtColor(out, out, cv::COLOR_RGB2BGR);
        std::string base = item.name.substr(item.name.find_last_of('/') + 1);
        cv::imwrite(std::string(dump) + "/" + base + ".png", out);
      }
      (item.category == "synthetic" ? synthetic : mosd).Add(*e, ms);
    }
    std::cout << "== config: " << (config.empty() ? "(defaults)" : config)
              << "\n";
    for (const eval::DatasetEvaluation* d : {&mosd, &synthetic}) {
      if (d->overall().frames == 0) continue;
      const eval::EvalSummary sum = eval::Summarize(*d);
      std::cout << "any-structure found (mask/box): "
                << 100 * sum.overall.found_mask_rate_structures << " / "
                << 100 * sum.overall.found_box_rate_structures << "\n";
    }
    if (mosd.overall().frames > 0) std::cout << eval::FormatTable(mosd);
    if (synthetic.overall().frames > 0)
      std::cout << eval::FormatTable(synthetic);
    std::cout.flush();
  }
  return 0;
}
