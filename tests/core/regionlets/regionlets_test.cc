#include <algorithm>
#include <map>

#include "core/regionlets/build_regionlets.h"
#include "core/regionlets/frame_data.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::regionlets {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

synth::SyntheticScene Scene(synth::SensorRig rig, uint64_t seed = 3) {
  absl::StatusOr<synth::SyntheticScene> s =
      synth::GenerateScene({.seed = seed, .sensors = rig});
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

// The ground-truth instances as an image segmentation (label = instance id).
segmentation::Segmentation ImageTruth(const cv::Mat& labels) {
  segmentation::Segmentation seg;
  seg.k = 1.0;
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  seg.num_segments = static_cast<int>(max_label) + 1;
  seg.labels.assign(labels.begin<int32_t>(), labels.end<int32_t>());
  return seg;
}

// The same instances as a range segmentation: each range point takes the
// instance of the pixel it projects to (-1 when it is not visible).
segmentation::Segmentation RangeTruth(const FrameData& data,
                                      const cv::Mat& labels) {
  segmentation::Segmentation seg = ImageTruth(labels);
  seg.labels.assign(data.cloud.size(), -1);
  for (size_t i = 0; i < data.cloud.size(); ++i) {
    if (data.pixel_of_point[i] >= 0) {
      seg.labels[i] = labels.ptr<int32_t>(0)[data.pixel_of_point[i]];
    }
  }
  return seg;
}

double IoUWithLabel(const Regionlet& r, const cv::Mat& labels, int id) {
  int inter = 0;
  const int truth = cv::countNonZero(labels == id);
  for (int32_t p : r.pixels) inter += labels.ptr<int32_t>(0)[p] == id;
  return static_cast<double>(inter) /
         (static_cast<double>(truth) + r.pixels.size() - inter);
}

// Range segments reach the right pixels through the one Z-buffer painting,
// and image segments the right points, for each sensor set-up.
void CheckSetUp(const synth::SensorRig& rig, double min_iou) {
  const synth::SyntheticScene scene = Scene(rig);
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const segmentation::Segmentation image = ImageTruth(scene.instance_labels);
  const segmentation::Segmentation range =
      RangeTruth(data, scene.instance_labels);
  ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> rs,
                       BuildRegionlets(data, {{Modality::kRange, &range}},
                                       {.min_pixels = 50, .min_points = 3}));
  int checked = 0;
  for (const synth::SceneObject& obj : scene.objects) {
    const auto it = std::find_if(rs.begin(), rs.end(), [&](const Regionlet& r) {
      return r.segment == obj.id;
    });
    ASSERT_NE(it, rs.end()) << "object " << obj.id;
    EXPECT_GE(IoUWithLabel(*it, scene.instance_labels, obj.id), min_iou)
        << "object " << obj.id;
    ++checked;
  }
  EXPECT_GE(checked, 3);
  ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> is,
                       BuildRegionlets(data, {{Modality::kImage, &image}},
                                       {.min_pixels = 50, .min_points = 3}));
  for (const Regionlet& r : is) {
    if (r.segment < 2) continue;
    ASSERT_GT(r.points.size(), 3u);
    // Every point of an image regionlet is seen inside the segment.
    for (int32_t q : r.points) {
      EXPECT_EQ(scene.instance_labels.ptr<int32_t>(0)[data.pixel_of_point[q]],
                r.segment);
    }
  }
}

TEST(Regionlets, RegisteredKinectRangeSegmentsPaintTheirObjects) {
  CheckSetUp(synth::RegisteredKinectRig(), 0.85);
}

TEST(Regionlets, RangeAtOneThirdResolutionPaintsTheirObjects) {
  CheckSetUp(synth::ThirdResolutionRig(), 0.8);
}

TEST(Regionlets, TimeOfFlightBesideColourCameraPaintsTheirObjects) {
  CheckSetUp(synth::TimeOfFlightRig(), 0.7);
}

