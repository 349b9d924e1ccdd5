#include "core/synth/sequence_generator.h"

#include <cstring>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::synth {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// Frame ids and 30 Hz timestamps; one static world seen from a moving camera:
// the objects' world poses stay put while their camera-frame poses and the
// images change smoothly.
TEST(GenerateSequence, StaticSceneAlongASmoothArc) {
  SequenceOptions options;
  options.scene.seed = 4;
  options.frame_count = 5;
  ASSERT_OK_AND_ASSIGN(SyntheticSequence seq, GenerateSequence(options));
  ASSERT_EQ(seq.frames.size(), 5u);
  EXPECT_EQ(seq.frames[0].frame.frame_id, "synth_000000");
  EXPECT_EQ(seq.frames[4].frame.frame_id, "synth_000004");
  EXPECT_EQ(seq.frames[0].frame.timestamp_ns, 0);
  EXPECT_EQ(seq.frames[1].frame.timestamp_ns, 33333333);
  EXPECT_EQ(seq.frames[3].frame.timestamp_ns, 100000000);
  const size_t n_objects = seq.frames[0].objects.size();
  for (size_t i = 1; i < seq.frames.size(); ++i) {
    const SyntheticScene& a = seq.frames[i - 1];
    const SyntheticScene& b = seq.frames[i];
    ASSERT_EQ(b.objects.size(), n_objects);
    for (size_t j = 0; j < n_objects; ++j) {
      const Eigen::Isometry3d wa =
          a.world_to_color.inverse() * a.objects[j].pose;
      const Eigen::Isometry3d wb =
          b.world_to_color.inverse() * b.objects[j].pose;
      EXPECT_TRUE(wa.isApprox(wb, 1e-9));
    }
    // The camera moves by about 20 degrees / 4 steps * 1 m ~ 9 cm per frame:
    // noticeably, but smoothly.
    const double step = (a.world_to_color.inverse().translation() -
                         b.world_to_color.inverse().translation())
                            .norm();
    EXPECT_GT(step, 0.02);
    EXPECT_LT(step, 0.2);
    EXPECT_NE(std::memcmp(a.frame.color.data, b.frame.color.data,
                          a.frame.color.total() * 3),
              0);
  }
}

TEST(GenerateSequence, SameSeedSameSequence) {
  SequenceOptions options;
  options.scene.seed = 12;
  options.frame_count = 2;
  ASSERT_OK_AND_ASSIGN(SyntheticSequence a, GenerateSequence(options));
  ASSERT_OK_AND_ASSIGN(SyntheticSequence b, GenerateSequence(options));
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(
        std::memcmp(a.frames[i].frame.depth.data, b.frames[i].frame.depth.data,
                    a.frames[i].frame.depth.total() * sizeof(float)),
        0);
    EXPECT_EQ(std::memcmp(a.frames[i].instance_labels.data,
                          b.frames[i].instance_labels.data,
                          a.frames[i].instance_labels.total() * sizeof(int)),
              0);
  }
}

TEST(GenerateSequence, RejectsInvalidOptions) {
  EXPECT_THAT(
      GenerateSequence({.frame_count = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame_count")));
  EXPECT_THAT(
      GenerateSequence({.arc_deg = 200}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("arc_deg")));
  EXPECT_THAT(
      GenerateSequence({.frame_rate_hz = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame_rate_hz")));
  SequenceOptions o;
  o.scene.min_objects = 0;
  EXPECT_THAT(GenerateSequence(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("min_objects")));
}

}  // namespace
}  // namespace discern::synth
