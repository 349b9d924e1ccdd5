#include <algorithm>
#include <cstring>
#include <map>
#include <set>

#include "core/geometry/range_projection.h"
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

// Bit-for-bit equality of float vectors (NaN marks invalid points).
template <typename V>
bool SameBits(const V& a, const V& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

// The point labels of DiscoverStructures read the whole frame cloud that a
// subsampling PrepareFrame keeps, projected point by point with ProjectPoint:
// it must be the frame's own range data in the colour frame, the subsampled
// cloud must be its grid samples, and ProjectPoint must give ProjectPoints'
// pixels exactly (also with the time-of-flight rig's transform).
TEST(PrepareFrame, KeepsTheWholeFrameCloudWhenSubsampled) {
  const synth::SyntheticScene kinect = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData a, PrepareFrame(kinect.frame));
  ASSERT_EQ(a.range_stride, 2);
  ASSERT_OK_AND_ASSIGN(PointCloud full,
                       geometry::RangeInColorFrame(kinect.frame));
  EXPECT_TRUE(a.frame_cloud.colors.empty());
  EXPECT_EQ(a.frame_cloud.width, full.width);
  EXPECT_EQ(a.frame_cloud.height, full.height);
  EXPECT_TRUE(SameBits(a.frame_cloud.points, full.points));
  int valid = 0;
  for (int y = 0; y < a.cloud.height; ++y) {
    for (int x = 0; x < a.cloud.width; ++x) {
      const Eigen::Vector3f& p = a.cloud.at(x, y);
      const Eigen::Vector3f& q = a.frame_cloud.at(2 * x, 2 * y);
      EXPECT_EQ(std::memcmp(p.data(), q.data(), sizeof(p)), 0) << x << "," << y;
      valid += IsValidPoint(p);
    }
  }
  EXPECT_GT(valid, a.cloud.width * a.cloud.height / 2);
  ASSERT_OK_AND_ASSIGN(FrameData b,
                       PrepareFrame(kinect.frame, {.range_target_width = 0}));
  EXPECT_TRUE(b.frame_cloud.empty());

  const synth::SyntheticScene tof = Scene(synth::TimeOfFlightRig());
  ASSERT_OK_AND_ASSIGN(PointCloud tof_cloud,
                       geometry::RangeInColorFrame(tof.frame));
  for (const PointCloud* cloud : {&full, &tof_cloud}) {
    const CameraIntrinsics& in = cloud == &full ? kinect.frame.color_intrinsics
                                                : tof.frame.color_intrinsics;
    const std::vector<Eigen::Vector2f> uv = geometry::ProjectPoints(*cloud, in);
    std::vector<Eigen::Vector2f> one(cloud->size());
    for (size_t i = 0; i < cloud->size(); ++i)
      one[i] = geometry::ProjectPoint(cloud->points[i], in, in.HasDistortion());
    EXPECT_TRUE(SameBits(uv, one));
  }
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

// BuildRegionlets writes every segment's pixels, box, points and adjacency
// in one pass over each label image; it must give exactly what the plain
// per-segment definitions give, for image and range segmentations of
// irregular shapes (merge_iou = 1 keeps every hypothesis apart).
TEST(BuildRegionlets, OnePassConstructionEqualsPerSegmentDefinitions) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const int w = data.image_size.width, h = data.image_size.height;
  const int32_t* truth = scene.instance_labels.ptr<int32_t>(0);
  // Image labels: instances cut by a slanted grid; range labels: each point
  // the cell of its grid position, shifted per instance of its pixel.
  segmentation::Segmentation image;
  image.labels.resize(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      image.labels[i] = truth[i] * 24 + ((x + y / 3) / 90) * 4 + (y / 130);
    }
  }
  image.num_segments =
      *std::max_element(image.labels.begin(), image.labels.end()) + 1;
  segmentation::Segmentation range;
  range.labels.assign(data.cloud.size(), -1);
  for (size_t p = 0; p < data.cloud.size(); ++p) {
    const int x = static_cast<int>(p % data.cloud.width),
              y = static_cast<int>(p / data.cloud.width);
    const int inst =
        data.pixel_of_point[p] >= 0 ? truth[data.pixel_of_point[p]] : 0;
    if (IsValidPoint(data.cloud.points[p]))
      range.labels[p] = inst * 16 + (x / 50) + 7 * (y / 60) % 16;
  }
  range.num_segments =
      *std::max_element(range.labels.begin(), range.labels.end()) + 1;
  const RegionletOptions options{
      .min_pixels = 50, .min_points = 3, .merge_iou = 1.0};
  ASSERT_OK_AND_ASSIGN(
      std::vector<Regionlet> rs,
      BuildRegionlets(data,
                      {{Modality::kImage, &image}, {Modality::kRange, &range}},
                      options));
  const int32_t* owner = data.owner.ptr<int32_t>(0);
  int checked = 0;
  for (int s = 0; s < 2; ++s) {
    const segmentation::Segmentation& seg = s == 0 ? image : range;
    const int n = seg.num_segments;
    auto pixel_label = [&](int i) -> int32_t {
      if (s == 0) return seg.labels[i];
      return owner[i] >= 0 ? seg.labels[owner[i]] : -1;
    };
    std::vector<std::vector<int32_t>> pixels(n), points(n);
    for (int i = 0; i < w * h; ++i) {
      if (pixel_label(i) >= 0) pixels[pixel_label(i)].push_back(i);
    }
    for (size_t p = 0; p < data.cloud.size(); ++p) {
      const int32_t pix = data.pixel_of_point[p];
      if (pix < 0) continue;
      const int32_t l = s == 0 ? pixel_label(pix) : seg.labels[p];
      if (l >= 0) points[l].push_back(static_cast<int32_t>(p));
    }
    auto kept = [&](int l) {
      return l >= 0 &&
             static_cast<int>(pixels[l].size()) >= options.min_pixels &&
             static_cast<int>(points[l].size()) >= options.min_points;
    };
    std::vector<std::set<int>> adjacent(n);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int a = pixel_label(y * w + x);
        for (const int j : {x + 1 < w ? y * w + x + 1 : -1,
                            y + 1 < h ? (y + 1) * w + x : -1}) {
          if (j < 0) continue;
          const int b = pixel_label(j);
          if (a != b && kept(a) && kept(b)) {
            adjacent[a].insert(b);
            adjacent[b].insert(a);
          }
        }
      }
    }
    int expected = 0;
    for (int l = 0; l < n; ++l) expected += kept(l);
    int found = 0;
    for (const Regionlet& r : rs) {
      if (r.segmentation != s) continue;
      ++found;
      const int l = r.segment;
      ASSERT_TRUE(kept(l)) << "segment " << l;
      std::vector<int32_t> got_pixels = r.pixels, got_points = r.points;
      std::sort(got_pixels.begin(), got_pixels.end());
      std::sort(got_points.begin(), got_points.end());
      EXPECT_EQ(got_pixels, pixels[l])
          << "segmentation " << s << " segment " << l;
      EXPECT_EQ(got_points, points[l])
          << "segmentation " << s << " segment " << l;
      PixelBox box{w, h, -1, -1};
      for (int32_t i : pixels[l]) {
        box.x_min = std::min(box.x_min, i % w);
        box.x_max = std::max(box.x_max, i % w);
        box.y_min = std::min(box.y_min, i / w);
        box.y_max = std::max(box.y_max, i / w);
      }
      EXPECT_EQ(r.box.x_min, box.x_min);
      EXPECT_EQ(r.box.x_max, box.x_max);
      EXPECT_EQ(r.box.y_min, box.y_min);
      EXPECT_EQ(r.box.y_max, box.y_max);
      std::set<int> got_adjacent;
      for (int nb : r.neighbors) {
        EXPECT_EQ(rs[nb].segmentation, s);
        got_adjacent.insert(rs[nb].segment);
      }
      EXPECT_EQ(got_adjacent, adjacent[l]) << "segment " << l;
      ++checked;
    }
    EXPECT_EQ(found, expected) << "segmentation " << s;
  }
  EXPECT_GE(checked, 20);  // many irregular segments in both modalities
}

