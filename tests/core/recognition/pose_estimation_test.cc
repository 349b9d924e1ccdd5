#include "core/recognition/pose_estimation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "core/common/rgbd_frame.h"
#include "core/common/status_macros.h"
#include "core/recognition/object_model.h"
#include "core/recognition/recognizer.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/core/recognition/plane_renders.h"
#include "tests/core/recognition/synthetic_scenes.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::recognition {
namespace {

using testing::MakePose;
using testing::PlanePose;
using testing::PlaneRender;
using testing::RenderPlane;

constexpr double kDeg = M_PI / 180.0;

struct PoseError {
  double translation_m = 0.0;
  double rotation_deg = 0.0;
};

PoseError ErrorOf(const ObjectPose& pose, const Eigen::Matrix3d& r_true,
                  const Eigen::Vector3d& t_true) {
  const Eigen::Matrix3d r = pose.rotation.cast<double>().toRotationMatrix();
  return {(pose.translation_m.cast<double>() - t_true).norm(),
          Eigen::AngleAxisd(r.transpose() * r_true).angle() / kDeg};
}

// The test poses: tilts up to 50 degrees about any in-plane axis, any in-plane
// turn, distances 0.6-1.1 m, the object's centre within the middle of the
// view.
std::vector<PlanePose> TestPoses(int count, uint64_t seed) {
  cv::RNG rng(seed);
  std::vector<PlanePose> poses;
  for (int i = 0; i < count; ++i) {
    const double tilt = 50.0 * i / (count - 1);  // 0 .. 50, evenly
    const double axis = rng.uniform(0.0, 360.0);
    const double turn = rng.uniform(-180.0, 180.0);
    const double z = rng.uniform(0.6, 1.1);
    const double x = rng.uniform(-0.08, 0.08) * z;
    const double y = rng.uniform(-0.06, 0.06) * z;
    poses.push_back(MakePose(tilt, axis, turn, {x, y, z}));
  }
  return poses;
}

// The object's box in the render, as the candidate region a segmentation of
// the frame would give.
std::vector<Structure> RegionOf(const PlaneRender& render) {
  const cv::Rect r = cv::boundingRect(render.mask);
  Structure s;
  s.box = {r.x, r.y, r.x + r.width - 1, r.y + r.height - 1};
  return {s};
}

struct Tally {
  int cases = 0, within = 0, without_pose = 0;
  PoseError worst;
  void Add(const std::optional<ObjectPose>& pose, const Eigen::Matrix3d& r,
           const Eigen::Vector3d& t) {
    ++cases;
    if (!pose.has_value()) {
      ++without_pose;
      return;
    }
    const PoseError e = ErrorOf(*pose, r, t);
    worst.translation_m = std::max(worst.translation_m, e.translation_m);
    worst.rotation_deg = std::max(worst.rotation_deg, e.rotation_deg);
    if (e.translation_m <= 0.01 && e.rotation_deg <= 2.0) ++within;
  }
  void Print(const char* what) const {
    std::printf(
        "%s: %d/%d poses within 1 cm and 2 deg (%.1f %%), %d without pose; "
        "worst translation %.1f mm, worst rotation %.2f deg\n",
        what, within, cases, 100.0 * within / cases, without_pose,
        1000.0 * worst.translation_m, worst.rotation_deg);
  }
};

// The detection of model 1 (the first, by confidence), or nullopt.
std::optional<Detection> Found(const std::vector<Detection>& found) {
  for (const Detection& d : found) {
    if (d.model_id == 1) return d;
  }
  return std::nullopt;
}

// Renders the model at `truth` (with the plane's depth when `with_depth`, else
// colour only), recognises it in the object's box and returns the pose of the
// detection of model 1 (nullopt when it was not found or has none).
absl::StatusOr<std::optional<ObjectPose>> PoseOfRender(
    const Recognizer& recognizer, const cv::Mat& model,
    const cv::Mat& background, const PlanePose& truth,
    const CameraIntrinsics& k, uint64_t seed, bool with_depth) {
  const PlaneRender render = RenderPlane(model, background, truth, k, seed);
  RgbdFrame frame;
  if (with_depth) {
    frame = MakeRegisteredFrame(render.rgb, render.depth_m, k);
  } else {
    frame.color = render.rgb;
    frame.color_intrinsics = k;
  }
  const std::vector<Structure> regions = RegionOf(render);
  DISCERN_ASSIGN_OR_RETURN(std::vector<Detection> found,
                           recognizer.Recognize(frame, {}, &regions));
  const std::optional<Detection> d = Found(found);
  if (!d.has_value()) return std::nullopt;
  return d->pose;
}

// images/box.png (324x223, grey) as a 0.324 x 0.223 m planar object; skipped
// without the shared data.
class BoxPoseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    DISCERN_REQUIRE_DATA(box_path, "images/box.png");
    cv::Mat grey = cv::imread(box_path.string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(grey.empty());
    cv::cvtColor(grey, box_, cv::COLOR_GRAY2RGB);
    background_ = testing::Texture({640, 480}, 77, 120);
  }
  cv::Mat box_, background_;
  const CameraIntrinsics k_ = KinectIntrinsics();
};

