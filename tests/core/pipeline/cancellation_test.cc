// Cancellation inside the stages: a request whose deadline passes (or that is
// cancelled) in the middle of a long stage stops within 100 ms of CPU and of
// wall time, whichever stage it is in; work budgets refuse before any work
// what no deadline should have to stop; and a degenerate cloud (every point
// the same) costs what an ordinary one of its size does.
//
// The slow configurations are within the documented ranges and budgets: many
// thresholds, fine Hough bins, wide mean-shift kernels, a wide clustering
// tolerance. Each is run once to its end (it must take long enough to be
// stopped in the middle), then with a deadline at a third of that time.

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "absl/time/clock.h"
#include "core/common/cancel.h"
#include "core/common/point_cloud.h"
#include "core/pipeline/pipeline.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/testing/process_cpu.h"
#include "tests/testing/sanitizers.h"
#include "tests/testing/status_matchers.h"

namespace discern::pipeline {
namespace {

using ::discern::testing::StatusIs;

constexpr double kSlowdown = ::discern::testing::kSanitizerSlowdown;

using ::discern::testing::ProcessCpuSeconds;

const synth::SyntheticScene& Scene() {
  static const synth::SyntheticScene* scene = [] {
    absl::StatusOr<synth::SyntheticScene> s =
        synth::GenerateScene({.seed = 5, .min_objects = 5, .max_objects = 6});
    return s.ok() ? new synth::SyntheticScene(*std::move(s)) : nullptr;
  }();
  return *scene;
}

struct SlowCase {
  std::string name;
  PipelineOptions options;
};

std::vector<SlowCase> SlowCases() {
  std::vector<SlowCase> cases;
  {
    PipelineOptions o;
    o.parameters = {
        {"structure.image_k_min", 20},  {"structure.image_k_max", 1000},
        {"structure.image_k_step", 10}, {"structure.range_k_min", 0.1},
        {"structure.range_k_max", 10},  {"structure.range_k_step", 0.1}};
    cases.push_back({"structure_discovery with 100 thresholds a modality", o});
  }
  {
    PipelineOptions o{.pipelines = {PipelineKind::kHoughMeanShift}};
    o.parameters = {{"hough_mean_shift.hough.theta_step_deg", 1},
                    {"hough_mean_shift.hough.phi_step_deg", 1},
                    {"hough_mean_shift.hough.vote_points", 7000}};
    cases.push_back({"Hough with 1-degree bins and 7000 voters", o});
  }
  {
    PipelineOptions o{.pipelines = {PipelineKind::kHoughMeanShift}};
    o.parameters = {{"hough_mean_shift.mean_shift.sample_points", 10000},
                    {"hough_mean_shift.mean_shift.max_iterations", 2},
                    {"hough_mean_shift.mean_shift.spatial_bandwidth_m", 1},
                    {"hough_mean_shift.mean_shift.color_bandwidth", 1000}};
    cases.push_back({"mean shift with 10000 samples in one kernel", o});
  }
  {
    PipelineOptions o{.pipelines = {PipelineKind::kTabletop}};
    o.parameters = {{"tabletop.cluster_tolerance_m", 0.03},
                    {"tabletop.leaf_size_m", 0.004}};
    cases.push_back({"tabletop clustering at 3 cm over 4 mm voxels", o});
  }
  return cases;
}

class CancellationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(&Scene(), nullptr);
    ASSERT_OK_AND_ASSIGN(pipeline_, Pipeline::Create(nullptr, nullptr));
  }
  std::unique_ptr<Pipeline> pipeline_;
};

TEST_F(CancellationTest, DeadlineInsideAStageStopsWithin100Ms) {
  for (const SlowCase& c : SlowCases()) {
    SCOPED_TRACE(c.name);
    const absl::Time t0 = absl::Now();
    absl::StatusOr<SceneResult> full =
        pipeline_->Analyze(Scene().frame, c.options);
    ASSERT_TRUE(full.ok()) << full.status();
    const absl::Duration solo = absl::Now() - t0;
    // Long enough that a third of it falls inside the slow stage.
    ASSERT_GT(solo, absl::Milliseconds(300)) << "the case is not slow";

    const absl::Time deadline = absl::Now() + solo / 3;
    CancelToken token(deadline);
    double cpu_at_deadline = 0.0;
    std::thread watcher([&] {
      absl::SleepFor(deadline - absl::Now());
      cpu_at_deadline = ProcessCpuSeconds();
    });
    absl::StatusOr<SceneResult> cut =
        pipeline_->Analyze(Scene().frame, c.options, &token);
    const absl::Time returned = absl::Now();
    watcher.join();
    const double cpu_after_s = ProcessCpuSeconds() - cpu_at_deadline;
    const double wall_after_ms =
        absl::ToDoubleMilliseconds(returned - deadline);
    EXPECT_EQ(cut.status().code(), absl::StatusCode::kDeadlineExceeded)
        << cut.status();
    EXPECT_LE(wall_after_ms, 100.0 * kSlowdown);
    EXPECT_LE(cpu_after_s * 1e3, 100.0 * kSlowdown);
    std::printf(
        "%-55s solo %7.0f ms, after the deadline %5.1f ms wall, %5.1f ms CPU\n",
        c.name.c_str(), absl::ToDoubleMilliseconds(solo), wall_after_ms,
        cpu_after_s * 1e3);
  }
}