// Duplicates are merged exactly when their mask IoU exceeds merge_iou (the
// early-exit test decides like the full count): a 1000 px block against
// itself plus 111 px (IoU 0.90009) merges, plus 112 px (0.89286) does not,
// and 900 px against 1000 px (IoU exactly 0.9) does not; in both orders.
TEST(BuildRegionlets, MergesExactlyAboveTheIoU) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const int w = data.image_size.width, h = data.image_size.height;
  // Label 1: the first `count` pixels of a 40-column block, column by column
  // from (100, 100), 25 rows high; label 0 elsewhere.
  auto block = [&](int count) {
    segmentation::Segmentation seg;
    seg.num_segments = 2;
    seg.labels.assign(static_cast<size_t>(w) * h, 0);
    for (int t = 0; t < count; ++t)
      seg.labels[(100 + t % 25) * w + 100 + t / 25] = 1;
    return seg;
  };
  const RegionletOptions options{.min_pixels = 50, .min_points = 0};
  auto merged = [&](int first, int second) -> bool {
    const segmentation::Segmentation a = block(first), b = block(second);
    absl::StatusOr<std::vector<Regionlet>> rs = BuildRegionlets(
        data, {{Modality::kImage, &a}, {Modality::kImage, &b}}, options);
    EXPECT_TRUE(rs.ok()) << rs.status();
    int blocks = 0;
    for (const Regionlet& r : *rs) blocks += r.segment == 1;
    EXPECT_TRUE(blocks == 1 || blocks == 2);
    return blocks == 1;
  };
  EXPECT_TRUE(merged(1000, 1111));
  EXPECT_TRUE(merged(1111, 1000));
  EXPECT_FALSE(merged(1000, 1112));
  EXPECT_FALSE(merged(1112, 1000));
  EXPECT_FALSE(merged(900, 1000));
  EXPECT_FALSE(merged(1000, 900));
  EXPECT_TRUE(merged(1000, 1000));
}

