// Recognition on real textures: every ground-truth object of the whole mOSD
// learn set (45 scenes) is registered from its segment
// (BuildModelFromStructure), all in one recognizer; each scene's colour image
// is then warped by a known homography (rotation 20 degrees, scale 0.85, mild
// perspective) and recognised with the candidate regions a segmentation would
// give (the ground-truth object masks, warped too). A registered object counts
// as located when a detection of its model maps its outline within 3 px (every
// vertex) of the truth. Detections of other scenes' models are counted
// separately: mOSD scenes share physical objects, so they are not necessarily
// wrong.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/io/mosd.h"
#include "core/recognition/object_model.h"
#include "core/recognition/recognizer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/calib3d.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::recognition {
namespace {

struct Registered {
  int scene = 0;
  PixelBox box;
  std::vector<Eigen::Vector2f> outline;  // in the training crop
};

TEST(MosdRecognition,
     RegisteredSegmentsAreFoundUnderAKnownWarpAcrossTheLearnSet) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  const std::vector<std::string> files = io::ListMosdScenes(dir.string());
  ASSERT_EQ(files.size(), 45u);
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  std::vector<RgbdFrame> frames;
  std::map<int64_t, Registered> registered;
  int objects = 0, too_plain = 0;
  int64_t next_id = 1;
  std::vector<ObjectModel> models;
  for (size_t s = 0; s < files.size(); ++s) {
    ASSERT_OK_AND_ASSIGN(io::MosdScene scene, io::ReadMosdScene(files[s]));
    for (int k = io::kMosdFirstObjectLabel;
         k < io::kMosdFirstObjectLabel + scene.num_objects; ++k) {
      const cv::Mat mask = scene.object_labels == k;
      const cv::Rect r = cv::boundingRect(mask);
      if (r.area() == 0) continue;
      ++objects;
      Structure st;
      st.box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
      st.mask = mask(r).clone();
      absl::StatusOr<ObjectModel> m = BuildModelFromStructure(
          "learn" + std::to_string(scene.index) + "/" + std::to_string(k),
          scene.frame, st);
      if (!m.ok()) {
        ++too_plain;  // fewer than min_keypoints_per_view keypoints: a
                      // textureless object
        continue;
      }
      m->id = next_id++;
      registered[m->id] = {static_cast<int>(s), st.box, m->views[0].outline};
      models.push_back(*std::move(m));
    }
    RgbdFrame colour_only;
    colour_only.color = scene.frame.color;
    colour_only.color_format = scene.frame.color_format;
    colour_only.color_intrinsics = scene.frame.color_intrinsics;
    frames.push_back(std::move(colour_only));
  }
  ASSERT_OK(recognizer->AddModels(models));

  // Rotation by 20 degrees and scale 0.85 about the image centre, then a mild
  // perspective.
  const double a = 20.0 * CV_PI / 180.0, sc = 0.85;
  const cv::Matx33d similarity(sc * std::cos(a), -sc * std::sin(a), 0,
                               sc * std::sin(a), sc * std::cos(a), 0, 0, 0, 1);
  const cv::Matx33d to_centre(1, 0, -319.5, 0, 1, -239.5, 0, 0, 1),
      back(1, 0, 319.5, 0, 1, 239.5, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, 1.5e-4, -1.0e-4, 1);
  const cv::Matx33d h = back * perspective * similarity * to_centre;

  // The candidate regions a segmentation would give: every ground-truth
  // object's mask (textureless ones too), warped with the image.
  std::vector<std::vector<Structure>> regions(files.size());
  std::vector<RgbdFrame> warped(frames.size());
  for (size_t s = 0; s < files.size(); ++s) {
    warped[s] = frames[s];
    warped[s].color = cv::Mat();  // the copy shares the pixels otherwise
    cv::warpPerspective(frames[s].color, warped[s].color, cv::Mat(h),
                        frames[s].color.size());
    ASSERT_OK_AND_ASSIGN(io::MosdScene scene, io::ReadMosdScene(files[s]));
    cv::Mat labels;
    cv::warpPerspective(scene.object_labels, labels, cv::Mat(h),
                        scene.object_labels.size(), cv::INTER_NEAREST);
    for (int k = io::kMosdFirstObjectLabel;
         k < io::kMosdFirstObjectLabel + scene.num_objects; ++k) {
      const cv::Mat mask = labels == k;
      const cv::Rect r = cv::boundingRect(mask);
      if (r.area() == 0) continue;
      Structure st;
      st.box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
      st.mask = mask(r).clone();
      regions[s].push_back(std::move(st));
    }
  }

