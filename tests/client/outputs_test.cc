// The writers of the output contract: label image, JSON, overlay, progress,
// report, statistics.

#include <filesystem>
#include <sstream>

#include "client/foxglove_writer.h"
#include "client/label_image.h"
#include "client/output_writer.h"
#include "client/overlay.h"
#include "client/progress.h"
#include "client/report.h"
#include "client/result_json.h"
#include "client/rle.h"
#include "client/stats.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/testing/status_matchers.h"

namespace discern::client {
namespace {

using ::discern::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

Structure BoxStructure(int rank, PixelBox box, double score) {
  Structure s;
  s.rank = rank;
  s.score = score;
  s.box = box;
  s.mask = cv::Mat(box.height(), box.width(), CV_8UC1, cv::Scalar(255));
  s.pixel_count = box.width() * box.height();
  return s;
}

// A 8x6 result: rank 0 covers x 1..4, y 1..3; rank 1 covers x 3..6, y 2..4
// (overlapping rank 0) with a hole.
FrameResult TwoStructures() {
  FrameResult r;
  r.frame_id = "frame 7";
  r.timestamp_ns = 1500000000;
  r.image_width = 8;
  r.image_height = 6;
  r.timings = {{"structure_discovery", 12.5}, {"total", 14.0}};
  r.structures.push_back(BoxStructure(1, {3, 2, 6, 4}, -4.0));
  r.structures.back().mask.at<uint8_t>(2, 3) = 0;  // pixel (6, 4) is a hole
  r.structures.back().features = {{"appearance", 0.25},
                                  {"self_continuity", 0.5}};
  r.structures.push_back(BoxStructure(0, {1, 1, 4, 3}, -1.5));
  r.structures.back().centroid = Eigen::Vector3f(0.1f, -0.2f, 1.25f);
  r.structures.back().detection = 0;
  r.structures.back().role = StructureRole::kObject;
  r.object_count = 1;
  Detection d;
  d.label = "cereal_box";
  d.model_id = 3;
  d.confidence = 0.9;
  d.quad = {Eigen::Vector2f(1, 1), Eigen::Vector2f(4, 1), Eigen::Vector2f(4, 3),
            Eigen::Vector2f(1, 3)};
  d.box = {1, 1, 4, 3};
  d.structure = 1;
  r.detections.push_back(d);
  Plane p;
  p.coefficients = Eigen::Vector4f(0.0f, -1.0f, 0.0f, 0.5f);
  p.inlier_count = 40;
  p.role = PlaneRole::kSupport;
  p.outline = {Eigen::Vector2f(0, 4), Eigen::Vector2f(7, 4),
               Eigen::Vector2f(7, 5), Eigen::Vector2f(0, 5)};
  r.planes.push_back(p);
  return r;
}

TEST(PaintLabelImage, GivesOverlapsToTheBestRankAndStoresOnePlusRank) {
  const FrameResult r = TwoStructures();
  ASSERT_OK_AND_ASSIGN(cv::Mat labels, PaintLabelImage(r.structures, 8, 6));
  ASSERT_EQ(labels.type(), CV_16UC1);
  EXPECT_EQ(labels.at<uint16_t>(2, 3), 1);  // in both: rank 0 owns it
  EXPECT_EQ(labels.at<uint16_t>(1, 1), 1);
  EXPECT_EQ(labels.at<uint16_t>(4, 5), 2);  // rank 1 only
  EXPECT_EQ(labels.at<uint16_t>(4, 6), 0);  // rank 1's hole
  EXPECT_EQ(labels.at<uint16_t>(0, 0), 0);
  EXPECT_EQ(cv::countNonZero(labels == 1), 12);
  EXPECT_EQ(cv::countNonZero(labels == 2),
            12 - 1 - 4);  // 4x3 box, minus the hole, minus 4 px under rank 0
}

TEST(PaintLabelImage, RejectsAMaskOfAnotherSizeThanItsBox) {
  std::vector<Structure> s{BoxStructure(0, {0, 0, 2, 2}, 0.0)};
  s[0].mask = cv::Mat(2, 2, CV_8UC1);
  EXPECT_THAT(PaintLabelImage(s, 4, 4).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("mask")));
  EXPECT_THAT(PaintLabelImage({}, 0, 4).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("size")));
}

