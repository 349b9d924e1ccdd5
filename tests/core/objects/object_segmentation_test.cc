// Roles and the object segmentation on synthetic tabletop scenes, whose exact
// ground truth gives the segments: each test hands SegmentObjects a scene
// segmentation made from the ground truth (whole, or cut in ways a real
// segmentation cuts), so that what is checked is the role and joining logic
// itself, not the segmentation before it.

#include "core/objects/object_segmentation.h"

#include <map>
#include <set>

#include "Eigen/Geometry"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/synth/clutter_generator.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/testing/status_matchers.h"

namespace discern::objects {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// One Structure per value of `segments` (>= 0), ranked by value.
std::vector<Structure> StructuresOf(const cv::Mat& segments, int count) {
  std::vector<Structure> out(count);
  std::vector<PixelBox> boxes(count,
                              PixelBox{segments.cols, segments.rows, -1, -1});
  for (int y = 0; y < segments.rows; ++y) {
    for (int x = 0; x < segments.cols; ++x) {
      const int s = segments.at<int32_t>(y, x);
      if (s < 0) continue;
      PixelBox& b = boxes[s];
      b.x_min = std::min(b.x_min, x);
      b.y_min = std::min(b.y_min, y);
      b.x_max = std::max(b.x_max, x);
      b.y_max = std::max(b.y_max, y);
    }
  }
  for (int s = 0; s < count; ++s) {
    Structure& st = out[s];
    st.rank = s;
    st.box = boxes[s];
    if (st.box.empty()) continue;
    st.mask = cv::Mat(st.box.height(), st.box.width(), CV_8UC1, cv::Scalar(0));
    for (int y = st.box.y_min; y <= st.box.y_max; ++y)
      for (int x = st.box.x_min; x <= st.box.x_max; ++x)
        if (segments.at<int32_t>(y, x) == s) {
          st.mask.at<uint8_t>(y - st.box.y_min, x - st.box.x_min) = 255;
          ++st.pixel_count;
        }
  }
  return out;
}

// The ground truth as a segmentation: segment = label (0 background, 1 table,
// 2.. objects).
cv::Mat TruthSegments(const synth::SyntheticScene& scene) {
  cv::Mat seg;
  scene.instance_labels.convertTo(seg, CV_32SC1);
  return seg;
}

// SegmentObjects on the scene's ground truth as its segmentation, one
// structure per label.
absl::StatusOr<ObjectSegmentation> SegmentTruth(
    const synth::SyntheticScene& scene, const ObjectOptions& options = {}) {
  const cv::Mat seg = TruthSegments(scene);
  return SegmentObjects(
      scene.frame,
      StructuresOf(seg, 2 + static_cast<int>(scene.objects.size())), seg,
      options);
}

// The best IoU of ground-truth object `id` against the objects, and which
// object gives it (-1 none).
double BestObjectIoU(const cv::Mat& truth, int id, const cv::Mat& objects,
                     int* which = nullptr) {
  std::map<int, int> inter;
  std::map<int, int> area;
  int gt = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) {
      const int o = objects.at<int32_t>(y, x);
      const bool in = truth.at<int32_t>(y, x) == id;
      gt += in;
      if (o < 0) continue;
      ++area[o];
      if (in) ++inter[o];
    }
  double best = 0.0;
  if (which != nullptr) *which = -1;
  for (const auto& [o, i] : inter) {
    const double iou = static_cast<double>(i) / (gt + area[o] - i);
    if (iou > best) {
      best = iou;
      if (which != nullptr) *which = o;
    }
  }
  return best;
}

TEST(ObjectSegmentationTest, GroundTruthSegmentsGetTheirRoles) {
  // From the frame's geometry alone, on 12 scenes: the table is SUPPORT, the
  // wall and floor BACKGROUND; an object is never either, and every OBJECT
  // structure is a ground-truth object.
  int object_structures = 0, objects = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    const cv::Mat seg = TruthSegments(scene);
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation out, SegmentTruth(scene));
    ASSERT_TRUE(out.support.found) << "seed " << seed;
    objects += out.object_count;
    for (const Structure& s : out.structures) {
      if (s.box.empty()) continue;
      // The structure's ground-truth label: its mask's majority.
      std::map<int, int> votes;
      for (int y = s.box.y_min; y <= s.box.y_max; ++y)
        for (int x = s.box.x_min; x <= s.box.x_max; ++x)
          if (s.mask.at<uint8_t>(y - s.box.y_min, x - s.box.x_min))
            ++votes[seg.at<int32_t>(y, x)];
      int label = -1, most = 0;
      for (const auto& [l, c] : votes)
        if (c > most) most = c, label = l;
      if (label == 1) {
        EXPECT_EQ(s.role, StructureRole::kSupport) << "seed " << seed;
      } else if (label == 0) {
        EXPECT_EQ(s.role, StructureRole::kBackground) << "seed " << seed;
      } else {
        EXPECT_NE(s.role, StructureRole::kSupport) << "seed " << seed;
        EXPECT_NE(s.role, StructureRole::kBackground) << "seed " << seed;
        object_structures += s.role == StructureRole::kObject;
      }
    }
  }
  EXPECT_EQ(object_structures, objects);
  EXPECT_GT(objects, 40);
}