// A planar model without depth seen in frames with depth: the model plane is
// made metric from the frame's noisy depth at the inliers (Umeyama with
// scale) and the pose found by PnP; the pose frame is the model image's centre
// with x along its columns, y along its rows, z into the plane. At least 95 %
// of 20 poses within 1 cm and 2 degrees.
TEST_F(BoxPoseTest, PlanarModelPoseFromFrameDepthWithin1CmAnd2Deg) {
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{.image = box_}}));
  model.id = 1;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  Tally tally;
  int seed = 0;
  double worst_scale_error = 0.0;
  for (const PlanePose& truth : TestPoses(20, 2024)) {
    ASSERT_OK_AND_ASSIGN(std::optional<ObjectPose> pose,
                         PoseOfRender(*recognizer, box_, background_, truth, k_,
                                      ++seed, /*with_depth=*/true));
    if (pose.has_value()) {
      EXPECT_EQ(pose->source, PoseSource::kFramePlane);
      EXPECT_GE(pose->inlier_count, 8);
      EXPECT_LT(pose->reprojection_error_px, 3.0);
      worst_scale_error = std::max(
          worst_scale_error, std::abs(pose->model_scale_m_per_px - 0.001));
    }
    tally.Add(pose, truth.rotation, truth.translation);
  }
  tally.Print("planar model, frame depth");
  std::printf("worst model scale error %.2f %%\n",
              100 * worst_scale_error / 0.001);
  EXPECT_GE(tally.within, 19) << "fewer than 95 % within 1 cm and 2 deg";
}

// The same with the range data at a third of the colour resolution (213x160,
// the colour camera's intrinsics scaled): on the colour grid only one pixel
// in about nine has a reading, so inliers take the nearest within
// pose.depth_search_px. At least 95 % of 20 poses within 1 cm and 2 degrees.
TEST_F(BoxPoseTest, PlanarModelPoseFromLowResolutionDepthWithin1CmAnd2Deg) {
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{.image = box_}}));
  model.id = 1;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  const CameraIntrinsics range_k = k_.Scaled(1.0 / 3);
  cv::Mat range_background;  // only its size matters: the range image's
  cv::resize(background_, range_background,
             cv::Size(range_k.width, range_k.height));
  Tally tally;
  int seed = 200;
  for (const PlanePose& truth : TestPoses(20, 8096)) {
    const PlaneRender render =
        RenderPlane(box_, background_, truth, k_, ++seed);
    const PlaneRender range =
        RenderPlane(box_, range_background, truth, range_k, seed);
    RgbdFrame frame;
    frame.color = render.rgb;
    frame.color_intrinsics = k_;
    frame.range_kind = RangeKind::kDepthImage;
    frame.depth = range.depth_m;
    frame.range_intrinsics = range_k;
    const std::vector<Structure> regions = RegionOf(render);
    ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                         recognizer->Recognize(frame, {}, &regions));
    const std::optional<Detection> d = Found(found);
    tally.Add(d.has_value() ? d->pose : std::nullopt, truth.rotation,
              truth.translation);
  }
  tally.Print("planar model, depth at a third of the colour resolution");
  EXPECT_GE(tally.within, 19) << "fewer than 95 % within 1 cm and 2 deg";
}

