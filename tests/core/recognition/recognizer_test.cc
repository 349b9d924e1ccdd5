#include "core/recognition/recognizer.h"

#include <filesystem>
#include <vector>

#include "core/recognition/object_model.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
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

TEST(Recognizer, FindsBoxInClutteredScene) {
  DISCERN_REQUIRE_DATA(box_path, "images/box.png");
  DISCERN_REQUIRE_DATA(scene_path, "images/box_in_scene.png");
  const cv::Mat box = cv::imread(box_path.string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat scene = cv::imread(scene_path.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(box.empty());
  ASSERT_FALSE(scene.empty());
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{.image = box}}));
  model.id = 7;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       recognizer->Recognize(GrayFrame(scene)));
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found[0];
  EXPECT_EQ(d.label, "box");
  EXPECT_EQ(d.model_id, 7);
  ASSERT_EQ(d.quad.size(), 4u);
  std::vector<cv::Point2f> quad;
  for (const auto& p : d.quad) quad.emplace_back(p.x(), p.y());
  // Hand-measured on the image (pixels): points on the box's visible face (its
  // top-left corner, the "BASTONCINI" lettering, the "PAN DUCALE" label, the
  // photo of the biscuits, the visible lower-left part) must be inside the
  // quad; points on the rice box, the book, the bag below and the wall to the
  // left must not.
  for (const cv::Point2f p :
       {cv::Point2f(125, 170), cv::Point2f(140, 215), cv::Point2f(175, 205),
        cv::Point2f(215, 240), cv::Point2f(240, 280), cv::Point2f(105, 258)}) {
    EXPECT_GT(cv::pointPolygonTest(quad, p, false), 0)
        << "box point " << p << " not inside the quad";
  }
  for (const cv::Point2f p : {cv::Point2f(310, 240), cv::Point2f(300, 100),
                              cv::Point2f(150, 330), cv::Point2f(60, 200)}) {
    EXPECT_LT(cv::pointPolygonTest(quad, p, false), 0)
        << "clutter point " << p << " inside the quad";
  }
  // The box's top-left corner, measured at (119, 162), is the quad's first
  // vertex (the image's (0, 0)).
  EXPECT_NEAR(quad[0].x, 119.0f, 6.0f);
  EXPECT_NEAR(quad[0].y, 162.0f, 6.0f);
  EXPECT_GE(d.inlier_count, 30);
  EXPECT_GT(d.confidence, 0.5);
  EXPECT_LE(d.confidence, 1.0);
  EXPECT_FALSE(d.has_3d);
  EXPECT_EQ(d.structure, -1);
}

}  // namespace
}  // namespace discern::recognition