TEST(ObjectSegmentationTest, EveryGroundTruthObjectBecomesOneObject) {
  // Whole ground-truth segments: one object each, covering it (the cut to
  // points above the support loses only the bottom rim and holes), each pixel
  // in at most one object, object masks and object_labels agreeing.
  int truth_objects = 0, recovered = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    const cv::Mat seg = TruthSegments(scene);
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation out, SegmentTruth(scene));
    for (const synth::SceneObject& o : scene.objects) {
      ++truth_objects;
      const double iou = BestObjectIoU(seg, o.id, out.object_labels);
      recovered += iou >= 0.8;
    }
    for (int i = 0; i < out.object_count; ++i) {
      const Structure& s = out.structures[i];
      EXPECT_EQ(s.role, StructureRole::kObject);
      int agree = 0;
      for (int y = s.box.y_min; y <= s.box.y_max; ++y)
        for (int x = s.box.x_min; x <= s.box.x_max; ++x)
          if (s.mask.at<uint8_t>(y - s.box.y_min, x - s.box.x_min)) {
            EXPECT_EQ(out.object_labels.at<int32_t>(y, x), i);
            ++agree;
          }
      EXPECT_EQ(agree, s.pixel_count);
    }
  }
  // Measured: 54 of 56; two touching cylinders of one scene are joined (their
  // contact, seen from above, reads as flat at the probe distance).
  EXPECT_GE(recovered, truth_objects * 95 / 100)
      << recovered << " of " << truth_objects;
}

TEST(ObjectSegmentationTest, HalvesOfAnObjectAreJoined) {
  // Each object's segment cut in two at its box's middle column (as an image
  // segmentation cuts a two-coloured or shaded object): the halves meet at a
  // flat or convex edge without a depth jump and are joined again.
  int truth_objects = 0, joined = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    cv::Mat seg = TruthSegments(scene);
    int n = 2 + static_cast<int>(scene.objects.size());
    for (const synth::SceneObject& o : scene.objects) {
      const int mid = (o.box.x_min + o.box.x_max) / 2;
      const int half = n++;
      for (int y = o.box.y_min; y <= o.box.y_max; ++y)
        for (int x = mid; x <= o.box.x_max; ++x)
          if (seg.at<int32_t>(y, x) == o.id) seg.at<int32_t>(y, x) = half;
    }
    ASSERT_OK_AND_ASSIGN(
        ObjectSegmentation out,
        SegmentObjects(scene.frame, StructuresOf(seg, n), seg));
    const cv::Mat truth = TruthSegments(scene);
    for (const synth::SceneObject& o : scene.objects) {
      ++truth_objects;
      joined += BestObjectIoU(truth, o.id, out.object_labels) >= 0.8;
    }
  }
  // Measured: all but a few halves are joined (a half that the cut leaves
  // with too little contact, e.g. a sphere's thin sliver, stays apart).
  EXPECT_GE(joined, truth_objects * 9 / 10)
      << joined << " of " << truth_objects;
}

TEST(ObjectSegmentationTest, StackedBoxesStayApart) {
  // A box standing on another box meets it at a concave edge: two objects,
  // each the best match of its box.
  int stacked = 0, apart = 0;
  for (uint64_t seed = 1; seed <= 60 && stacked < 6; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    std::vector<std::pair<int, int>> pairs;
    for (const synth::SceneObject& o : scene.objects)
      if (o.resting_on >= 2 && o.visible_pixel_count > 3000)
        pairs.emplace_back(o.id, o.resting_on);
    if (pairs.empty()) continue;
    const cv::Mat seg = TruthSegments(scene);
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation out, SegmentTruth(scene));
    for (const auto& [top, bottom] : pairs) {
      ++stacked;
      int top_object = -1, bottom_object = -1;
      const double top_iou =
          BestObjectIoU(seg, top, out.object_labels, &top_object);
      const double bottom_iou =
          BestObjectIoU(seg, bottom, out.object_labels, &bottom_object);
      apart +=
          top_iou >= 0.5 && bottom_iou >= 0.5 && top_object != bottom_object;
    }
  }
  ASSERT_GT(stacked, 0);
  EXPECT_EQ(apart, stacked);
}

