// Tests for core/io/mosd.h on the real mOSD learn set.

#include "core/io/mosd.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <set>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/temp_dir.h"
#include "tests/testing/test_data.h"
#include "tests/testing/unorganized_scene.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::discern::testing::TempDir;
using ::discern::testing::WriteUnorganizedCopy;
using ::testing::HasSubstr;

TEST(MosdTest, LearnSceneLoadsAsKinectFrameWithLabels) {
  DISCERN_REQUIRE_DATA(path, "mosd/learn/learn0.pcd");
  ASSERT_OK_AND_ASSIGN(MosdScene scene, ReadMosdScene(path.string()));
  EXPECT_EQ(scene.frame.color.cols, 640);
  EXPECT_EQ(scene.frame.color.rows, 480);
  EXPECT_EQ(scene.frame.color.type(), CV_8UC3);
  EXPECT_EQ(scene.frame.range_kind, RangeKind::kPoints);
  EXPECT_EQ(scene.frame.points.width, 640);
  EXPECT_EQ(scene.frame.points.height, 480);
  EXPECT_EQ(scene.frame.frame_id, "learn0");
  EXPECT_EQ(scene.index, 0);
  EXPECT_EQ(scene.category, "boxes");
  EXPECT_OK(Validate(scene.frame));
  ASSERT_EQ(scene.part_labels.type(), CV_32SC1);
  ASSERT_EQ(scene.object_labels.type(), CV_32SC1);
  ASSERT_EQ(scene.object_labels.size(), cv::Size(640, 480));
  EXPECT_GE(scene.num_objects, 1);

  // Every object label 2..num_objects+1 occurs, nothing above; raw labels map
  // as the README says.
  std::set<int> objects;
  int table = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      const int part = scene.part_labels.at<int>(y, x);
      const int object = scene.object_labels.at<int>(y, x);
      if (part == 0) EXPECT_EQ(object, 0);
      if (part >= 1 && part <= 9) EXPECT_EQ(object, 1);
      if (part >= 20) EXPECT_EQ(object, part / 10);
      if (object == 1) ++table;
      if (object >= 2) objects.insert(object);
      // Labelled points have depth; label 0 covers the points without a
      // reading.
      if (part > 0)
        EXPECT_TRUE(IsValidPoint(scene.frame.points.at(x, y))) << x << "," << y;
    }
  }
  EXPECT_GT(table, 10000);
  ASSERT_FALSE(objects.empty());
  EXPECT_EQ(*objects.begin(), 2);
  EXPECT_EQ(*objects.rbegin(), scene.num_objects + 1);
  EXPECT_EQ(static_cast<int>(objects.size()), scene.num_objects);
}

// The README's intrinsics are an exact fit: every valid point of every learn
// scene projects into its own grid cell. This also checks that organized layout
// (row-major, NaN slots kept) survives the reader.
TEST(MosdTest, AllLearnPointsProjectIntoTheirGridCell) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  const std::vector<std::string> scenes = ListMosdScenes(dir.string());
  ASSERT_EQ(scenes.size(), 45u);
  const CameraIntrinsics k = KinectIntrinsics();
  double worst = 0.0;
  size_t valid = 0;
  int objects = 0, min_objects = 1000, max_objects = 0;
  for (const std::string& path : scenes) {
    ASSERT_OK_AND_ASSIGN(MosdScene scene, ReadMosdScene(path));
    EXPECT_GE(scene.num_objects, 1) << path;
    objects += scene.num_objects;
    min_objects = std::min(min_objects, scene.num_objects);
    max_objects = std::max(max_objects, scene.num_objects);
    const PointCloud& cloud = scene.frame.points;
    std::set<int> labels;
    for (int y = 0; y < cloud.height; ++y) {
      for (int x = 0; x < cloud.width; ++x) {
        if (scene.object_labels.at<int>(y, x) >= 2)
          labels.insert(scene.object_labels.at<int>(y, x));
        const Eigen::Vector3f& p = cloud.at(x, y);
        if (!IsValidPoint(p)) continue;
        ++valid;
        const Eigen::Vector2d uv = k.Project(p.cast<double>());
        worst = std::max({worst, std::abs(uv.x() - x), std::abs(uv.y() - y)});
      }
    }
    // Objects are numbered without gaps: 2..num_objects+1 all occur.
    EXPECT_EQ(static_cast<int>(labels.size()), scene.num_objects) << path;
  }
  std::cout << "mOSD learn: " << scenes.size() << " scenes, " << valid
            << " valid points, " << objects << " objects (" << min_objects
            << ".." << max_objects << " per scene), worst offset " << worst
            << " px\n";
  EXPECT_GT(valid, 45u * 100000u);
  EXPECT_LT(worst, 0.5) << "worst reprojection offset over " << valid
                        << " points";
}

