#include "core/recognition/recognizer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "core/common/status_macros.h"
#include "core/recognition/object_model.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/calib3d.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::recognition {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

RgbdFrame GrayFrame(const cv::Mat& gray) {
  RgbdFrame frame;
  frame.color = gray;
  frame.color_format = ColorFormat::kMono8;
  frame.color_intrinsics = {.width = gray.cols,
                            .height = gray.rows,
                            .fx = 500.0,
                            .fy = 500.0,
                            .cx = (gray.cols - 1) / 2.0,
                            .cy = (gray.rows - 1) / 2.0};
  return frame;
}

RgbdFrame RgbFrame(const cv::Mat& rgb) {
  RgbdFrame frame;
  frame.color = rgb;
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = KinectIntrinsics();
  return frame;
}

ObjectModel TexModel(int64_t id, uint64_t seed, cv::Size size = {160, 120}) {
  absl::StatusOr<ObjectModel> m =
      BuildModel("tex" + std::to_string(seed),
                 {TrainingImage{.image = testing::Texture(size, seed, 40)}});
  EXPECT_TRUE(m.ok()) << m.status();
  m->id = id;
  return *m;
}

double MaxCornerError(const Detection& d,
                      const std::vector<cv::Point2f>& truth) {
  double err = 0.0;
  for (size_t i = 0; i < truth.size() && i < d.quad.size(); ++i) {
    err = std::max<double>(err, std::hypot(d.quad[i].x() - truth[i].x,
                                           d.quad[i].y() - truth[i].y));
  }
  return err;
}

TEST(RecognizeOptions, DefaultsAreValidAndBadValuesNameTheField) {
  RecognizeOptions o;
  EXPECT_OK(Validate(o));
  EXPECT_DOUBLE_EQ(o.ratio_threshold, 0.8);
  o.ratio_threshold = 0.0;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("ratio_threshold")));
  o = {};
  o.min_cluster_votes = 2;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("min_cluster_votes")));
  o = {};
  o.sift.sigma = 0.1;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("sift.sigma")));
}

TEST(RecognizeOptions, SetByNameCoversEveryListedOption) {
  RecognizeOptions o;
  ASSERT_OK(SetRecognizeOption(o, "ratio_threshold", 0.7));
  EXPECT_DOUBLE_EQ(o.ratio_threshold, 0.7);
  ASSERT_OK(SetRecognizeOption(o, "min_inliers", 12));
  EXPECT_EQ(o.min_inliers, 12);
  ASSERT_OK(SetRecognizeOption(o, "use_candidate_regions", 0));
  EXPECT_FALSE(o.use_candidate_regions);
  ASSERT_OK(SetRecognizeOption(o, "sift.double_image", 0));
  EXPECT_FALSE(o.sift.double_image);
  EXPECT_THAT(SetRecognizeOption(o, "no_such_option", 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("no_such_option")));
  EXPECT_THAT(SetRecognizeOption(o, "min_inliers", 12.5),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("whole")));
  EXPECT_THAT(SetRecognizeOption(o, "ratio_threshold", 1.5),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ratio_threshold must be in (0, 1]")));
  // Every listed option can be set to its own default and to its range's
  // bounds (the lower one only when closed), and nothing outside the range.
  const std::vector<OptionInfo> list = ListRecognizeOptions();
  EXPECT_GE(list.size(), 20u);
  for (const OptionInfo& info : list) {
    RecognizeOptions fresh;
    EXPECT_OK(SetRecognizeOption(fresh, info.name, info.default_value))
        << info.name;
    EXPECT_FALSE(info.doc.empty()) << info.name;
    EXPECT_LE(info.min_value, info.default_value) << info.name;
    EXPECT_LE(info.default_value, info.max_value) << info.name;
    EXPECT_OK(SetRecognizeOption(fresh, info.name, info.max_value))
        << info.name;
    EXPECT_FALSE(SetRecognizeOption(fresh, info.name, info.max_value + 1).ok())
        << info.name;
    EXPECT_EQ(SetRecognizeOption(fresh, info.name, info.min_value).ok(),
              !info.min_exclusive)
        << info.name;
    if (info.integer) {
      EXPECT_FALSE(
          SetRecognizeOption(fresh, info.name, info.default_value + 0.5).ok())
          << info.name;
    }
  }
  // The open lower bounds are the ones the fields document as (min, max].
  for (const OptionInfo& info : list) {
    if (info.name == "ratio_threshold") EXPECT_TRUE(info.min_exclusive);
    if (info.name == "flann_checks") {
      EXPECT_FALSE(info.min_exclusive);
      EXPECT_TRUE(info.integer);
      EXPECT_EQ(info.min_value, 1);
      EXPECT_EQ(info.max_value, 10000);
    }
  }
}