TEST(SceneLabels, PrefersTheServersLabelImage) {
  FrameResult r = TwoStructures();
  r.label_image = cv::Mat(6, 8, CV_16UC1, cv::Scalar(2));
  ASSERT_OK_AND_ASSIGN(cv::Mat labels, SceneLabels(r));
  EXPECT_EQ(cv::countNonZero(labels == 2), 48);
  r.label_image = cv::Mat(5, 8, CV_16UC1, cv::Scalar(2));
  EXPECT_THAT(
      SceneLabels(r).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label_image")));
}

TEST(FrameResultToJson, WritesTheContractKeysInRankOrder) {
  ASSERT_OK_AND_ASSIGN(nlohmann::json j, FrameResultToJson(TwoStructures()));
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_THAT(keys, ElementsAre("frame_id", "object_count", "objects", "planes",
                                "structures", "timestamp", "timings_ms"));
  EXPECT_EQ(j["object_count"], 1);
  EXPECT_EQ(j["frame_id"], "frame 7");
  EXPECT_DOUBLE_EQ(j["timestamp"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(j["timings_ms"]["total"].get<double>(), 14.0);
  ASSERT_EQ(j["structures"].size(), 2u);
  const nlohmann::json& best = j["structures"][0];
  EXPECT_EQ(best["rank"], 0);
  EXPECT_EQ(best["bbox"], nlohmann::json::parse("[1,1,4,3]"));
  EXPECT_EQ(best["label"], "cereal_box");
  EXPECT_EQ(best["role"], "object");
  EXPECT_EQ(j["structures"][1]["role"], "unknown");
  EXPECT_FLOAT_EQ(best["centroid"][2].get<float>(), 1.25f);
  // Rank 0's mask over the 6-row image: columns 1..4 hold rows 1..3.
  EXPECT_EQ(best["mask"]["size"], nlohmann::json::parse("[6,8]"));
  EXPECT_EQ(best["mask"]["counts"],
            nlohmann::json::parse("[7,3,3,3,3,3,3,3,20]"));
  const nlohmann::json& second = j["structures"][1];
  EXPECT_FALSE(second.contains("label"));
  EXPECT_DOUBLE_EQ(second["features"]["self_continuity"].get<double>(), 0.5);
  ASSERT_OK_AND_ASSIGN(CocoRle rle, RleFromJson(second["mask"]));
  EXPECT_EQ(RleArea(rle), 11);
  EXPECT_EQ(j["objects"][0]["structure_rank"], 0);
  EXPECT_TRUE(j["objects"][0]["centroid"].is_null());
  EXPECT_EQ(j["planes"][0]["role"], "support");
  EXPECT_EQ(j["planes"][0]["inlier_count"], 40);
}

TEST(FrameResultToJson, RejectsAResultWithoutImageSize) {
  FrameResult r;
  EXPECT_THAT(
      FrameResultToJson(r).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("image size")));
}

TEST(RankColor, TheBestRankIsBrightest) {
  double previous = 1e9;
  for (int rank = 0; rank < 10; ++rank) {
    cv::Mat rgb(1, 1, CV_8UC3, cv::Scalar(0, 0, 0));
    rgb.at<cv::Vec3b>(0, 0) = RankColor(rank, 10);
    cv::Mat hsv;
    cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
    const double value = hsv.at<cv::Vec3b>(0, 0)[2];
    EXPECT_LT(value, previous) << rank;
    previous = value;
    if (rank == 0) EXPECT_EQ(value, 255);
    if (rank == 9) EXPECT_NEAR(value, 110, 1);
  }
}

TEST(DrawOverlay, FillsStructuresAndDimsTheRest) {
  FrameResult r;
  r.image_width = 40;
  r.image_height = 30;
  r.structures.push_back(BoxStructure(0, {10, 10, 19, 19}, 0.0));
  const cv::Mat rgb(30, 40, CV_8UC3, cv::Scalar(100, 100, 100));
  ASSERT_OK_AND_ASSIGN(cv::Mat overlay, DrawOverlay(rgb, r,
                                                    {.max_structures = 20,
                                                     .fill_alpha = 0.5,
                                                     .dim = 0.5,
                                                     .draw_ranks = false}));
  ASSERT_EQ(overlay.type(), CV_8UC3);
  EXPECT_EQ(overlay.at<cv::Vec3b>(0, 0),
            cv::Vec3b(50, 50, 50));  // outside: 100 * dim
  const cv::Vec3b c = RankColor(0, 1);
  const cv::Vec3b inside = overlay.at<cv::Vec3b>(15, 15);
  for (int ch = 0; ch < 3; ++ch)
    EXPECT_NEAR(inside[ch], 0.5 * 50 + 0.5 * c[ch], 1.0) << ch;
  EXPECT_THAT(DrawOverlay(cv::Mat(5, 8, CV_8UC3), r).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rgb")));
  EXPECT_THAT(
      DrawOverlay(rgb, r, {.fill_alpha = 2.0}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("fill_alpha")));
}

// A posed detection's axes are drawn from the projected origin, 0.1 m long:
// x red, y green, z blue; without the camera's intrinsics they are not drawn,
// and a bad axis length is refused by name.
TEST(DrawOverlay, DrawsPoseAxesInRedGreenBlue) {
  FrameResult r;
  r.image_width = 200;
  r.image_height = 160;
  Detection d;
  d.label = "box";
  ObjectPose pose;  // turned 0.4 rad about the camera's x axis, 1 m ahead
  pose.rotation =
      Eigen::Quaternionf(Eigen::AngleAxisf(0.4f, Eigen::Vector3f::UnitX()));
  pose.translation_m = {0.0f, 0.0f, 1.0f};
  d.pose = pose;
  r.detections.push_back(d);
  const cv::Mat black(160, 200, CV_8UC3, cv::Scalar(0, 0, 0));
  ASSERT_OK_AND_ASSIGN(cv::Mat plain, DrawOverlay(black, r));
  EXPECT_EQ(plain.at<cv::Vec3b>(80, 110),
            cv::Vec3b(0, 0, 0));  // no intrinsics, no axes
  r.color_intrinsics = {.width = 200,
                        .height = 160,
                        .fx = 200,
                        .fy = 200,
                        .cx = 99.5,
                        .cy = 79.5};
  ASSERT_OK_AND_ASSIGN(cv::Mat overlay, DrawOverlay(black, r));
  // The overlay's pixel halfway along an axis of the pose (x: 10 px right of
  // the origin's (99.5, 79.5)).
  auto mid = [&](int axis) {
    const Eigen::Vector3d origin(0, 0, 1);
    const Eigen::Vector3d end =
        origin +
        0.1 * pose.rotation.cast<double>().toRotationMatrix().col(axis);
    const Eigen::Vector2d px = r.color_intrinsics.Project(0.5 * (origin + end));
    return overlay.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())),
                                 static_cast<int>(std::lround(px.x())));
  };
  const cv::Vec3b x_mid = mid(0);
  EXPECT_GT(x_mid[0], 200);
  EXPECT_LT(x_mid[1], 100);
  const cv::Vec3b y_mid = mid(1);
  EXPECT_GT(y_mid[1], 200);
  EXPECT_LT(y_mid[0], 100);
  const cv::Vec3b z_mid = mid(2);
  EXPECT_GT(z_mid[2], 200);
  EXPECT_LT(z_mid[1], 150);
  EXPECT_THAT(DrawOverlay(black, r, {.pose_axis_length_m = 0.0}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("pose_axis_length_m")));
}