TEST(PrepareFrame, SubsamplesWideOrganizedRangeOnly) {
  const synth::SyntheticScene kinect = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData a, PrepareFrame(kinect.frame));
  EXPECT_EQ(a.range_stride, 2);
  EXPECT_EQ(a.cloud.width, 320);
  ASSERT_OK_AND_ASSIGN(FrameData b,
                       PrepareFrame(kinect.frame, {.range_target_width = 0}));
  EXPECT_EQ(b.range_stride, 1);
  const synth::SyntheticScene third = Scene(synth::ThirdResolutionRig());
  ASSERT_OK_AND_ASSIGN(FrameData c, PrepareFrame(third.frame));
  EXPECT_EQ(c.range_stride, 1);
  EXPECT_EQ(c.cloud.width, 213);
  EXPECT_EQ(c.owner.size(), cv::Size(640, 480));
}

TEST(SubRegionlets, SquaresOfOneTwelfthHeightFourConnected) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const segmentation::Segmentation image = ImageTruth(scene.instance_labels);
  ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> rs,
                       BuildRegionlets(data, {{Modality::kImage, &image}}));
  ASSERT_FALSE(rs.empty());
  const int width = data.image_size.width;
  for (const Regionlet& r : rs) {
    EXPECT_EQ(r.cell_size_px, 40);
    for (size_t i = 0; i < r.subregionlets.size(); ++i) {
      const SubRegionlet& s = r.subregionlets[i];
      EXPECT_LE(s.cell.width(), 40);
      EXPECT_GE(s.pixel_count(), static_cast<int>(0.15 * 40 * 40));
      EXPECT_GE(s.point_count(), 6);
      for (int t = s.pixel_begin; t < s.pixel_end; ++t) {
        const int x = r.pixels[t] % width, y = r.pixels[t] / width;
        ASSERT_TRUE(x >= s.cell.x_min && x <= s.cell.x_max &&
                    y >= s.cell.y_min && y <= s.cell.y_max);
      }
      for (int j : s.neighbors) {
        const SubRegionlet& n = r.subregionlets[j];
        EXPECT_EQ(std::abs(n.grid_x - s.grid_x) + std::abs(n.grid_y - s.grid_y),
                  1);
        // Symmetric.
        EXPECT_NE(std::find(n.neighbors.begin(), n.neighbors.end(),
                            static_cast<int>(i)),
                  n.neighbors.end());
      }
    }
  }
}

TEST(BuildRegionlets, MergesDuplicatesAcrossModalities) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const segmentation::Segmentation image = ImageTruth(scene.instance_labels);
  const segmentation::Segmentation range =
      RangeTruth(data, scene.instance_labels);
  ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> alone,
                       BuildRegionlets(data, {{Modality::kImage, &image}}));
  ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> both,
                       BuildRegionlets(data, {{Modality::kImage, &image},
                                              {Modality::kImage, &image},
                                              {Modality::kRange, &range}}));
  ASSERT_EQ(both.size(), alone.size());
  int merged = 0;
  for (const Regionlet& r : both) {
    EXPECT_GE(r.merged_count, 2);
    merged += r.modality == Modality::kMerged;
  }
  EXPECT_GE(merged, 3);  // the objects: painted range masks overlap > 0.9
  ASSERT_OK_AND_ASSIGN(
      std::vector<Regionlet> none,
      BuildRegionlets(data,
                      {{Modality::kImage, &image}, {Modality::kImage, &image}},
                      {.merge_iou = 1.0}));
  // IoU must exceed merge_iou, so 1.0 merges nothing.
  EXPECT_EQ(none.size(), 2 * alone.size());
}

TEST(BuildRegionlets, RejectsBadInputs) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  EXPECT_THAT(BuildRegionlets(data, {{Modality::kImage, nullptr}}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("null")));
  segmentation::Segmentation small;
  small.num_segments = 1;
  small.labels.assign(10, 0);
  EXPECT_THAT(
      BuildRegionlets(data, {{Modality::kRange, &small}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("points")));
  const segmentation::Segmentation image = ImageTruth(scene.instance_labels);
  EXPECT_THAT(BuildRegionlets(data, {{Modality::kImage, &image}},
                              {.subregionlet_divisor = 0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("subregionlet_divisor")));
  RgbdFrame no_range = scene.frame;
  no_range.range_kind = RangeKind::kNone;
  EXPECT_THAT(PrepareFrame(no_range),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("range")));
}

}  // namespace
}  // namespace discern::regionlets