TEST(Recognizer, AddRemoveAndErrors) {
  EXPECT_THAT(
      Recognizer::Create({.kdtree_count = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kdtree_count")));
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  ObjectModel m = TexModel(0, 1);
  EXPECT_THAT(r->AddModel(m),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("id")));
  m.id = 5;
  ASSERT_OK(r->AddModel(m));
  EXPECT_THAT(r->AddModel(m),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("5")));
  EXPECT_THAT(r->RemoveModel(6),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("6")));
  EXPECT_THAT(r->RenameModel(6, "x"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("6")));
  EXPECT_EQ(r->ModelCount(), 1);
  EXPECT_EQ(r->DescriptorCount(), m.KeypointCount());
  ASSERT_OK(r->RemoveModel(5));
  EXPECT_EQ(r->ModelCount(), 0);
  EXPECT_EQ(r->DescriptorCount(), 0);
  EXPECT_EQ(r->SegmentCount(), 0);
}

TEST(Recognizer, IndexGrowsBySegmentsOfGeometricSize) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  int total = 0;
  for (int i = 1; i <= 16; ++i) {
    ObjectModel m = TexModel(i, 100 + i);
    total += m.KeypointCount();
    ASSERT_OK(r->AddModel(m));
    // Bentley-Saxe merging keeps O(log n) segments.
    EXPECT_LE(r->SegmentCount(),
              static_cast<int>(std::ceil(std::log2(i + 1))) + 2)
        << i << " models";
  }
  EXPECT_EQ(r->DescriptorCount(), total);
  EXPECT_EQ(r->ModelIds().size(), 16u);
}

TEST(Recognizer, AddModelsInBulkIsAllOrNothing) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  std::vector<ObjectModel> models = {TexModel(1, 201), TexModel(2, 202),
                                     TexModel(3, 203)};
  ASSERT_OK(r->AddModels(models));
  EXPECT_EQ(r->ModelCount(), 3);
  EXPECT_EQ(r->SegmentCount(), 1);
  std::vector<ObjectModel> clash = {TexModel(4, 204), TexModel(2, 205)};
  EXPECT_THAT(r->AddModels(clash),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("2")));
  EXPECT_EQ(r->ModelCount(), 3);  // model 4 was not added either
  clash[1].views.clear();
  clash[1].id = 5;
  EXPECT_THAT(r->AddModels(clash), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("models[1]")));
}

TEST(Recognizer, FindsSeveralObjectsAndInstancesInOneFrame) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 21, 40);
  const cv::Mat b = testing::Texture({160, 120}, 22, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ObjectModel mb = *BuildModel("b", {TrainingImage{.image = b}});
  ma.id = 1;
  mb.id = 2;
  ASSERT_OK(r->AddModel(ma));
  ASSERT_OK(r->AddModel(mb));
  ASSERT_OK(r->AddModel(TexModel(3, 23)));  // registered, not in the frame
  cv::Mat frame = testing::Texture({640, 480}, 24, 100);
  const auto s1 = testing::PasteWithHomography(
      a, frame, testing::Similarity(a, {120, 110}, 20, 1.0), 1);
  const auto s2 = testing::PasteWithHomography(
      a, s1.frame_rgb, testing::Similarity(a, {500, 120}, -35, 0.9), 2);
  const auto s3 = testing::PasteWithHomography(
      b, s2.frame_rgb, testing::Similarity(b, {320, 360}, 170, 1.2), 3);
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       r->Recognize(RgbFrame(s3.frame_rgb)));
  ASSERT_EQ(found.size(), 3u);
  int a_count = 0, b_count = 0;
  for (const Detection& d : found) {
    if (d.model_id == 1) {
      ++a_count;
      EXPECT_LT(std::min(MaxCornerError(d, s1.true_corners),
                         MaxCornerError(d, s2.true_corners)),
                3.0);
    } else if (d.model_id == 2) {
      ++b_count;
      EXPECT_EQ(d.label, "b");
      EXPECT_LT(MaxCornerError(d, s3.true_corners), 3.0);
    }
    EXPECT_GE(d.inlier_count, 10);
  }
  EXPECT_EQ(a_count, 2);
  EXPECT_EQ(b_count, 1);
  EXPECT_GE(found[0].confidence, found[1].confidence);
  EXPECT_GE(found[1].confidence, found[2].confidence);
}