// The MCAP scene carries each posed detection's axes: three 0.1 m lines from
// the origin at the pose, x red, y green, z blue; a detection without a pose
// adds none.
TEST(SceneUpdateOf, DrawsPoseAxesAtThePose) {
  FrameResult r;
  r.image_width = 64;
  r.image_height = 48;
  Detection unposed;
  unposed.label = "far";
  r.detections.push_back(unposed);
  Detection d;
  d.label = "box";
  ObjectPose pose;
  pose.rotation =
      Eigen::Quaternionf(Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitY()));
  pose.translation_m = {0.1f, -0.2f, 0.9f};
  d.pose = pose;
  r.detections.push_back(d);
  const foxglove::SceneUpdate u = SceneUpdateOf(r, 1000, CameraIntrinsics{});
  ASSERT_EQ(u.entities_size(), 1);
  const foxglove::SceneEntity& e = u.entities(0);
  EXPECT_EQ(e.id(), "object_1_pose");
  EXPECT_EQ(e.metadata(0).value(), "box");
  ASSERT_EQ(e.lines_size(), 3);
  for (int axis = 0; axis < 3; ++axis) {
    const foxglove::LinePrimitive& line = e.lines(axis);
    EXPECT_FLOAT_EQ(line.pose().position().z(), 0.9f);
    EXPECT_FLOAT_EQ(line.pose().orientation().w(), pose.rotation.w());
    EXPECT_FLOAT_EQ(line.pose().orientation().y(), pose.rotation.y());
    ASSERT_EQ(line.points_size(), 2);
    const Eigen::Vector3d end(line.points(1).x(), line.points(1).y(),
                              line.points(1).z());
    EXPECT_EQ(end, 0.1 * Eigen::Vector3d::Unit(axis)) << axis;
    const double rgb[3] = {line.color().r(), line.color().g(),
                           line.color().b()};
    EXPECT_EQ(std::max_element(rgb, rgb + 3) - rgb, axis) << axis;
  }
}

