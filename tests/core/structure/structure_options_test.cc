#include "core/structure/structure_options.h"

#include <cmath>
#include <set>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::structure {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

TEST(ListStructureOptions, NamesAreUniqueAndDefaultsValid) {
  const std::vector<OptionInfo> list = ListStructureOptions();
  std::set<std::string> names;
  for (const OptionInfo& info : list) {
    EXPECT_TRUE(names.insert(info.name).second) << info.name;
    EXPECT_GE(info.default_value, info.min_value) << info.name;
    EXPECT_LE(info.default_value, info.max_value) << info.name;
    EXPECT_FALSE(info.doc.empty()) << info.name;
  }
  for (const char* name :
       {"image_k_min", "image_k_max", "image_k_step", "range_k_min",
        "range_k_step", "merge_iou", "w_concavity", "w_appearance",
        "noise_at_1m_m", "num_threads"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  EXPECT_THAT(Validate(StructureOptions{}), IsOk());
}

TEST(SetStructureOption, SetsEveryListedOptionByName) {
  for (const OptionInfo& info : ListStructureOptions()) {
    StructureOptions o;
    const double value =
        info.integer ? info.max_value : 0.5 * (info.min_value + info.max_value);
    ASSERT_THAT(SetStructureOption(o, info.name, value), IsOk()) << info.name;
    ASSERT_OK_AND_ASSIGN(double back, GetStructureOption(o, info.name));
    EXPECT_DOUBLE_EQ(back, value) << info.name;
  }
}

TEST(SetStructureOption, RoundTripsKnownFields) {
  StructureOptions o;
  ASSERT_THAT(SetStructureOption(o, "image_k_min", 100), IsOk());
  ASSERT_THAT(SetStructureOption(o, "merge_iou", 0.8), IsOk());
  ASSERT_THAT(SetStructureOption(o, "range_target_width", 160), IsOk());
  EXPECT_EQ(o.image_k_min, 100.0);
  EXPECT_EQ(o.merge_iou, 0.8);
  EXPECT_EQ(o.range_target_width, 160);
}

TEST(SetStructureOption, RejectsUnknownOutOfRangeAndFractional) {
  StructureOptions o;
  EXPECT_THAT(SetStructureOption(o, "no_such_option", 1),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no_such")));
  EXPECT_THAT(
      SetStructureOption(o, "merge_iou", 1.5),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("merge_iou")));
  EXPECT_THAT(
      SetStructureOption(o, "num_threads", 1.5),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("whole number")));
  EXPECT_THAT(
      SetStructureOption(o, "w_color", std::nan("")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("w_color")));
  EXPECT_EQ(o.merge_iou, StructureOptions{}.merge_iou);
}

TEST(ValidateStructureOptions, NamesInconsistentFields) {
  StructureOptions o;
  o.image_k_min = 600;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("image_k_min")));
  o = {};
  o.use_image = 0;
  o.use_range = 0;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("use_image")));
  o = {};
  o.w_self_continuity = o.w_verticality = o.w_compactness = 0;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("w_self_continuity")));
  o = {};
  o.min_cell_fill = -0.1;
  EXPECT_THAT(Validate(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                    HasSubstr("min_cell_fill")));
}

}  // namespace
}  // namespace discern::structure