  struct Outcome {
    int located = 0, missed = 0, badly = 0, other_scene = 0;
    std::vector<int> located_sizes, missed_sizes;  // larger box side, px
  };
  auto run = [&](const RecognizeOptions& options, bool with_regions) {
    Outcome out;
    for (size_t s = 0; s < frames.size(); ++s) {
      absl::StatusOr<std::vector<Detection>> result = recognizer->Recognize(
          warped[s], options, with_regions ? &regions[s] : nullptr);
      EXPECT_OK(result.status());
      if (!result.ok()) return out;
      const std::vector<Detection>& found = *result;
      for (const Detection& d : found) {
        if (registered.at(d.model_id).scene != static_cast<int>(s))
          ++out.other_scene;
      }
      for (const auto& [id, reg] : registered) {
        if (reg.scene != static_cast<int>(s)) continue;
        double best = 1e9;
        for (const Detection& d : found) {
          if (d.model_id != id || d.quad.size() != reg.outline.size()) continue;
          double err = 0.0;
          for (size_t i = 0; i < reg.outline.size(); ++i) {
            const cv::Point2f p(reg.outline[i].x() + reg.box.x_min,
                                reg.outline[i].y() + reg.box.y_min);
            const double w = h(2, 0) * p.x + h(2, 1) * p.y + h(2, 2);
            const double tx = (h(0, 0) * p.x + h(0, 1) * p.y + h(0, 2)) / w;
            const double ty = (h(1, 0) * p.x + h(1, 1) * p.y + h(1, 2)) / w;
            err = std::max(err,
                           std::hypot(d.quad[i].x() - tx, d.quad[i].y() - ty));
          }
          best = std::min(best, err);
        }
        const int side = std::max(reg.box.width(), reg.box.height());
        if (best <= 3.0) {
          ++out.located;
          out.located_sizes.push_back(side);
        } else if (best < 1e9) {
          ++out.badly;
        } else {
          ++out.missed;
          out.missed_sizes.push_back(side);
        }
      }
    }
    return out;
  };
  const int n = static_cast<int>(registered.size());
  auto report = [&](const char* mode, const Outcome& o) {
    auto median = [](std::vector<int> v) {
      if (v.empty()) return 0;
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    printf(
        "mOSD learn (45 scenes), %s: %d objects, %d registered (%d too plain), "
        "%zu models in one index; located within 3 px %d/%d (%.1f %%), "
        "located worse %d, missed %d (median side %d px; located %d px); "
        "detections of other scenes' models %d\n",
        mode, objects, n, too_plain, models.size(), o.located, n,
        100.0 * o.located / std::max(1, n), o.badly, o.missed,
        median(o.missed_sizes), median(o.located_sizes), o.other_scene);
  };
  EXPECT_GE(n, objects / 2);

  // The defaults with the regions (as the service calls it): only the small
  // regions are doubled. DISCERN_MOSD_ALL_MODES=1 also measures the other
  // doubling modes (docs/recognition.md has the figures).
  const Outcome defaults = run(RecognizeOptions{}, true);
  report("defaults, regions given", defaults);
  // Measured 89/105 (84.8 %) with the defaults (regions up to 240 px
  // doubled), as with every region or the whole image doubled; 57.1 % with no
  // region doubled, 80.0 % with regions up to 160 px doubled.
  EXPECT_GE(defaults.located, (4 * n) / 5);

  if (std::getenv("DISCERN_MOSD_ALL_MODES") != nullptr) {
    RecognizeOptions everything;
    everything.double_max_region_px = 100000;
    everything.max_doubled_area_fraction = 16;
    RecognizeOptions never;
    never.sift.double_image = false;
    report("every region doubled", run(everything, true));
    report("no region doubled", run(never, true));
    report("whole image doubled", run(everything, false));
    report("whole image undoubled (defaults, no regions)",
           run(RecognizeOptions{}, false));
    for (int px : {120, 160, 240, 320}) {
      RecognizeOptions o;
      o.double_max_region_px = px;
      report(absl::StrCat("regions up to ", px, " px doubled").c_str(),
             run(o, true));
    }
  }
}

}  // namespace
}  // namespace discern::recognition