TEST(MosdTest, ListSortsByIndexAndCategoriesFollowTheDatabase) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  const std::vector<std::string> scenes = ListMosdScenes(dir.string());
  ASSERT_EQ(scenes.size(), 45u);
  EXPECT_EQ(std::filesystem::path(scenes[2]).filename(), "learn2.pcd");
  EXPECT_EQ(std::filesystem::path(scenes[10]).filename(), "learn10.pcd");
  EXPECT_EQ(std::filesystem::path(scenes[44]).filename(), "learn44.pcd");
  EXPECT_EQ(MosdCategory(16), "boxes");
  EXPECT_EQ(MosdCategory(17), "stacked_boxes");
  EXPECT_EQ(MosdCategory(24), "stacked_boxes");
  EXPECT_EQ(MosdCategory(25), "occluded");
  EXPECT_EQ(MosdCategory(33), "cylindrical");
  EXPECT_EQ(MosdCategory(45), "");
  EXPECT_EQ(MosdCategory(60, /*test=*/true), "complex");
  EXPECT_EQ(MosdObjectLabel(0), 0);
  EXPECT_EQ(MosdObjectLabel(7), 1);
  EXPECT_EQ(MosdObjectLabel(23), 2);
  EXPECT_EQ(MosdObjectLabel(41), 4);
  EXPECT_TRUE(ListMosdScenes("/nonexistent-folder").empty());
}

TEST(MosdTest, CylindricalSceneHasItsCategory) {
  DISCERN_REQUIRE_DATA(path, "mosd/learn/learn40.pcd");
  ASSERT_OK_AND_ASSIGN(MosdScene scene, ReadMosdScene(path.string()));
  EXPECT_EQ(scene.index, 40);
  EXPECT_EQ(scene.category, "cylindrical");
}

TEST(MosdTest, UnorganizedSceneReadsAsItsOrganizedScene) {
  // A learn scene made unorganized as the database's three such scenes are
  // (grid and invalid points dropped): read back through the Kinect, every
  // valid pixel has its point, colour and label again, and the pixels without
  // a point have no depth and label 0.
  DISCERN_REQUIRE_DATA(path, "mosd/learn/learn30.pcd");
  TempDir tmp;
  const std::string unorganized = tmp.File("learn30.pcd");
  ASSERT_OK_AND_ASSIGN(size_t points,
                       WriteUnorganizedCopy(path.string(), unorganized));
  ASSERT_OK_AND_ASSIGN(MosdScene want, ReadMosdScene(path.string()));
  ASSERT_OK_AND_ASSIGN(MosdScene got, ReadMosdScene(unorganized));
  EXPECT_EQ(got.frame.frame_id, "learn30");
  EXPECT_EQ(got.category, "occluded");
  EXPECT_EQ(got.num_objects, want.num_objects);
  ASSERT_TRUE(got.frame.points.IsOrganized());
  ASSERT_EQ(got.object_labels.size(), want.object_labels.size());
  EXPECT_OK(Validate(got.frame));
  int valid = 0, mismatched = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      const Eigen::Vector3f& p = want.frame.points.at(x, y);
      if (!IsValidPoint(p)) {
        mismatched += IsValidPoint(got.frame.points.at(x, y)) ||
                      got.part_labels.at<int>(y, x) != 0;
        continue;
      }
      ++valid;
      mismatched +=
          got.frame.points.at(x, y) != p ||
          got.part_labels.at<int>(y, x) != want.part_labels.at<int>(y, x) ||
          got.frame.color.at<cv::Vec3b>(y, x) !=
              want.frame.color.at<cv::Vec3b>(y, x);
    }
  }
  EXPECT_EQ(static_cast<size_t>(valid), points);
  EXPECT_EQ(mismatched, 0);
}

TEST(MosdTest, CloudWithoutLabelsIsNotAScene) {
  DISCERN_REQUIRE_DATA(path, "pcl/office1.pcd");
  EXPECT_THAT(ReadMosdScene(path.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("no 'label' field")));
}

}  // namespace
}  // namespace discern::io