TEST_F(CancellationTest, CancelFromAnotherThreadStopsTheStage) {
  const SlowCase c = SlowCases()[0];
  CancelToken token;
  std::thread canceller([&] {
    absl::SleepFor(absl::Milliseconds(150));
    token.Cancel();
  });
  const absl::Time t0 = absl::Now();
  absl::StatusOr<SceneResult> r =
      pipeline_->Analyze(Scene().frame, c.options, &token);
  canceller.join();
  EXPECT_THAT(r.status(), StatusIs(absl::StatusCode::kCancelled,
                                   ::testing::HasSubstr("cancelled in")));
  EXPECT_LE(absl::ToDoubleMilliseconds(absl::Now() - t0),
            150.0 + 100.0 * kSlowdown);
}

TEST_F(CancellationTest, BudgetsRefuseBeforeAnyWorkNamingTheLimit) {
  struct Refused {
    PipelineOptions options;
    const char* names;
  };
  const std::vector<Refused> refused = {
      {{.parameters = {{"structure.image_k_min", 1},
                       {"structure.image_k_max", 999},
                       {"structure.image_k_step", 1}}},
       "image_k_step"},
      {{.pipelines = {PipelineKind::kHoughMeanShift},
        .parameters = {{"hough_mean_shift.hough.theta_step_deg", 0.25},
                       {"hough_mean_shift.hough.phi_step_deg", 0.25},
                       {"hough_mean_shift.hough.vote_points", 1e6}}},
       "vote_points"},
      {{.pipelines = {PipelineKind::kHoughMeanShift},
        .parameters = {{"hough_mean_shift.mean_shift.sample_points", 1e6},
                       {"hough_mean_shift.mean_shift.max_iterations", 1000}}},
       "sample_points"},
  };
  for (const Refused& r : refused) {
    SCOPED_TRACE(r.names);
    const absl::Time t0 = absl::Now();
    const absl::StatusOr<SceneResult> result =
        pipeline_->Analyze(Scene().frame, r.options);
    EXPECT_THAT(result.status(),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         ::testing::AllOf(::testing::HasSubstr(r.names),
                                          ::testing::HasSubstr("limit"))));
    EXPECT_LE(absl::ToDoubleMilliseconds(absl::Now() - t0), 50.0 * kSlowdown);
  }
  // Known only from the data: a 1 m clustering tolerance without a voxel
  // grid visits every point from every point, and is stopped by its budget.
  PipelineOptions o{.pipelines = {PipelineKind::kTabletop}};
  o.parameters = {{"tabletop.cluster_tolerance_m", 1},
                  {"tabletop.leaf_size_m", 0}};
  EXPECT_THAT(pipeline_->Analyze(Scene().frame, o).status(),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       ::testing::HasSubstr("cluster_tolerance_m")));
}

// Structure discovery's budget is vertices x thresholds, from the frame's
// size: 100 image thresholds at full resolution fit a 640x480 frame, not a
// 1280x960 one, whose error says what to lower.
TEST_F(CancellationTest, LargeFramesNeedFewerThresholdsOrAScale) {
  RgbdFrame frame = Scene().frame;
  cv::resize(Scene().frame.color, frame.color, cv::Size(), 2, 2,
             cv::INTER_NEAREST);
  cv::resize(Scene().frame.depth, frame.depth, cv::Size(), 2, 2,
             cv::INTER_NEAREST);
  frame.color_intrinsics = Scene().frame.color_intrinsics.Scaled(2);
  frame.range_intrinsics = Scene().frame.range_intrinsics.Scaled(2);
  PipelineOptions o;
  o.parameters = {{"structure.image_scale", 1},
                  {"structure.image_k_min", 20},
                  {"structure.image_k_max", 1000},
                  {"structure.image_k_step", 10}};
  const absl::Time t0 = absl::Now();
  EXPECT_THAT(pipeline_->Analyze(frame, o).status(),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       ::testing::AllOf(::testing::HasSubstr("1228800"),
                                        ::testing::HasSubstr("image_scale"),
                                        ::testing::HasSubstr("limit"))));
  EXPECT_LE(absl::ToDoubleMilliseconds(absl::Now() - t0), 50.0 * kSlowdown);
}

// N copies of one point: an unorganized cloud on which a kd-tree cannot
// split, a z-buffer cell holds everything, and every radius search returns
// all. Each pipeline answers (with whatever the geometry allows) in about the
// time of an ordinary frame, not in O(N^2).
TEST_F(CancellationTest, IdenticalPointsCostLinearTime) {
  const synth::SyntheticScene& scene = Scene();
  for (const int n : {20000, 160000}) {
    SCOPED_TRACE(n);
    RgbdFrame frame = scene.frame;
    frame.depth = cv::Mat();
    frame.range_kind = RangeKind::kPoints;
    frame.points = PointCloud::Unorganized(
        std::vector<Eigen::Vector3f>(n, Eigen::Vector3f(0.1f, -0.05f, 1.2f)));
    for (const PipelineKind kind :
         {PipelineKind::kStructureDiscovery, PipelineKind::kTabletop,
          PipelineKind::kHoughMeanShift}) {
      SCOPED_TRACE(PipelineName(kind));
      CancelToken token(absl::Now() + absl::Seconds(30));
      const absl::Time t0 = absl::Now();
      const absl::StatusOr<SceneResult> r =
          pipeline_->Analyze(frame, {.pipelines = {kind}}, &token);
      const double ms = absl::ToDoubleMilliseconds(absl::Now() - t0);
      EXPECT_NE(r.status().code(), absl::StatusCode::kDeadlineExceeded);
      EXPECT_LE(ms, 3000.0 * kSlowdown) << r.status();
      std::printf("%d identical points, %-20s %7.1f ms: %s\n", n,
                  PipelineName(kind), ms, r.status().ToString().c_str());
    }
  }
}

}  // namespace
}  // namespace discern::pipeline
