// The building blocks of the Hough + mean shift pipeline: the 3D Hough
// accumulator and mean shift.

#include <cmath>
#include <random>
#include <set>

#include "core/planes/internal/frame_points.h"
#include "core/planes/internal/hough.h"
#include "core/planes/internal/key_index.h"
#include "core/planes/internal/mean_shift.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace discern::planes_internal {
namespace {

constexpr double kDeg = M_PI / 180.0;

// `count` points on n . x = rho within +-noise, spread over a 1 m square around
// the foot point.
std::vector<Eigen::Vector3f> PlanePoints(const Eigen::Vector3f& n, float rho,
                                         int count, float noise,
                                         uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f), e(-noise, noise);
  const Eigen::Vector3f a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<Eigen::Vector3f> out;
  // One draw per statement (the operands' order is unspecified), in the order
  // g++ evaluated the former one-expression form, so the points are unchanged.
  for (int i = 0; i < count; ++i) {
    const float off = e(rng);
    const float along_b = u(rng);
    const float along_a = u(rng);
    out.push_back(rho * n + along_a * a + along_b * b + off * n);
  }
  return out;
}

TEST(StrongestHoughPlane, FindsTheMajorPlaneWithinABinDespiteClutter) {
  const Eigen::Vector3f n = Eigen::Vector3f(0.2f, -0.7f, -0.6f).normalized();
  std::vector<Eigen::Vector3f> pts = PlanePoints(n, -1.0f, 800, 0.005f, 1);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 400; ++i) {
    const float z = u(rng);  // drawn z, y, x: g++'s order of the former call
    const float y = u(rng);
    const float x = u(rng);
    pts.emplace_back(x, y, 1.5f + z);
  }
  std::vector<int> all(pts.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const auto peak = StrongestHoughPlane(pts, all, 3 * kDeg, 3 * kDeg, 0.02);
  ASSERT_TRUE(peak.has_value());
  // n towards the camera, d = 1: the plane n . x + 1 = 0.
  const double angle = std::acos(std::abs(peak->plane.head<3>().dot(n))) / kDeg;
  EXPECT_LT(angle, 3.0);
  EXPECT_NEAR(peak->plane[3], 1.0, 0.03);
  EXPECT_GT(peak->votes, 500.0f);
  // The paper's parameter ranges.
  EXPECT_GE(peak->theta_rad, 0.0);
  EXPECT_LE(peak->theta_rad, M_PI);
  EXPECT_GE(peak->phi_rad, -M_PI / 2);
  EXPECT_LE(peak->phi_rad, M_PI / 2);
}

TEST(StrongestHoughPlane, NoSampleGivesNoPlane) {
  EXPECT_FALSE(
      StrongestHoughPlane({}, {}, 3 * kDeg, 3 * kDeg, 0.02).has_value());
}

TEST(FitPlane, LeastSquaresRecoversTheNormalOrientedTowardsTheCamera) {
  const Eigen::Vector3f n =
      Eigen::Vector3f(0.0f, 0.6f, 0.8f);  // away from the camera
  const std::vector<Eigen::Vector3f> pts = PlanePoints(n, 1.2f, 500, 0.002f, 3);
  std::vector<int> all(pts.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  Eigen::Vector4f plane;
  ASSERT_TRUE(FitPlane(pts, all, plane));
  EXPECT_NEAR(plane.head<3>().dot(-n), 1.0, 1e-4);
  EXPECT_NEAR(plane[3], 1.2, 2e-3);
  EXPECT_FALSE(FitPlane(pts, {0, 1}, plane));
}

TEST(MeanShift, SeparatesBlobsByPositionAndByColourAndFindsTheirCount) {
  std::mt19937_64 rng(4);
  std::normal_distribution<float> g(0.0f, 0.3f);
  std::vector<Feature6> samples;
  // Three blobs (scaled units): two at the same place with different colours,
  // one elsewhere.
  const Feature6 centres[3] = {(Feature6() << 0, 0, 0, 0, 0, 0).finished(),
                               (Feature6() << 0, 0, 0, 6, 0, 0).finished(),
                               (Feature6() << 8, 0, 0, 0, 0, 0).finished()};
  for (int b = 0; b < 3; ++b) {
    for (int i = 0; i < 100; ++i) {
      Feature6 f = centres[b];
      for (int k = 0; k < 6; ++k) f[k] += g(rng);
      samples.push_back(f);
    }
  }
  const MeanShiftResult r = MeanShift(samples, {});
  ASSERT_EQ(r.count, 3);
  for (int b = 0; b < 3; ++b) {
    std::set<int> ids(r.cluster.begin() + 100 * b,
                      r.cluster.begin() + 100 * (b + 1));
    EXPECT_EQ(ids.size(), 1u) << "blob " << b;
  }
  EXPECT_NE(r.cluster[0], r.cluster[100]);
  EXPECT_NE(r.cluster[0], r.cluster[200]);
  // Queries join the cluster of their nearest sample; far ones join none.
  const std::vector<int> q = AssignToNearestSample(
      samples, r.cluster,
      {centres[2], (Feature6() << 50, 50, 50, 0, 0, 0).finished()}, 1.5f);
  EXPECT_EQ(q[0], r.cluster[200]);
  EXPECT_EQ(q[1], -1);
}

TEST(MeanShift, ResultDoesNotDependOnTheThreadCount) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 10.0f);
  std::vector<Feature6> samples(600);
  for (Feature6& f : samples) {
    for (int k = 0; k < 6; ++k) f[k] = u(rng);
  }
  const MeanShiftResult one = MeanShift(samples, {.threads = 1});
  const MeanShiftResult two = MeanShift(samples, {.threads = 2});
  EXPECT_EQ(one.cluster, two.cluster);
  EXPECT_EQ(one.count, two.count);
  EXPECT_EQ(AssignToNearestSample(samples, one.cluster, samples, 1.5f, 1),
            AssignToNearestSample(samples, one.cluster, samples, 1.5f, 2));
}

TEST(KeyIndex, GivesDenseIdsInInsertionOrderAndGrows) {
  KeyIndex index(2);
  for (int i = 0; i < 1000; ++i)
    EXPECT_EQ(index.FindOrInsert(CellKey(i, -i, 3 * i)), i);
  EXPECT_EQ(index.size(), 1000u);
  EXPECT_EQ(index.FindOrInsert(CellKey(7, -7, 21)), 7);
  EXPECT_EQ(index.Find(CellKey(999, -999, 2997)), 999);
  EXPECT_EQ(index.Find(CellKey(1, 1, 1)), -1);
}

}  // namespace
}  // namespace discern::planes_internal