TEST(Recognizer, CandidateRegionsRestrictTheSearchAndNameTheStructure) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 31, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ma.id = 1;
  ASSERT_OK(r->AddModel(ma));
  const auto scene = testing::PasteWithHomography(
      a, testing::Texture({640, 480}, 32, 100),
      testing::Similarity(a, {420, 300}, 15, 1.1), 4);
  std::vector<Structure> regions(2);
  regions[0].box = {20, 20, 199, 199};    // elsewhere
  regions[1].box = {320, 210, 529, 399};  // around the object, with a mask
  regions[1].mask = cv::Mat(regions[1].box.height(), regions[1].box.width(),
                            CV_8UC1, cv::Scalar(255));
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       r->Recognize(RgbFrame(scene.frame_rgb), {}, &regions));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].structure, 1);
  EXPECT_LT(MaxCornerError(found[0], scene.true_corners), 3.0);
  // Only the far region: SIFT never sees the object.
  std::vector<Structure> far(regions.begin(), regions.begin() + 1);
  ASSERT_OK_AND_ASSIGN(found,
                       r->Recognize(RgbFrame(scene.frame_rgb), {}, &far));
  EXPECT_TRUE(found.empty());
  // ... unless the regions are switched off; the detection then overlaps no
  // given structure.
  RecognizeOptions whole;
  whole.use_candidate_regions = false;
  ASSERT_OK_AND_ASSIGN(found,
                       r->Recognize(RgbFrame(scene.frame_rgb), whole, &far));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].structure, -1);
  // A region whose mask disagrees with its box.
  std::vector<Structure> bad(1);
  bad[0].box = {0, 0, 9, 9};
  bad[0].mask = cv::Mat::zeros(5, 5, CV_8UC1);
  EXPECT_THAT(r->Recognize(RgbFrame(scene.frame_rgb), {}, &bad),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("candidate_regions[0].mask")));
}