TEST(Progress, FormatsABarAndAPlainLine) {
  const ProgressState state{.frames_done = 5,
                            .fps = 9.75,
                            .latency_ms = 41.25,
                            .dropped = 0,
                            .frame_id = "f5",
                            .detail = "3 structures"};
  EXPECT_EQ(FormatProgressBar(
                state, {.total_frames = 10, .tty = true, .bar_width = 10}),
            "[#####.....]    5/10    9.8 fps    41.2 ms");
  EXPECT_EQ(FormatProgressLine(state, {.total_frames = 10}),
            "frame 5/10 id=f5 latency=41.2ms fps=9.8 dropped=0 3 structures");
  std::ostringstream plain;
  Progress p(plain, {.total_frames = 2, .tty = false});
  p.Update(state);
  p.Finish();
  EXPECT_EQ(plain.str(), FormatProgressLine(state, {.total_frames = 2}) + "\n");
  std::ostringstream tty;
  Progress bar(tty, {.total_frames = 10, .tty = true, .bar_width = 10});
  bar.Update(state);
  bar.Finish();
  EXPECT_EQ(tty.str(),
            "\r" +
                FormatProgressBar(
                    state, {.total_frames = 10, .tty = true, .bar_width = 10}) +
                "\033[K\n");
}

TEST(Report, EscapesTextAndLinksOverlays) {
  Report report{.title = "a <b> & 'c'",
                .summary = {{"frames", "2"}},
                .tables = {{"Latency",
                            {.header = {"name", "p50"},
                             .rows = {{"round trip", "4.5"}}}}},
                .frames = {{.frame_id = "f1",
                            .overlay_path = "overlays/f1.png",
                            .caption = "3 structures"}}};
  std::string html;
  ASSERT_OK(RenderReport(report, &html));
  EXPECT_THAT(html, HasSubstr("<title>a &lt;b&gt; &amp; &#39;c&#39;</title>"));
  EXPECT_THAT(html, HasSubstr("<img src=\"overlays/f1.png\""));
  EXPECT_THAT(html, HasSubstr("<td>round trip</td><td>4.5</td>"));
  report.tables[0].second.rows[0].push_back("extra");
  EXPECT_THAT(
      RenderReport(report, &html),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rows[0]")));
}

TEST(FormatTextTable, PadsColumns) {
  EXPECT_EQ(FormatTextTable({.header = {"name", "ms"},
                             .rows = {{"a", "12.5"}, {"long", "3"}}}),
            "name    ms\n----------\na     12.5\nlong     3\n");
}

TEST(Percentile, InterpolatesLinearly) {
  EXPECT_DOUBLE_EQ(Percentile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 0.95), 3.85);
  EXPECT_DOUBLE_EQ(Percentile({}, 0.5), 0.0);
  const LatencySummary s = Summarize({10, 20, 30});
  EXPECT_EQ(s.count, 3);
  EXPECT_DOUBLE_EQ(s.mean_ms, 20.0);
  EXPECT_DOUBLE_EQ(s.max_ms, 30.0);
}

TEST(OutputWriter, WritesJsonLabelsOverlaysAndReport) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "discern_output_writer";
  std::filesystem::remove_all(dir);
  ASSERT_OK_AND_ASSIGN(auto writer, OutputWriter::Create({.dir = dir.string(),
                                                          .labels = true,
                                                          .overlays = true}));
  ASSERT_OK(writer->Write(TwoStructures(),
                          cv::Mat(6, 8, CV_8UC3, cv::Scalar(10, 20, 30))));
  ASSERT_OK(writer->WriteReport({.title = "t"}));
  EXPECT_TRUE(std::filesystem::exists(dir / "frame_7.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "frame_7_labels.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "overlays" / "frame_7.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "index.html"));
  EXPECT_EQ(FileStem("a/b:c"), "a_b_c");
  EXPECT_EQ(FileStem(""), "frame");
  EXPECT_EQ(FileStem(".."), "frame");
}

}  // namespace
}  // namespace discern::client
