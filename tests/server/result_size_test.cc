// FitResultToSize: results over the send limit are cut in the documented order
// and say so; results within it are left alone.

#include "server/result_size.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"

namespace discern::server {
namespace {

using ::testing::HasSubstr;

// `structures` structures ranked 0.., each with a mask of `counts` runs and
// two features; detection i sits in structure i.
v1::AnalyzeResult BigResult(int structures, int counts) {
  v1::AnalyzeResult r;
  r.set_frame_id("frame-7");
  r.set_timestamp_ns(42);
  for (int i = 0; i < structures; ++i) {
    v1::Structure* s = r.add_structures();
    s->set_rank(static_cast<uint32_t>(i));
    s->set_score(-i);
    s->mutable_mask()->set_height(480);
    s->mutable_mask()->set_width(640);
    for (int k = 0; k < counts; ++k) s->mutable_mask()->add_counts(1000 + k);
    (*s->mutable_features())["appearance"] = 0.5;
    (*s->mutable_features())["concavity"] = 0.25;
    s->set_detection_index(i < 3 ? i : -1);
    if (i < 3) s->set_label(absl::StrCat("obj", i));
  }
  for (int i = 0; i < 3; ++i) {
    v1::Detection* d = r.add_detections();
    d->set_label(absl::StrCat("obj", i));
    d->set_structure_index(i);
  }
  r.set_label_image_png(std::string(20000, 'p'));
  r.set_object_image_png(std::string(20000, 'o'));
  r.set_dropped_frames_before(5);
  for (int i = 0; i < 5; ++i) r.add_dropped_frame_ids(absl::StrCat("d", i));
  r.add_timings()->set_stage("total");
  return r;
}

TEST(FitResultToSize, LeavesAResultWithinTheLimitAlone) {
  v1::AnalyzeResult r = BigResult(4, 10);
  const v1::AnalyzeResult before = r;
  EXPECT_FALSE(FitResultToSize(16u << 20, &r));
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(r, before));
  EXPECT_FALSE(r.truncated());
}

TEST(FitResultToSize, CutsTheMasksOfTheLowestRanksFirst) {
  v1::AnalyzeResult r = BigResult(10, 2000);  // about 6 KB of counts each
  const size_t full = r.ByteSizeLong();
  const uint64_t limit = 70000;
  ASSERT_GT(full, limit);
  EXPECT_TRUE(FitResultToSize(limit, &r));
  EXPECT_LE(r.ByteSizeLong(), limit - kResultSizeReserveBytes);
  EXPECT_TRUE(r.truncated());
  EXPECT_THAT(r.truncated_reason(),
              HasSubstr("exceeds max_send_message_bytes 70000"));
  EXPECT_THAT(r.truncated_reason(), HasSubstr("the masks of"));
  EXPECT_THAT(r.truncated_reason(), HasSubstr(std::to_string(full)));
  // The best structures keep their masks, every structure is still there, and
  // a cut mask means every worse one was cut as well.
  ASSERT_EQ(r.structures_size(), 10);
  EXPECT_TRUE(r.structures(0).has_mask());
  bool cut = false;
  for (const v1::Structure& s : r.structures()) {
    if (cut) {
      EXPECT_FALSE(s.has_mask()) << s.rank();
    }
    cut = cut || !s.has_mask();
  }
  EXPECT_TRUE(cut);
  // The label image is not touched while cutting masks is enough.
  EXPECT_FALSE(r.label_image_png().empty());
  EXPECT_EQ(r.frame_id(), "frame-7");
  EXPECT_EQ(r.dropped_frame_ids_size(), 5);
}

TEST(FitResultToSize, DropsStructuresAndKeepsTheIndicesConsistent) {
  v1::AnalyzeResult r = BigResult(400, 1);
  EXPECT_TRUE(FitResultToSize(8192, &r));
  EXPECT_LE(r.ByteSizeLong(), 8192 - kResultSizeReserveBytes);
  EXPECT_THAT(r.truncated_reason(), HasSubstr("of 400 structures"));
  EXPECT_TRUE(r.label_image_png().empty());
  EXPECT_TRUE(r.object_image_png().empty());
  EXPECT_THAT(r.truncated_reason(), HasSubstr("the object image"));
  ASSERT_GT(r.structures_size(), 0);
  ASSERT_LT(r.structures_size(), 400);
  for (int i = 0; i < r.structures_size(); ++i)
    EXPECT_EQ(r.structures(i).rank(), static_cast<uint32_t>(i));
  for (const v1::Detection& d : r.detections()) {
    EXPECT_LT(d.structure_index(), r.structures_size());
  }
  EXPECT_EQ(r.dropped_frames_before(), 5u);
}

TEST(FitResultToSize, MeetsTheSmallestAllowedLimitKeepingTheDroppedCount) {
  v1::AnalyzeResult r = BigResult(50, 500);
  for (int i = 0; i < 64; ++i) r.add_dropped_frame_ids(std::string(256, 'i'));
  r.set_dropped_frames_before(1000);
  EXPECT_TRUE(FitResultToSize(4096, &r));
  EXPECT_LE(r.ByteSizeLong(), 4096 - 16);
  EXPECT_EQ(r.dropped_frames_before(), 1000u);
  EXPECT_EQ(r.frame_id(), "frame-7");
  EXPECT_EQ(r.timestamp_ns(), 42);
  EXPECT_TRUE(r.truncated());
}

TEST(TruncateUtf8, NeverSplitsASequence) {
  std::string text = "ab\xc3\xa9z";  // "abéz"
  TruncateUtf8(3, &text);
  EXPECT_EQ(text, "ab");
  text = "ab\xc3\xa9z";
  TruncateUtf8(4, &text);
  EXPECT_EQ(text, "ab\xc3\xa9");
  text = "short";
  TruncateUtf8(256, &text);
  EXPECT_EQ(text, "short");
}

}  // namespace
}  // namespace discern::server