// A model registered with depth (its points_3d, in the training camera's
// frame) seen in colour-only frames: PnP on its own 3D points. The pose frame
// has the training camera's axes and its origin at the centroid of the view's
// 3D points, so the truth is the training-to-test motion moved to that
// centroid.
TEST_F(BoxPoseTest, ModelWithDepthPoseFromItsPointsWithin1CmAnd2Deg) {
  const PlanePose train = MakePose(12.0, 30.0, 5.0, {0.02, -0.01, 0.8});
  const PlaneRender trained = RenderPlane(box_, background_, train, k_, 99);
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{
                                             .image = trained.rgb,
                                             .mask = trained.mask,
                                             .depth_m = trained.depth_m,
                                             .intrinsics = k_,
                                         }}));
  model.id = 1;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int n = 0;
  for (const Eigen::Vector3f& p : model.views[0].points_3d) {
    if (!p.allFinite()) continue;
    centroid += p.cast<double>();
    ++n;
  }
  ASSERT_GT(n, 50);
  centroid /= n;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  Tally tally;
  int seed = 100;
  for (const PlanePose& truth : TestPoses(20, 4048)) {
    ASSERT_OK_AND_ASSIGN(std::optional<ObjectPose> pose,
                         PoseOfRender(*recognizer, box_, background_, truth, k_,
                                      ++seed, /*with_depth=*/false));
    if (pose.has_value()) {
      EXPECT_EQ(pose->source, PoseSource::kModelPoints);
      EXPECT_EQ(pose->model_scale_m_per_px, 0.0);
    }
    const Eigen::Matrix3d r = truth.rotation * train.rotation.transpose();
    const Eigen::Vector3d t =
        r * (centroid - train.translation) + truth.translation;
    tally.Add(pose, r, t);
  }
  tally.Print("model with depth, colour-only frames");
  EXPECT_GE(tally.within, 19) << "fewer than 95 % within 1 cm and 2 deg";
}

// Neither the model nor the frame has depth: the detection has no pose (not a
// zero pose); estimate_pose = 0 gives none either.
TEST_F(BoxPoseTest, NoPoseWithoutDepthOrWhenDisabled) {
  ASSERT_OK_AND_ASSIGN(ObjectModel model,
                       BuildModel("box", {TrainingImage{.image = box_}}));
  model.id = 1;
  ASSERT_OK_AND_ASSIGN(auto recognizer, Recognizer::Create());
  ASSERT_OK(recognizer->AddModel(model));
  const PlanePose truth = MakePose(20.0, 0.0, 10.0, {0.0, 0.0, 0.8});
  const PlaneRender render = RenderPlane(box_, background_, truth, k_, 5);
  const std::vector<Structure> regions = RegionOf(render);
  RgbdFrame colour_only;
  colour_only.color = render.rgb;
  colour_only.color_intrinsics = k_;
  ASSERT_OK_AND_ASSIGN(std::vector<Detection> found,
                       recognizer->Recognize(colour_only, {}, &regions));
  ASSERT_TRUE(Found(found).has_value());
  EXPECT_FALSE(Found(found)->pose.has_value());

  const RgbdFrame with_depth =
      MakeRegisteredFrame(render.rgb, render.depth_m, k_);
  ASSERT_OK_AND_ASSIGN(found, recognizer->Recognize(with_depth, {}, &regions));
  ASSERT_TRUE(Found(found).has_value());
  EXPECT_TRUE(Found(found)->pose.has_value());
  RecognizeOptions off;
  ASSERT_OK(SetRecognizeOption(off, "estimate_pose", 0));
  ASSERT_OK_AND_ASSIGN(found, recognizer->Recognize(with_depth, off, &regions));
  ASSERT_TRUE(Found(found).has_value());
  EXPECT_FALSE(Found(found)->pose.has_value());
}