// Pairs of ground-truth objects (labels >= 2) that touch along at least 30
// 4-neighbour pixel pairs, each object of at least 1500 pixels.
std::vector<std::pair<int, int>> TouchingPairs(const cv::Mat& truth) {
  std::map<std::pair<int, int>, int> touching;
  for (int y = 0; y + 1 < truth.rows; ++y)
    for (int x = 0; x + 1 < truth.cols; ++x) {
      const int a = truth.at<int32_t>(y, x);
      for (const int b :
           {truth.at<int32_t>(y, x + 1), truth.at<int32_t>(y + 1, x)})
        if (a >= 2 && b >= 2 && a != b)
          ++touching[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<std::pair<int, int>> out;
  for (const auto& [pair, contact] : touching) {
    if (contact >= 30 && cv::countNonZero(truth == pair.first) >= 1500 &&
        cv::countNonZero(truth == pair.second) >= 1500)
      out.push_back(pair);
  }
  return out;
}

// Calls fn(scene, truth, a, b) for every touching pair (TouchingPairs) of
// the clutter scenes of seeds 1-10.
template <typename Fn>
void ForTouchingPairsOfClutter(Fn&& fn) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateClutterScene({.seed = seed}));
    const cv::Mat truth = TruthSegments(scene);
    for (const auto& [a, b] : TouchingPairs(truth)) fn(scene, truth, a, b);
  }
}

// Whether objects `a` and `b` of `truth`, handed over as one segment, come
// out as two objects that each find theirs (IoU >= 0.5).
absl::StatusOr<bool> ComeApart(const synth::SyntheticScene& scene,
                               const cv::Mat& truth, int a, int b,
                               const ObjectOptions& options) {
  cv::Mat seg = truth.clone();
  seg.setTo(a, truth == b);
  DISCERN_ASSIGN_OR_RETURN(
      ObjectSegmentation out,
      SegmentObjects(
          scene.frame,
          StructuresOf(seg, 2 + static_cast<int>(scene.objects.size())), seg,
          options));
  int oa = -1, ob = -1;
  const bool found_a = BestObjectIoU(truth, a, out.object_labels, &oa) >= 0.5;
  const bool found_b = BestObjectIoU(truth, b, out.object_labels, &ob) >= 0.5;
  return found_a && found_b && oa != ob;
}

TEST(ObjectSegmentationTest, ObjectsInOneSegmentComeApartAtDepthJumps) {
  // Two touching objects of a clutter scene given as one segment (as an image
  // segmentation merges them when they look alike): where one stands in front
  // of the other, the segment's cells above the support are cut at the depth
  // jump between them and each object is found on its own. Side by side, with
  // no jump where they touch, they stay one; so without the cut (split_jump
  // 0) no pair comes apart at all.
  int pairs = 0, apart = 0, apart_without_cut = 0;
  ObjectOptions no_cut;
  no_cut.split_jump = 0.0;
  ForTouchingPairsOfClutter([&](const synth::SyntheticScene& scene,
                                const cv::Mat& truth, int a, int b) {
    ++pairs;
    ASSERT_OK_AND_ASSIGN(const bool with_cut,
                         ComeApart(scene, truth, a, b, ObjectOptions{}));
    ASSERT_OK_AND_ASSIGN(const bool without,
                         ComeApart(scene, truth, a, b, no_cut));
    apart += with_cut;
    apart_without_cut += without;
  });
  ASSERT_GT(pairs, 10);
  EXPECT_EQ(apart_without_cut, 0);
  // Measured: 8 of 48 pairs (the others touch side by side, or the one in
  // front is too thin for its own piece).
  EXPECT_GE(apart, 7) << apart << " of " << pairs;
}

