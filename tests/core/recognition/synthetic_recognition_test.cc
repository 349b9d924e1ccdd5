// Recognition accuracy on seeded synthetic scenes: the acceptance
// figures (projected corners within 3 px of the truth in >= 95 % of the cases,
// no detection in backgrounds without the object).

#include <cstdio>
#include <vector>

#include "core/recognition/object_model.h"
#include "core/recognition/recognizer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/status_matchers.h"

namespace discern::recognition {
namespace {

RgbdFrame RgbFrame(const cv::Mat& rgb) {
  RgbdFrame frame;
  frame.color = rgb;
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = KinectIntrinsics();
  return frame;
}

// Three ways to search the frame: the defaults on the whole frame (not doubled:
// 640 px is above double_max_region_px), the whole frame doubled (Lowe's), and
// the defaults with the object's region given, as a segmentation would (its
// box, doubled when its larger side is at most 240 px; the empty background is
// searched in the same box).
enum class Search { kWholeFrame, kWholeFrameDoubled, kObjectRegion };

class SyntheticRecognition : public ::testing::TestWithParam<Search> {};

const char* SearchName(Search s) {
  switch (s) {
    case Search::kWholeFrame:
      return "WholeFrame";
    case Search::kWholeFrameDoubled:
      return "WholeFrameDoubled";
    case Search::kObjectRegion:
      return "ObjectRegion";
  }
  return "";
}

TEST_P(SyntheticRecognition, CornersWithin3PxIn95PercentAndNoFalseDetections) {
  RecognizeOptions options;
  if (GetParam() == Search::kWholeFrameDoubled)
    options.double_max_region_px = 100000;
  constexpr int kCases = 40;
  const cv::Size object_size(240, 180);
  int located = 0, found = 0, empty_backgrounds_clean = 0;
  double worst_located_error = 0.0;
  for (int seed = 1; seed <= kCases; ++seed) {
    ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
    // The object and two distractor objects are registered.
    const cv::Mat object = testing::Texture(object_size, 1000 + seed, 40);
    ASSERT_OK_AND_ASSIGN(
        ObjectModel model,
        BuildModel("object", {TrainingImage{.image = object}}));
    model.id = 1;
    ASSERT_OK(recognizer->AddModel(model));
    for (int d = 0; d < 2; ++d) {
      ASSERT_OK_AND_ASSIGN(
          ObjectModel other,
          BuildModel(
              "distractor" + std::to_string(d),
              {TrainingImage{.image = testing::Texture(
                                 object_size, 5000 + 10 * seed + d, 40)}}));
      other.id = 2 + d;
      ASSERT_OK(recognizer->AddModel(other));
    }
    const cv::Mat background = testing::Texture({640, 480}, 9000 + seed, 120);
    const testing::SyntheticScene scene =
        testing::PasteObject(object, background, 77 + seed);

    std::vector<Structure> regions(1);
    const cv::Rect r =
        cv::boundingRect(scene.true_corners) & cv::Rect(0, 0, 640, 480);
    regions[0].box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
    const std::vector<Structure>* given =
        GetParam() == Search::kObjectRegion ? &regions : nullptr;
    ASSERT_OK_AND_ASSIGN(
        std::vector<Detection> with,
        recognizer->Recognize(RgbFrame(scene.frame_rgb), options, given));
    double best_error = 1e9;
    for (const Detection& d : with) {
      if (d.model_id != 1 || d.quad.size() != 4) continue;
      double err = 0.0;
      for (int i = 0; i < 4; ++i) {
        err = std::max<double>(
            err, std::hypot(d.quad[i].x() - scene.true_corners[i].x,
                            d.quad[i].y() - scene.true_corners[i].y));
      }
      best_error = std::min(best_error, err);
    }
    if (best_error < 1e9) ++found;
    if (best_error <= 3.0) {
      ++located;
      worst_located_error = std::max(worst_located_error, best_error);
    } else {
      printf("seed %d: %s (max corner error %.1f px, %zu detections)\n", seed,
             best_error < 1e9 ? "located badly" : "not found", best_error,
             with.size());
    }
    ASSERT_OK_AND_ASSIGN(
        std::vector<Detection> without,
        recognizer->Recognize(RgbFrame(background), options, given));
    if (without.empty()) {
      ++empty_backgrounds_clean;
    } else {
      printf(
          "seed %d: %zu detection(s) in the background alone (first: %s, %d "
          "inliers)\n",
          seed, without.size(), without[0].label.c_str(),
          without[0].inlier_count);
    }
  }
  printf(
      "synthetic (%s): %d/%d located within 3 px (%.1f %%), %d/%d "
      "found, worst "
      "located error %.2f px; "
      "%d/%d backgrounds without detections\n",
      SearchName(GetParam()), located, kCases, 100.0 * located / kCases, found,
      kCases, worst_located_error, empty_backgrounds_clean, kCases);
  EXPECT_GE(located, (95 * kCases + 99) / 100);
  EXPECT_EQ(empty_backgrounds_clean, kCases);
}

INSTANTIATE_TEST_SUITE_P(Searches, SyntheticRecognition,
                         ::testing::Values(Search::kWholeFrame,
                                           Search::kWholeFrameDoubled,
                                           Search::kObjectRegion),
                         [](const ::testing::TestParamInfo<Search>& info) {
                           return SearchName(info.param);
                         });

}  // namespace
}  // namespace discern::recognition
