#include "core/recognition/object_model.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::recognition {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

TEST(BuildModel, RejectsEmptyLabel) {
  EXPECT_THAT(BuildModel("", {TrainingImage{.image = cv::Mat(64, 64, CV_8UC1,
                                                             cv::Scalar(0))}}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label")));
}

}  // namespace
}  // namespace discern::recognition
