#include "core/synth/internal/convex_distance.h"

#include <cmath>

#include "gtest/gtest.h"

namespace discern::synth_internal {
namespace {

using synth::ShapeKind;

Primitive Make(ShapeKind shape, const Eigen::Vector3d& half,
               const Eigen::Vector3d& centre,
               const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity()) {
  Primitive p;
  p.shape = shape;
  p.half = half;
  p.center = centre;
  p.rotated = true;
  p.rotation = rotation;
  return p;
}

// Touching placement relies on exact gaps: two spheres 3 cm apart surface to
// surface, and a sphere beside a box face.
TEST(ConvexDistance, GivesExactGapsBetweenSeparatedShapes) {
  const Primitive a = Make(ShapeKind::kSphere, {0.05, 0.05, 0.05}, {0, 0, 0});
  const Primitive b =
      Make(ShapeKind::kSphere, {0.04, 0.04, 0.04}, {0.12, 0, 0});
  EXPECT_NEAR(ConvexDistance(a, b), 0.03, 1e-7);
  const Primitive box = Make(ShapeKind::kBox, {0.1, 0.2, 0.3}, {0, 0.3, 0});
  EXPECT_NEAR(ConvexDistance(a, box), 0.3 - 0.2 - 0.05, 1e-7);
  // Box corner to box corner along the diagonal, one box turned.
  const Primitive c = Make(ShapeKind::kBox, {0.1, 0.1, 0.1}, {0, 0, 0});
  const Primitive d = Make(
      ShapeKind::kBox, {0.1, 0.1, 0.1}, {0.3, 0, 0},
      Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  EXPECT_NEAR(ConvexDistance(c, d), 0.3 - 0.1 - 0.1 * std::sqrt(2.0), 1e-7);
  // Upright cylinders side by side, and an ellipsoid above a box.
  const Primitive e = Make(ShapeKind::kCylinder, {0.03, 0.03, 0.1}, {0, 0, 0});
  const Primitive f =
      Make(ShapeKind::kCylinder, {0.05, 0.05, 0.05}, {0.06, 0.08, 0.02});
  EXPECT_NEAR(ConvexDistance(e, f), 0.1 - 0.08, 1e-7);
  const Primitive g =
      Make(ShapeKind::kEllipsoid, {0.08, 0.05, 0.02}, {0.02, 0.01, 0.35});
  EXPECT_NEAR(ConvexDistance(c, g), 0.35 - 0.02 - 0.1, 1e-7);
}

// Overlapping or touching hulls are at distance 0; a bowl counts as its solid
// hemisphere, so a small sphere in its opening overlaps it.
TEST(ConvexDistance, IsZeroForOverlappingShapes) {
  const Primitive a = Make(ShapeKind::kBox, {0.1, 0.1, 0.1}, {0, 0, 0});
  const Primitive b =
      Make(ShapeKind::kSphere, {0.05, 0.05, 0.05}, {0.12, 0, 0});
  EXPECT_EQ(ConvexDistance(a, b), 0.0);
  const Primitive c = Make(ShapeKind::kBox, {0.1, 0.1, 0.1}, {0.05, 0.05, 0});
  EXPECT_EQ(ConvexDistance(a, c), 0.0);
  Primitive bowl = Make(ShapeKind::kBowl, {0.08, 0.08, 0.04}, {0, 0, 0});
  bowl.thickness_m = 0.005;
  const Primitive inside =
      Make(ShapeKind::kSphere, {0.02, 0.02, 0.02}, {0, 0, 0.02});
  EXPECT_EQ(ConvexDistance(bowl, inside), 0.0);
  const Primitive above =
      Make(ShapeKind::kSphere, {0.02, 0.02, 0.02}, {0, 0, 0.08});
  EXPECT_NEAR(ConvexDistance(bowl, above), 0.08 - 0.02 - 0.04, 1e-7);
}

// The support point is the farthest hull point: a box's corner, a bowl's
// bottom or rim.
TEST(SupportPoint, FindsTheFarthestPoint) {
  const Primitive a = Make(ShapeKind::kBox, {0.1, 0.2, 0.3}, {1, 2, 3});
  EXPECT_TRUE(
      SupportPoint(a, {1, -1, 1}).isApprox(Eigen::Vector3d(1.1, 1.8, 3.3)));
  const Primitive bowl = Make(ShapeKind::kBowl, {0.08, 0.08, 0.04}, {0, 0, 0});
  EXPECT_NEAR(SupportPoint(bowl, {0, 0, -1}).z(), -0.04, 1e-12);
  EXPECT_NEAR(SupportPoint(bowl, {0, 0, 1}).z(), 0.04, 1e-12);
  EXPECT_NEAR(SupportPoint(bowl, {1, 0, 0.01}).x(), 0.08, 1e-12);
}

}  // namespace
}  // namespace discern::synth_internal