TEST(ObjectSegmentationTest, ColourRegionsPartObjectsOfOneSegment) {
  // The same touching pairs of clutter scenes as one segment: with
  // color_split_k, a segment's pieces are also cut along chromaticity regions,
  // and objects of different colours that touch without a depth jump come
  // apart where the default parts only those one in front of another. A
  // monochrome frame (one byte a pixel) has no chromaticities: there the
  // option changes nothing.
  int pairs = 0, apart = 0, apart_default = 0, apart_mono = 0;
  ObjectOptions colour;
  colour.color_split_k = 2000;
  ForTouchingPairsOfClutter([&](const synth::SyntheticScene& scene,
                                const cv::Mat& truth, int a, int b) {
    std::map<int, Rgb8> color_of;
    for (const synth::SceneObject& o : scene.objects) color_of[o.id] = o.color;
    if (color_of[a] == color_of[b]) return;
    ++pairs;
    ASSERT_OK_AND_ASSIGN(const bool with_colour,
                         ComeApart(scene, truth, a, b, colour));
    ASSERT_OK_AND_ASSIGN(const bool by_default,
                         ComeApart(scene, truth, a, b, ObjectOptions{}));
    synth::SyntheticScene mono = scene;
    cv::cvtColor(scene.frame.color, mono.frame.color, cv::COLOR_RGB2GRAY);
    mono.frame.color_format = ColorFormat::kMono8;
    ASSERT_OK_AND_ASSIGN(const bool in_mono,
                         ComeApart(mono, truth, a, b, colour));
    apart += with_colour;
    apart_default += by_default;
    apart_mono += in_mono;
  });
  ASSERT_GT(pairs, 10);
  // Measured: 24 of 44 pairs with color_split_k 2000, 7 by default.
  EXPECT_GE(apart, 22) << apart << " of " << pairs;
  EXPECT_GE(apart, apart_default + 12) << apart_default << " by default";
  EXPECT_EQ(apart_mono, apart_default);
}

TEST(ObjectSegmentationTest, ColourRegionsKeepTexturedObjectsWhole) {
  // Whole ground-truth segments of simple scenes, whose objects are striped,
  // checkered or noise-textured as often as plain: with color_split_k the
  // regions of one object's texture are joined again (fragments, convex or
  // flat contacts), and each object is still found whole.
  ObjectOptions colour;
  colour.color_split_k = 2000;
  int truth_objects = 0, recovered = 0, recovered_default = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    const cv::Mat seg = TruthSegments(scene);
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation out, SegmentTruth(scene, colour));
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation def, SegmentTruth(scene));
    for (const synth::SceneObject& o : scene.objects) {
      ++truth_objects;
      recovered += BestObjectIoU(seg, o.id, out.object_labels) >= 0.8;
      recovered_default += BestObjectIoU(seg, o.id, def.object_labels) >= 0.8;
    }
  }
  // Measured: 54 of 56, as by default.
  EXPECT_GE(recovered, truth_objects * 95 / 100)
      << recovered << " of " << truth_objects;
  EXPECT_GE(recovered, recovered_default - 1)
      << recovered_default << " by default";
}

TEST(ObjectSegmentationTest, ObjectsOnASecondSurfaceAreFound) {
  // Clutter scenes with a shelf or a second table: what stands on it is found
  // (IoU >= 0.5) with a second support, and is not above the one support
  // without it. No object comes from the background (wall, floor, furniture:
  // one segment of label 0).
  int on_second = 0, found = 0, found_without = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateClutterScene({.seed = seed}));
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation with, SegmentTruth(scene));
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation without,
                         SegmentTruth(scene, {.second_support = 0}));
    for (const synth::SceneObject& o : scene.objects) {
      if (o.resting_on != 0) continue;
      ++on_second;
      found +=
          BestObjectIoU(scene.instance_labels, o.id, with.object_labels) >= 0.5;
      found_without += BestObjectIoU(scene.instance_labels, o.id,
                                     without.object_labels) >= 0.5;
    }
    EXPECT_LT(BestObjectIoU(scene.instance_labels, 0, with.object_labels), 0.05)
        << "seed " << seed;
  }
  ASSERT_GT(on_second, 0);
  EXPECT_EQ(found_without, 0);
  // Measured: 8 of the 10 objects on a second surface in seeds 1-6.
  EXPECT_EQ(on_second, 10);
  EXPECT_GE(found, 8);
}