std::vector<int> Corners(const PixelBox& b) {
  return {b.x_min, b.y_min, b.x_max, b.y_max};
}

// Every field of two regionlet lists is equal.
void ExpectSameRegionlets(const std::vector<Regionlet>& a,
                          const std::vector<Regionlet>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(a[i].modality, b[i].modality);
    EXPECT_EQ(a[i].threshold_k, b[i].threshold_k);
    EXPECT_EQ(a[i].segmentation, b[i].segmentation);
    EXPECT_EQ(a[i].segment, b[i].segment);
    EXPECT_EQ(a[i].merged_count, b[i].merged_count);
    EXPECT_EQ(a[i].pixels, b[i].pixels);
    EXPECT_EQ(a[i].points, b[i].points);
    EXPECT_EQ(Corners(a[i].box), Corners(b[i].box));
    EXPECT_EQ(a[i].neighbors, b[i].neighbors);
    EXPECT_EQ(a[i].cell_size_px, b[i].cell_size_px);
    ASSERT_EQ(a[i].subregionlets.size(), b[i].subregionlets.size());
    for (size_t c = 0; c < a[i].subregionlets.size(); ++c) {
      const SubRegionlet &p = a[i].subregionlets[c], &q = b[i].subregionlets[c];
      EXPECT_EQ(p.grid_x, q.grid_x);
      EXPECT_EQ(p.grid_y, q.grid_y);
      EXPECT_EQ(Corners(p.cell), Corners(q.cell));
      EXPECT_EQ(p.pixel_begin, q.pixel_begin);
      EXPECT_EQ(p.pixel_end, q.pixel_end);
      EXPECT_EQ(p.point_begin, q.point_begin);
      EXPECT_EQ(p.point_end, q.point_end);
      EXPECT_EQ(p.neighbors, q.neighbors);
    }
  }
}