// Doubling is applied per search area: a small region's crop is doubled (the
// finest keypoints, which a small object needs), a large region is searched at
// the original resolution, and double_max_region_px / sift.double_image move
// the line.
TEST(Recognizer, SmallRegionsAreDoubledAndLargeOnesAreNot) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat small = testing::Texture({160, 120}, 71, 40);
  const cv::Mat large = testing::Texture({160, 120}, 72, 40);
  ObjectModel ms = *BuildModel("small", {TrainingImage{.image = small}});
  ms.id = 1;
  ObjectModel ml = *BuildModel("large", {TrainingImage{.image = large}});
  ml.id = 2;
  ASSERT_OK(r->AddModels({ms, ml}));
  // The small object at half its training size (80x60 px), the large one at
  // 1.6x (256x192 px).
  const auto first = testing::PasteWithHomography(
      large, testing::Texture({640, 480}, 73, 100),
      testing::Similarity(large, {420, 260}, -10, 1.6), 5);
  const auto scene = testing::PasteWithHomography(
      small, first.frame_rgb, testing::Similarity(small, {120, 120}, 20, 0.5),
      6);
  std::vector<Structure> regions(2);
  regions[0].box = {60, 70, 179, 169};    // 120x100 around the small object
  regions[1].box = {270, 130, 569, 389};  // 300x260 around the large one
  auto inliers = [&](const RecognizeOptions& o, int64_t id) {
    absl::StatusOr<std::vector<Detection>> found =
        r->Recognize(RgbFrame(scene.frame_rgb), o, &regions);
    EXPECT_OK(found.status());
    int n = 0;
    if (!found.ok()) return n;
    for (const Detection& d : *found) {
      if (d.model_id != id) continue;
      EXPECT_LT(
          MaxCornerError(d, id == 1 ? scene.true_corners : first.true_corners),
          3.0);
      n = std::max(n, d.inlier_count);
    }
    return n;
  };
  RecognizeOptions never;
  never.sift.double_image = false;
  RecognizeOptions all;
  all.double_max_region_px = 100000;
  all.max_doubled_area_fraction = 16;
  const RecognizeOptions defaults;
  const int small_default = inliers(defaults, 1),
            small_never = inliers(never, 1), small_all = inliers(all, 1);
  const int large_default = inliers(defaults, 2),
            large_never = inliers(never, 2), large_all = inliers(all, 2);
  printf(
      "small object inliers: default %d, never doubled %d, all doubled %d; "
      "large: %d, %d, %d\n",
      small_default, small_never, small_all, large_default, large_never,
      large_all);
  // The small region is doubled by default, as when everything is.
  EXPECT_GT(small_default, small_never + 5);
  EXPECT_GE(small_default, (9 * small_all) / 10);
  // A large object has keypoints enough at the original resolution (its
  // region is searched undoubled by default; the crops differ from the other
  // modes', hence a few inliers more or less).
  EXPECT_GE(large_default, 30);
  EXPECT_GE(large_never, 30);
  EXPECT_NEAR(large_default, large_never, large_never / 10);
  // A line below the small region's size doubles nothing.
  RecognizeOptions tight;
  tight.double_max_region_px = 50;
  EXPECT_EQ(inliers(tight, 1), small_never);
  // So does a doubling budget smaller than the small region's crop (120x100
  // with dilation and margins: 168x148 px, 8 % of the frame).
  RecognizeOptions poor;
  poor.max_doubled_area_fraction = 0.05;
  EXPECT_EQ(inliers(poor, 1), small_never);
  poor.max_doubled_area_fraction = 0.1;
  EXPECT_EQ(inliers(poor, 1), small_default);
}

TEST(Recognizer, CentroidAndExtentComeFromTheRangeData) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 41, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ma.id = 1;
  ASSERT_OK(r->AddModel(ma));
  const auto scene = testing::PasteWithHomography(
      a, testing::Texture({640, 480}, 42, 100),
      testing::Similarity(a, {320, 240}, 0, 1.0), 5);
  // The object is a fronto-parallel card at 0.8 m in front of a wall at 2 m.
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(2.0f));
  depth(cv::Rect(240, 180, 160, 120)).setTo(0.8f);
  const RgbdFrame frame =
      MakeRegisteredFrame(scene.frame_rgb, depth, KinectIntrinsics());
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found, r->Recognize(frame));
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found[0];
  ASSERT_TRUE(d.has_3d);
  EXPECT_NEAR(d.centroid.z(), 0.8f, 1e-3f);
  EXPECT_NEAR(d.centroid.x(), 0.0f, 0.01f);
  EXPECT_NEAR(d.centroid.y(), 0.0f, 0.01f);
  // 160 px at 0.8 m and f = 525 px is 0.244 m wide; the 5-95 % spread of a
  // uniform card is 90 % of it.
  EXPECT_NEAR(d.extent.x(), 0.9f * 160 * 0.8f / 525, 0.01f);
  EXPECT_NEAR(d.extent.z(), 0.0f, 1e-3f);
  // The box holds the quad (corners within 3 px of (240, 180) and (399, 299)),
  // rounded outwards.
  EXPECT_NEAR(d.box.x_min, 240, 3);
  EXPECT_NEAR(d.box.y_max, 299, 3);
}

TEST(Recognizer, EmptyIndexAndBadFrames) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat rgb = testing::Texture({640, 480}, 51, 60);
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> none,
                       r->Recognize(RgbFrame(rgb)));
  EXPECT_TRUE(none.empty());
  RgbdFrame bad = RgbFrame(rgb);
  bad.color_intrinsics.width = 100;
  EXPECT_EQ(r->Recognize(bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  RecognizeOptions o;
  o.knn = 1;
  EXPECT_THAT(r->Recognize(RgbFrame(rgb), o),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("knn")));
}