// Exact correspondences of a known pose give it back; the planar fit recovers
// the scale and rejects a range reading off the object.
TEST(PoseEstimationTest, RecoversExactPoseAndPlaneScale) {
  const CameraIntrinsics k = KinectIntrinsics();
  const PlanePose truth = MakePose(35.0, 60.0, -40.0, {0.05, -0.03, 0.9});
  std::vector<Eigen::Vector2f> model_px, image_px;
  std::vector<Eigen::Vector3f> object, camera;
  cv::RNG rng(3);
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector2f m(rng.uniform(-150.f, 150.f),
                            rng.uniform(-100.f, 100.f));
    const Eigen::Vector3d p(0.0012 * m.x(), 0.0012 * m.y(), 0.0);
    const Eigen::Vector3d c = truth.rotation * p + truth.translation;
    model_px.push_back(m);
    object.push_back(p.cast<float>());
    camera.push_back(c.cast<float>());
    image_px.push_back(k.Project(c).cast<float>());
  }
  camera[7].z() += 0.4f;  // a reading on the wall behind
  ASSERT_OK_AND_ASSIGN(std::optional<ObjectPose> pose,
                       EstimatePosePnP(object, image_px, k));
  ASSERT_TRUE(pose.has_value());
  const PoseError e = ErrorOf(*pose, truth.rotation, truth.translation);
  EXPECT_LT(e.translation_m, 1e-4);
  EXPECT_LT(e.rotation_deg, 0.01);
  EXPECT_LT(pose->reprojection_error_px, 0.01);
  EXPECT_EQ(pose->inlier_count, 40);

  ASSERT_OK_AND_ASSIGN(std::optional<PlaneFit> fit,
                       FitModelPlane(model_px, camera, 8));
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->scale, 0.0012, 1e-6);
  EXPECT_EQ(std::count(fit->kept.begin(), fit->kept.end(), 7), 0);
  EXPECT_LT((fit->rotation - truth.rotation).norm(), 1e-3);
}

// Bad input gets a clear error or no pose, never a crash.
TEST(PoseEstimationTest, BadInputIsRejectedOrGivesNoPose) {
  const CameraIntrinsics k = KinectIntrinsics();
  const std::vector<Eigen::Vector3f> three(3, Eigen::Vector3f(0, 0, 1));
  const std::vector<Eigen::Vector2f> two(2, Eigen::Vector2f(1, 1));
  EXPECT_EQ(EstimatePosePnP(three, two, k).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FitModelPlane(two, three, 8).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Too few, NaN and collinear points: no pose, no error.
  ASSERT_OK_AND_ASSIGN(std::optional<ObjectPose> none,
                       EstimatePosePnP(three, {3, Eigen::Vector2f(1, 1)}, k));
  EXPECT_FALSE(none.has_value());
  std::vector<Eigen::Vector2f> line;
  std::vector<Eigen::Vector3f> line_3d;
  for (int i = 0; i < 20; ++i) {
    line.emplace_back(i, 2 * i);
    line_3d.emplace_back(0.001f * i, 0.002f * i, 1.0f);
  }
  ASSERT_OK_AND_ASSIGN(std::optional<PlaneFit> no_fit,
                       FitModelPlane(line, line_3d, 8));
  EXPECT_FALSE(no_fit.has_value());
  const std::vector<Eigen::Vector3f> nan(
      20, Eigen::Vector3f::Constant(std::nanf("")));
  ASSERT_OK_AND_ASSIGN(no_fit, FitModelPlane(line, nan, 8));
  EXPECT_FALSE(no_fit.has_value());

  PoseOptions bad;
  bad.min_inliers = 3;
  absl::Status s =
      EstimatePosePnP(three, {3, Eigen::Vector2f(1, 1)}, k, bad).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("min_inliers"), std::string::npos) << s;
  RecognizeOptions options;
  s = SetRecognizeOption(options, "pose.ransac_reprojection_px", 0);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("pose.ransac_reprojection_px"), std::string::npos)
      << s;
  options.pose.depth_search_px = 11;
  s = Validate(options);
  EXPECT_NE(s.message().find("pose.depth_search_px"), std::string::npos) << s;
  CameraIntrinsics broken = k;
  broken.fx = 0;
  EXPECT_EQ(EstimatePosePnP(three, {3, Eigen::Vector2f(1, 1)}, broken)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace discern::recognition