// Image labels at a lower resolution, read through label_size, give exactly
// the regionlets of their full-resolution copy by the documented
// nearest-centre map (an exact half, an uneven 213x160, and the colour size),
// together with a range segmentation and with duplicate merging on.
TEST(BuildRegionlets, LowResolutionLabelsEqualTheirFullResolutionCopy) {
  const synth::SyntheticScene scene = Scene(synth::RegisteredKinectRig());
  ASSERT_OK_AND_ASSIGN(FrameData data, PrepareFrame(scene.frame));
  const int w = data.image_size.width, h = data.image_size.height;
  const segmentation::Segmentation range =
      RangeTruth(data, scene.instance_labels);
  for (const cv::Size size :
       {cv::Size(320, 240), cv::Size(213, 160), cv::Size(640, 480)}) {
    SCOPED_TRACE(size);
    const int gw = size.width, gh = size.height;
    // Instances (sampled at the label pixel's centre) cut by a slanted grid,
    // and a border of unlabelled pixels.
    segmentation::Segmentation small;
    small.k = 2.0;
    small.labels.resize(static_cast<size_t>(gw) * gh);
    for (int y = 0; y < gh; ++y) {
      for (int x = 0; x < gw; ++x) {
        const int fx = std::min(w - 1, (2 * x + 1) * w / (2 * gw)),
                  fy = std::min(h - 1, (2 * y + 1) * h / (2 * gh));
        const int inst = scene.instance_labels.at<int32_t>(fy, fx);
        small.labels[y * gw + x] =
            (x < 3 || y < 2)
                ? -1
                : inst * 12 + ((x * 640 / gw + y * 480 / gh / 2) / 100) % 6 +
                      6 * ((y * 480 / gh) / 200);
      }
    }
    small.num_segments =
        *std::max_element(small.labels.begin(), small.labels.end()) + 1;
    segmentation::Segmentation full = small;
    full.labels.resize(static_cast<size_t>(w) * h);
    for (int y = 0; y < h; ++y) {
      const int sy = std::min(gh - 1, static_cast<int>((y + 0.5) * gh / h));
      for (int x = 0; x < w; ++x) {
        const int sx = std::min(gw - 1, static_cast<int>((x + 0.5) * gw / w));
        full.labels[y * w + x] = small.labels[sy * gw + sx];
      }
    }
    const RegionletOptions options{.min_pixels = 100, .min_points = 5};
    ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> direct,
                         BuildRegionlets(data,
                                         {{Modality::kImage, &small, size},
                                          {Modality::kRange, &range},
                                          {Modality::kImage, &small, size}},
                                         options));
    ASSERT_OK_AND_ASSIGN(std::vector<Regionlet> copied,
                         BuildRegionlets(data,
                                         {{Modality::kImage, &full},
                                          {Modality::kRange, &range},
                                          {Modality::kImage, &full}},
                                         options));
    EXPECT_GE(direct.size(), 10u);
    ExpectSameRegionlets(direct, copied);
  }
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
  // label_size: larger than the colour image, on a range segmentation, or
  // not matching the label count.
  EXPECT_THAT(
      BuildRegionlets(data, {{Modality::kImage, &image, cv::Size(641, 480)}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label_size")));
  EXPECT_THAT(
      BuildRegionlets(data, {{Modality::kRange, &small, cv::Size(5, 2)}}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label_size")));
  EXPECT_THAT(
      BuildRegionlets(data, {{Modality::kImage, &image, cv::Size(320, 240)}}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("label image pixels")));
  segmentation::Segmentation out_of_range = small;
  out_of_range.labels[7] = 1;
  EXPECT_THAT(BuildRegionlets(
                  data, {{Modality::kImage, &out_of_range, cv::Size(5, 2)}}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("label 1 outside")));
  EXPECT_THAT(BuildRegionlets(data, {{Modality::kImage, &image}},
                              {.subregionlet_divisor = 0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("subregionlet_divisor")));
  // A colour-only frame has frame data without points, for image
  // segmentations.
  RgbdFrame no_range = scene.frame;
  no_range.range_kind = RangeKind::kNone;
  ASSERT_OK_AND_ASSIGN(FrameData colour_only, PrepareFrame(no_range));
  EXPECT_FALSE(colour_only.has_range);
  EXPECT_TRUE(colour_only.cloud.empty());
  EXPECT_EQ(colour_only.owner.size(), no_range.color.size());
  EXPECT_EQ(cv::countNonZero(colour_only.owner >= 0), 0);
  ASSERT_OK_AND_ASSIGN(
      std::vector<Regionlet> image_only,
      BuildRegionlets(colour_only, {{Modality::kImage, &image}},
                      {.min_points = 0, .min_cell_points = 0}));
  EXPECT_FALSE(image_only.empty());
  for (const Regionlet& r : image_only) EXPECT_TRUE(r.points.empty());
}

}  // namespace
}  // namespace discern::regionlets