TEST(Recognizer, SameFrameGivesTheSameDetections) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 61, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ma.id = 1;
  ASSERT_OK(r->AddModel(ma));
  const auto scene =
      testing::PasteObject(a, testing::Texture({640, 480}, 62, 100), 63);
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> x,
                       r->Recognize(RgbFrame(scene.frame_rgb)));
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> y,
                       r->Recognize(RgbFrame(scene.frame_rgb)));
  ASSERT_EQ(x.size(), 1u);
  ASSERT_EQ(y.size(), 1u);
  EXPECT_EQ(x[0].inlier_count, y[0].inlier_count);
  EXPECT_EQ(x[0].quad, y[0].quad);
}

TEST(Recognizer, ConcurrentRecognitionWhileModelsAreAddedAndRemoved) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 71, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ma.id = 1;
  ASSERT_OK(r->AddModel(ma));
  const auto scene = testing::PasteWithHomography(
      a, testing::Texture({640, 480}, 72, 100),
      testing::Similarity(a, {300, 200}, 40, 1.0), 6);
  const RgbdFrame frame = RgbFrame(scene.frame_rgb);
  std::vector<ObjectModel> others;
  for (int i = 0; i < 6; ++i) others.push_back(TexModel(100 + i, 700 + i));
  std::atomic<int> failures{0};
  std::thread writer([&] {
    for (const ObjectModel& m : others) {
      if (!r->AddModel(m).ok()) ++failures;
    }
    for (int i = 0; i < 3; ++i) {
      if (!r->RemoveModel(100 + i).ok()) ++failures;
    }
  });
  std::vector<std::thread> readers;
  for (int t = 0; t < 2; ++t) {
    readers.emplace_back([&] {
      for (int i = 0; i < 3; ++i) {
        absl::StatusOr<std::vector<Detection>> d = r->Recognize(frame);
        if (!d.ok() || d->size() != 1 || (*d)[0].model_id != 1) ++failures;
      }
    });
  }
  writer.join();
  for (auto& t : readers) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(r->ModelCount(), 4);
}

TEST(Recognizer, RenamedAndRemovedModelsShowInDetections) {
  ASSERT_OK_AND_ASSIGN(auto r, Recognizer::Create());
  const cv::Mat a = testing::Texture({160, 120}, 81, 40);
  ObjectModel ma = *BuildModel("a", {TrainingImage{.image = a}});
  ma.id = 9;
  ASSERT_OK(r->AddModel(ma));
  ASSERT_OK(r->AddModel(TexModel(10, 82)));
  const auto scene =
      testing::PasteObject(a, testing::Texture({640, 480}, 83, 100), 84);
  ASSERT_OK(r->RenameModel(9, "cereal"));
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       r->Recognize(RgbFrame(scene.frame_rgb)));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].label, "cereal");
  ASSERT_OK(r->RemoveModel(9));
  ASSERT_OK_AND_ASSIGN(found, r->Recognize(RgbFrame(scene.frame_rgb)));
  EXPECT_TRUE(found.empty());
}

