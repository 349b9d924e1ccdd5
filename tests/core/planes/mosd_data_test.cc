// Whole-set quality of both plane pipelines on the 45 mOSD learn scenes
// (skipped without the data): the table plane against a least-squares fit to
// the ground-truth table points, and the found rate (mask IoU >= 0.5 of the
// label image, core/eval) overall and per category, asserted at floors just
// under the measured figures (docs/plane-pipelines.md).

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "Eigen/Eigenvalues"
#include "core/eval/dataset_evaluation.h"
#include "core/eval/metrics.h"
#include "core/io/mosd.h"
#include "core/planes/hough_mean_shift.h"
#include "core/planes/tabletop.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::planes {
namespace {

// The least-squares plane normal of the ground-truth table points (label 1),
// towards the camera.
Eigen::Vector3d TableNormal(const io::MosdScene& scene) {
  const PointCloud& cloud = scene.frame.points;
  std::vector<Eigen::Vector3d> table;
  for (int y = 0; y < cloud.height; ++y) {
    for (int x = 0; x < cloud.width; ++x) {
      if (scene.object_labels.at<int>(y, x) == io::kMosdTableLabel &&
          IsValidPoint(cloud.at(x, y))) {
        table.push_back(cloud.at(x, y).cast<double>());
      }
    }
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : table) mean += p;
  mean /= static_cast<double>(table.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : table)
    cov += (p - mean) * (p - mean).transpose();
  Eigen::Vector3d n =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  return n.dot(mean) > 0 ? -n : n;
}

double SupportAngleDeg(const PlaneSegmentation& seg,
                       const Eigen::Vector3d& truth) {
  for (const Plane& p : seg.planes) {
    if (p.role != PlaneRole::kSupport) continue;
    const double c =
        p.coefficients.head<3>().cast<double>().normalized().dot(truth);
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
  }
  return 180.0;
}

double FoundRate(const eval::EvalTotals& t) {
  return t.objects > 0 ? double(t.found_mask) / t.objects : 0.0;
}

TEST(PlanePipelinesOnMosd, TablePlaneAndFoundRatesOverTheWholeLearnSet) {
  DISCERN_REQUIRE_DATA(dir, "mosd/learn");
  const std::vector<std::string> files = io::ListMosdScenes(dir.string());
  ASSERT_EQ(files.size(), 45u);
  int hough_table = 0, tabletop_table = 0;
  eval::DatasetEvaluation hough_eval, tabletop_eval;
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    ASSERT_OK_AND_ASSIGN(io::MosdScene scene, io::ReadMosdScene(file));
    const Eigen::Vector3d truth = TableNormal(scene);
    const eval::GroundTruth gt{.object_labels = scene.object_labels,
                               .category = scene.category};
    ASSERT_OK_AND_ASSIGN(PlaneSegmentation hough,
                         SegmentHoughMeanShift(scene.frame));
    ASSERT_OK_AND_ASSIGN(PlaneSegmentation tabletop,
                         SegmentTabletop(scene.frame));
    hough_table += SupportAngleDeg(hough, truth) <= 5.0;
    tabletop_table += SupportAngleDeg(tabletop, truth) <= 5.0;
    ASSERT_OK_AND_ASSIGN(eval::FrameEvaluation he,
                         eval::EvaluateFrame(gt, hough.clusters, hough.labels));
    ASSERT_OK_AND_ASSIGN(
        eval::FrameEvaluation te,
        eval::EvaluateFrame(gt, tabletop.clusters, tabletop.labels));
    hough_eval.Add(he);
    tabletop_eval.Add(te);
  }
  std::printf("Hough + mean shift on the mOSD learn set:\n%s\n",
              eval::FormatTable(hough_eval).c_str());
  std::printf("Tabletop (PCL) on the mOSD learn set:\n%s\n",
              eval::FormatTable(tabletop_eval).c_str());
  std::printf("table normal within 5 degrees: hough %d/45, tabletop %d/45\n",
              hough_table, tabletop_table);

  // The table plane: within 5 degrees in at least 95 % of the scenes (measured:
  // 45/45 for both).
  EXPECT_GE(hough_table, 43);
  EXPECT_GE(tabletop_table, 43);
  // Found rates (mask IoU >= 0.5), floors just under the measured figures.
  EXPECT_GE(FoundRate(hough_eval.overall()), 0.83);
  EXPECT_GE(FoundRate(tabletop_eval.overall()),
            0.83);  // the target is at least 0.750
  // Measured (hough, tabletop): boxes 92.1 / 100.0 %, stacked_boxes 55.0 / 45.0
  // %, occluded 87.5 / 93.8 %, cylindrical 89.5 / 86.8 %; overall 83.9 / 84.8
  // %.
  const std::map<std::string, std::pair<double, double>> floors = {
      {"boxes", {0.90, 0.97}},
      {"stacked_boxes", {0.50, 0.40}},
      {"occluded", {0.85, 0.90}},
      {"cylindrical", {0.87, 0.84}}};
  for (const auto& [category, floor] : floors) {
    ASSERT_TRUE(hough_eval.per_category().contains(category)) << category;
    EXPECT_GE(FoundRate(hough_eval.per_category().at(category)), floor.first)
        << category;
    EXPECT_GE(FoundRate(tabletop_eval.per_category().at(category)),
              floor.second)
        << category;
  }
}

}  // namespace
}  // namespace discern::planes
