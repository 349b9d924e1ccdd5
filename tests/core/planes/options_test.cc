// Options of both plane pipelines: validation naming the field, setting by
// documented name, the listing.

#include <string>

#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::planes {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

TEST(HoughMeanShiftOptions, DefaultsAreValid) {
  EXPECT_THAT(Validate(HoughMeanShiftOptions{}), IsOk());
}

TEST(HoughMeanShiftOptions, RejectsNonPositiveRhoStepNamingTheField) {
  HoughMeanShiftOptions o;
  o.hough.rho_step_m = 0.0;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("hough.rho_step_m")));
}

TEST(HoughMeanShiftOptions, RejectsHeightBandThatIsEmpty) {
  HoughMeanShiftOptions o;
  o.object_min_height_m = 0.3;
  o.object_max_height_m = 0.2;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("object_max_height_m")));
}

TEST(HoughMeanShiftOptions,
     SegmentRejectsInvalidOptionsBeforeTouchingTheFrame) {
  HoughMeanShiftOptions o;
  o.mean_shift.spatial_bandwidth_m = -1.0;
  EXPECT_THAT(SegmentHoughMeanShift(RgbdFrame{}, o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("mean_shift.spatial_bandwidth_m")));
}

TEST(HoughMeanShiftOptions, SetsNestedAndTopLevelOptionsByName) {
  HoughMeanShiftOptions o;
  ASSERT_THAT(SetHoughMeanShiftOption(o, "hough.max_planes", 2), IsOk());
  ASSERT_THAT(SetHoughMeanShiftOption(o, "mean_shift.color_bandwidth", 12.5),
              IsOk());
  ASSERT_THAT(SetHoughMeanShiftOption(o, "upsample_to_color", 0), IsOk());
  ASSERT_THAT(SetHoughMeanShiftOption(o, "hough.seed", 77), IsOk());
  EXPECT_EQ(o.hough.max_planes, 2);
  EXPECT_DOUBLE_EQ(o.mean_shift.color_bandwidth, 12.5);
  EXPECT_FALSE(o.upsample_to_color);
  EXPECT_EQ(o.hough.seed, 77u);
}

TEST(HoughMeanShiftOptions, SetRejectsUnknownNameListingKnownOnes) {
  HoughMeanShiftOptions o;
  EXPECT_THAT(SetHoughMeanShiftOption(o, "hough.bins", 3),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("known: hough.theta_step_deg")));
}

TEST(HoughMeanShiftOptions,
     SetRejectsOutOfRangeAndFractionalIntegersLeavingOptionsUnchanged) {
  HoughMeanShiftOptions o;
  EXPECT_THAT(SetHoughMeanShiftOption(o, "hough.max_planes", 11),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("outside [0, 10]")));
  EXPECT_THAT(SetHoughMeanShiftOption(o, "hough.max_planes", 2.5),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("not an integer")));
  EXPECT_THAT(SetHoughMeanShiftOption(o, "hough.theta_step_deg", std::nan("")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("hough.theta_step_deg")));
  EXPECT_EQ(o.hough.max_planes, HoughMeanShiftOptions{}.hough.max_planes);
}

TEST(HoughMeanShiftOptions, ListGivesEveryOptionWithItsDefaultInsideItsRange) {
  const std::vector<OptionInfo> list = ListHoughMeanShiftOptions();
  ASSERT_GE(list.size(), 20u);
  for (const OptionInfo& info : list) {
    EXPECT_LE(info.min_value, info.default_value) << info.name;
    EXPECT_GE(info.max_value, info.default_value) << info.name;
    EXPECT_FALSE(info.doc.empty()) << info.name;
    HoughMeanShiftOptions o;
    EXPECT_THAT(SetHoughMeanShiftOption(o, info.name, info.default_value),
                IsOk())
        << info.name;
  }
  EXPECT_EQ(list[0].name, "hough.theta_step_deg");
  EXPECT_DOUBLE_EQ(list[0].default_value, 3.0);
}

TEST(TabletopOptions, DefaultsAreTheBaselineFigures) {
  const TabletopOptions o;
  EXPECT_THAT(Validate(o), IsOk());
  EXPECT_DOUBLE_EQ(o.ransac_distance_m, 0.01);
  EXPECT_DOUBLE_EQ(o.prism_min_height_m, 0.01);
  EXPECT_DOUBLE_EQ(o.prism_max_height_m, 0.5);
  EXPECT_DOUBLE_EQ(o.cluster_tolerance_m, 0.02);
}

TEST(TabletopOptions, RejectsBadFieldsNamingThem) {
  TabletopOptions o;
  o.cluster_tolerance_m = 0.0;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("cluster_tolerance_m")));
  o = {};
  o.prism_max_height_m = 0.005;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("prism_max_height_m")));
  o = {};
  o.min_cluster_points = 100;
  o.max_cluster_points = 50;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("max_cluster_points")));
  EXPECT_THAT(
      SegmentTabletop(RgbdFrame{}, o),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_cluster")));
}

TEST(TabletopOptions, SetsByNameAndRejectsUnknownNames) {
  TabletopOptions o;
  ASSERT_THAT(SetTabletopOption(o, "leaf_size_m", 0.0), IsOk());
  ASSERT_THAT(SetTabletopOption(o, "candidate_planes", 1), IsOk());
  EXPECT_DOUBLE_EQ(o.leaf_size_m, 0.0);
  EXPECT_EQ(o.candidate_planes, 1);
  EXPECT_THAT(
      SetTabletopOption(o, "ransac", 1),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown")));
  for (const OptionInfo& info : ListTabletopOptions()) {
    EXPECT_THAT(SetTabletopOption(o, info.name, info.default_value), IsOk())
        << info.name;
  }
}

// Both need range data: a colour-only frame is a failed precondition, not a
// bad argument.
TEST(PlanePipelines, FrameWithoutRangeDataIsAFailedPrecondition) {
  RgbdFrame frame;
  frame.color = cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  frame.color_intrinsics = KinectIntrinsics().Scaled(0.1);
  EXPECT_THAT(SegmentHoughMeanShift(frame),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("need range data")));
  EXPECT_THAT(SegmentTabletop(frame),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("need range data")));
}

}  // namespace
}  // namespace discern::planes