// The box of images/box.png found in images/box_in_scene.png, the scene
// resized by `scale` (pixel centres map as x' = (x + 0.5) scale - 0.5).
void ExpectBoxFound(const std::vector<Detection>& found, double scale) {
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found[0];
  EXPECT_EQ(d.label, "box");
  EXPECT_EQ(d.model_id, 7);
  ASSERT_EQ(d.quad.size(), 4u);
  std::vector<cv::Point2f> quad;
  for (const auto& p : d.quad) quad.emplace_back(p.x(), p.y());
  printf(
      "box at scale %.1f: %d inliers, confidence %.3f, quad (%.1f, %.1f) "
      "(%.1f, %.1f) (%.1f, %.1f) (%.1f, %.1f)\n",
      scale, d.inlier_count, d.confidence, quad[0].x, quad[0].y, quad[1].x,
      quad[1].y, quad[2].x, quad[2].y, quad[3].x, quad[3].y);
  auto at = [scale](float x, float y) {
    return cv::Point2f(static_cast<float>((x + 0.5) * scale - 0.5),
                       static_cast<float>((y + 0.5) * scale - 0.5));
  };
  // Hand-measured on the image (pixels): points on the box's visible face (its
  // top-left corner, the "BASTONCINI" lettering, the "PAN DUCALE" label, the
  // photo of the biscuits, the visible lower-left part) must be inside the
  // quad; points on the rice box, the book, the bag below and the wall to the
  // left must not.
  for (const cv::Point2f p : {at(125, 170), at(140, 215), at(175, 205),
                              at(215, 240), at(240, 280), at(105, 258)}) {
    EXPECT_GT(cv::pointPolygonTest(quad, p, false), 0)
        << "box point " << p << " not inside the quad";
  }
  for (const cv::Point2f p :
       {at(310, 240), at(300, 100), at(150, 330), at(60, 200)}) {
    EXPECT_LT(cv::pointPolygonTest(quad, p, false), 0)
        << "clutter point " << p << " inside the quad";
  }
  // The box's top-left corner, measured at (119, 162), is the quad's first
  // vertex (the image's (0, 0)).
  EXPECT_NEAR(quad[0].x, at(119, 162).x, 6.0 * scale);
  EXPECT_NEAR(quad[0].y, at(119, 162).y, 6.0 * scale);
  EXPECT_GE(d.inlier_count, 30);
  EXPECT_GT(d.confidence, 0.5);
  EXPECT_LE(d.confidence, 1.0);
  EXPECT_FALSE(d.has_3d);
  EXPECT_EQ(d.structure, -1);
}

absl::StatusOr<std::vector<Detection>> FindBox(const cv::Mat& box,
                                               const cv::Mat& scene) {
  DISCERN_ASSIGN_OR_RETURN(ObjectModel model,
                           BuildModel("box", {TrainingImage{.image = box}}));
  model.id = 7;
  DISCERN_ASSIGN_OR_RETURN(auto recognizer, Recognizer::Create());
  DISCERN_RETURN_IF_ERROR(recognizer->AddModel(model));
  return recognizer->Recognize(GrayFrame(scene));
}

// images/box.png and images/box_in_scene.png, grey; the test is skipped
// without the shared data.
class BoxPairTest : public ::testing::Test {
 protected:
  void SetUp() override {
    DISCERN_REQUIRE_DATA(box_path, "images/box.png");
    DISCERN_REQUIRE_DATA(scene_path, "images/box_in_scene.png");
    box_ = cv::imread(box_path.string(), cv::IMREAD_GRAYSCALE);
    scene_ = cv::imread(scene_path.string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(box_.empty());
    ASSERT_FALSE(scene_.empty());
  }
  cv::Mat box_, scene_;
};

TEST_F(BoxPairTest, FindsBoxInClutteredScene) {
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found, FindBox(box_, scene_));
  ExpectBoxFound(found, 1.0);
}

// Images over sift.max_pixels are searched scaled down to it (SIFT cannot be
// interrupted, so one call must stay short), with their keypoints mapped back:
// the box is still found, and where it is, in a scene five times the size
// (2560x1920; its first octave would have 19.7 MP doubled) and by a model
// registered from a photo four times the size (1296x892, 4.6 MP doubled).
TEST_F(BoxPairTest, FindsBoxInSceneOverThePixelBudget) {
  cv::Mat large_scene;
  cv::resize(scene_, large_scene, cv::Size(), 5.0, 5.0, cv::INTER_CUBIC);
  ASSERT_LT(SiftBaseScale(large_scene.size(), SiftOptions{}), 1.0);
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       FindBox(box_, large_scene));
  ExpectBoxFound(found, 5.0);
}

TEST_F(BoxPairTest, FindsBoxByModelOverThePixelBudget) {
  cv::Mat large_box;
  cv::resize(box_, large_box, cv::Size(), 4.0, 4.0, cv::INTER_CUBIC);
  ASSERT_LT(SiftBaseScale(large_box.size(), SiftOptions{}), 2.0);
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       FindBox(large_box, scene_));
  ExpectBoxFound(found, 1.0);
}