// Also with the range camera 2.5 cm beside the colour camera (a Kinect's
// baseline), where several points fall into one grid cell at every depth edge.
TEST(ObjectSegmentationTest, ResultsAreIdenticalForAnyThreadCount) {
  for (const auto& [seed, baseline_m] :
       {std::pair<uint64_t, double>{4, 0.0}, {9, 0.0}, {9, 0.025}}) {
    ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                         synth::GenerateScene({.seed = seed}));
    scene.frame.range_to_color = Eigen::Translation3d(baseline_m, 0.0, 0.0) *
                                 Eigen::Isometry3d::Identity();
    const int n = 2 + static_cast<int>(scene.objects.size());
    const cv::Mat seg = TruthSegments(scene);
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation one,
                         SegmentObjects(scene.frame, StructuresOf(seg, n), seg,
                                        {.num_threads = 1}));
    ASSERT_OK_AND_ASSIGN(ObjectSegmentation three,
                         SegmentObjects(scene.frame, StructuresOf(seg, n), seg,
                                        {.num_threads = 3}));
    SCOPED_TRACE(absl::StrCat("seed ", seed, ", baseline ", baseline_m, " m"));
    ASSERT_GT(one.object_count, 0);
    ASSERT_EQ(one.structures.size(), three.structures.size());
    EXPECT_EQ(one.object_count, three.object_count);
    EXPECT_EQ(cv::countNonZero(one.object_labels != three.object_labels), 0);
    EXPECT_EQ(cv::countNonZero(one.labels != three.labels), 0);
    for (size_t i = 0; i < one.structures.size(); ++i) {
      EXPECT_EQ(one.structures[i].role, three.structures[i].role);
      EXPECT_EQ(one.structures[i].features, three.structures[i].features);
    }
  }
}

TEST(ObjectSegmentationTest, ColourOnlyFrameHasUnknownRolesAndNoObjects) {
  ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                       synth::GenerateScene({.seed = 3}));
  RgbdFrame frame = scene.frame;
  frame.range_kind = RangeKind::kNone;
  frame.depth = cv::Mat();
  const cv::Mat seg = TruthSegments(scene);
  ASSERT_OK_AND_ASSIGN(
      ObjectSegmentation out,
      SegmentObjects(
          frame, StructuresOf(seg, 2 + static_cast<int>(scene.objects.size())),
          seg));
  EXPECT_EQ(out.object_count, 0);
  EXPECT_FALSE(out.support.found);
  for (const Structure& s : out.structures)
    EXPECT_EQ(s.role, StructureRole::kUnknown);
  EXPECT_EQ(cv::countNonZero(out.object_labels >= 0), 0);
}

TEST(ObjectSegmentationTest, SupportHintIsUsed) {
  // A plane pipeline's support plane replaces the search: the table given is
  // the table found.
  ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                       synth::GenerateScene({.seed = 5}));
  Eigen::Vector4f table = Eigen::Vector4f::Zero();
  for (const synth::ScenePlane& p : scene.planes)
    if (p.name == "table") table = p.coefficients.cast<float>();
  const cv::Mat seg = TruthSegments(scene);
  const int n = 2 + static_cast<int>(scene.objects.size());
  ASSERT_OK_AND_ASSIGN(ObjectSegmentation found,
                       SegmentObjects(scene.frame, StructuresOf(seg, n), seg));
  EXPECT_LT((found.support.plane - table).norm(), 0.02);
  ASSERT_OK_AND_ASSIGN(
      ObjectSegmentation hinted,
      SegmentObjects(scene.frame, StructuresOf(seg, n), seg, {}, table));
  EXPECT_EQ(hinted.support.plane, table);
  EXPECT_EQ(hinted.object_count, found.object_count);
}

TEST(ObjectSegmentationTest, BadInputIsRefusedByName) {
  ASSERT_OK_AND_ASSIGN(synth::SyntheticScene scene,
                       synth::GenerateScene({.seed = 2}));
  EXPECT_THAT(
      SegmentObjects(scene.frame, {}, cv::Mat(10, 10, CV_32SC1)),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("labels")));
  ObjectOptions o;
  EXPECT_THAT(SetObjectOption(o, "no_such", 1),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("objects.no_such")));
  EXPECT_THAT(SetObjectOption(o, "cell_px", 0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("objects.cell_px")));
  EXPECT_THAT(SetObjectOption(o, "cell_px", 1.5),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("not an integer")));
  ASSERT_OK(SetObjectOption(o, "max_height_m", 0.1));
  EXPECT_THAT(SetObjectOption(o, "above_min_m", 0.15),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("must be below objects.max_height_m")));
  EXPECT_EQ(o.cell_px, ObjectOptions().cell_px);  // unchanged on error
  ASSERT_OK(SetObjectOption(o, "min_convexity", 0.1));
  EXPECT_EQ(o.min_convexity, 0.1);
  EXPECT_THAT(SetObjectOption(o, "color_split_k", -1.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("objects.color_split_k")));
  EXPECT_EQ(ListObjectOptions().size(), 29u);
}

}  // namespace
}  // namespace discern::objects