// The homography of a planar model (w x h pixels) seen by a 1024x768 camera
// (f = 800 px) tilted `tilt_deg` out of plane about an axis at `axis_deg` in
// the plane, turned `roll_deg` in the image, at the distance that shows it at
// `scale` times its size when facing the camera.
cv::Matx33d ViewHomography(int w, int h, double tilt_deg, double axis_deg,
                           double roll_deg, double scale) {
  const double f = 800.0, deg = M_PI / 180.0;
  const cv::Vec3d axis(std::cos(axis_deg * deg), std::sin(axis_deg * deg), 0);
  cv::Matx33d tilt, roll;
  cv::Rodrigues(axis * (tilt_deg * deg), tilt);
  cv::Rodrigues(cv::Vec3d(0, 0, roll_deg * deg), roll);
  const cv::Matx33d r = roll * tilt;
  const double z = f / scale;
  const cv::Matx33d k(f, 0, 511.5, 0, f, 383.5, 0, 0, 1);
  // Model pixel (u, v) -> plane point (u - w/2, v - h/2, 0) -> camera.
  const cv::Matx33d rt(r(0, 0), r(0, 1), 0, r(1, 0), r(1, 1), 0, r(2, 0),
                       r(2, 1), z);
  const cv::Matx33d centre(1, 0, -w / 2.0, 0, 1, -h / 2.0, 0, 0, 1);
  return k * rt * centre;
}

// Recognition under strong viewpoint change, as in the Oxford affine
// sequences: the box photo warped by views tilted 0-50 degrees out of plane,
// turned in the image and at scales 0.5-2, over a textured background.
// Each detection's quad (the model's outline through the refined homography)
// must lie within 3 px of the true projection at every vertex in 95 % of the
// views. Measured: 32 of 32, the worst 2.9 px (with three views per tilt and
// scale, 47 of 48, the worst 5.3 px).
TEST_F(BoxPairTest, QuadCornersStayWithin3PxUnderStrongViewpointChange) {
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{.image = box_}}));
  model.id = 3;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  const std::vector<Eigen::Vector2f>& outline = model.views[0].outline;
  cv::RNG rng(20261224);
  int views = 0, within = 0, found = 0;
  double worst = 0.0;
  for (double tilt : {0.0, 20.0, 35.0, 50.0}) {
    for (double scale : {0.5, 1.0, 1.5, 2.0}) {
      for (int k = 0; k < 2; ++k) {
        const double axis = rng.uniform(0.0, 180.0);
        const double roll = rng.uniform(-30.0, 30.0);
        const cv::Matx33d hm =
            ViewHomography(box_.cols, box_.rows, tilt, axis, roll, scale);
        // Background: smoothed noise, a texture with keypoints of its own.
        cv::Mat scene(768, 1024, CV_8UC1);
        rng.fill(scene, cv::RNG::UNIFORM, 0, 256);
        cv::GaussianBlur(scene, scene, cv::Size(0, 0), 3.0);
        cv::warpPerspective(box_, scene, hm, scene.size(), cv::INTER_LINEAR,
                            cv::BORDER_TRANSPARENT);
        ++views;
        ASSERT_OK_AND_ASSIGN(std::vector<Detection> got,
                             recognizer->Recognize(GrayFrame(scene)));
        if (got.empty() || got[0].quad.size() != outline.size()) continue;
        ++found;
        double err = 0.0;
        for (size_t i = 0; i < outline.size(); ++i) {
          const cv::Vec3d p = hm * cv::Vec3d(outline[i].x(), outline[i].y(), 1);
          err = std::max(err, std::hypot(got[0].quad[i].x() - p[0] / p[2],
                                         got[0].quad[i].y() - p[1] / p[2]));
        }
        worst = std::max(worst, err);
        within += err <= 3.0;
        if (err > 3.0)
          printf("  tilt %.0f, scale %.1f, axis %.0f, roll %.0f: %.2f px\n",
                 tilt, scale, axis, roll, err);
      }
    }
  }
  printf(
      "viewpoint change: %d views, %d found, %d within 3 px, worst %.2f px\n",
      views, found, within, worst);
  EXPECT_GE(within, views * 95 / 100) << within << " of " << views;
}

}  // namespace
}  // namespace discern::recognition
