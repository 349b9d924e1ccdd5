#include "core/synth/clutter_generator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace discern::synth {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0)
      return false;
  }
  return true;
}

// Signed distance (negative inside) from a point in a primitive's frame to
// its surface, metres; exact for boxes, cylinders and spheres, first order for
// ellipsoids, a bound that is exact on the surface for the shells.
double PrimitiveDistance(ShapeKind shape, const Eigen::Vector3d& dimensions,
                         double wall, const Eigen::Vector3d& p) {
  const Eigen::Vector3d h = 0.5 * dimensions;
  auto cylinder = [](const Eigen::Vector3d& q, double r, double z0, double z1) {
    const double mid = 0.5 * (z0 + z1), hh = 0.5 * (z1 - z0);
    const Eigen::Vector2d d(q.head<2>().norm() - r, std::abs(q.z() - mid) - hh);
    return std::min(d.maxCoeff(), 0.0) + d.cwiseMax(0.0).norm();
  };
  switch (shape) {
    case ShapeKind::kBox: {
      const Eigen::Vector3d q = p.cwiseAbs() - h;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case ShapeKind::kCylinder:
      return cylinder(p, h.x(), -h.z(), h.z());
    case ShapeKind::kSphere:
      return p.norm() - h.x();
    case ShapeKind::kEllipsoid: {
      const Eigen::Vector3d q = p.cwiseQuotient(h);
      const double k = q.norm();
      return (k - 1.0) * k / p.cwiseQuotient(h.cwiseProduct(h)).norm();
    }
    case ShapeKind::kBowl: {
      // The spherical shell cut by the rim's plane.
      const Eigen::Vector3d q = p - Eigen::Vector3d(0, 0, h.z());
      return std::max(std::abs(q.norm() - (h.x() - 0.5 * wall)) - 0.5 * wall,
                      q.z());
    }
    case ShapeKind::kOpenCylinder:
      return std::max(cylinder(p, h.x(), -h.z(), h.z()),
                      -cylinder(p, h.x() - wall, -h.z() + wall, h.z() + 1.0));
    case ShapeKind::kCompound:
      break;
  }
  return 1e9;
}

// Signed distance from a colour-frame point to an object (the union of its
// parts for compounds).
double ObjectDistance(const SceneObject& o, const Eigen::Vector3d& p) {
  if (o.shape != ShapeKind::kCompound) {
    return PrimitiveDistance(o.shape, o.dimensions, o.wall_thickness_m,
                             o.pose.inverse() * p);
  }
  double d = 1e9;
  for (const ObjectPart& part : o.parts) {
    d = std::min(
        d, PrimitiveDistance(part.shape, part.dimensions, part.wall_thickness_m,
                             part.pose.inverse() * p));
  }
  return d;
}

// The lowest world height of a primitive (pose in the world frame).
double PrimitiveBottom(ShapeKind shape, const Eigen::Isometry3d& pose,
                       const Eigen::Vector3d& dimensions) {
  const Eigen::Vector3d h = 0.5 * dimensions;
  const Eigen::Matrix3d& r = pose.linear();
  const double z = pose.translation().z();
  const Eigen::Vector3d up_local = r.row(2).transpose();  // world z, local
  switch (shape) {
    case ShapeKind::kBox:
      return z - h.cwiseProduct(up_local.cwiseAbs()).sum();
    case ShapeKind::kCylinder:
    case ShapeKind::kOpenCylinder:
      return z - std::abs(up_local.z()) * h.z() -
             h.x() * up_local.head<2>().norm();
    case ShapeKind::kSphere:
      return z - h.x();
    case ShapeKind::kEllipsoid:
      return z - h.cwiseProduct(up_local).norm();
    case ShapeKind::kBowl:  // bowls stand upright
      return z + h.z() - h.x();
    case ShapeKind::kCompound:
      break;
  }
  return 1e9;
}

double ObjectBottom(const SceneObject& o, const Eigen::Isometry3d& to_world) {
  if (o.shape != ShapeKind::kCompound)
    return PrimitiveBottom(o.shape, to_world * o.pose, o.dimensions);
  double z = 1e9;
  for (const ObjectPart& part : o.parts)
    z = std::min(
        z, PrimitiveBottom(part.shape, to_world * part.pose, part.dimensions));
  return z;
}

const ScenePlane* FindPlane(const SyntheticScene& s, const std::string& name) {
  for (const ScenePlane& p : s.planes) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

double PlaneDistance(const ScenePlane& plane, const Eigen::Vector3d& p) {
  return plane.coefficients.head<3>().dot(p) + plane.coefficients.w();
}

// Pairs of objects seen in contact: 4-neighbour pixels of the two labels whose
// exact 3D points are within 1 cm (touching surfaces; an occlusion edge jumps
// in depth).
std::set<std::pair<int, int>> ContactPairs(const SyntheticScene& s) {
  const cv::Mat& labels = s.instance_labels;
  const cv::Mat& depth = s.ideal_depth;
  const CameraIntrinsics& k = s.frame.color_intrinsics;
  std::set<std::pair<int, int>> pairs;
  for (int y = 0; y + 1 < labels.rows; ++y) {
    for (int x = 0; x + 1 < labels.cols; ++x) {
      const int a = labels.at<int>(y, x);
      if (a < 2) continue;
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
        const int b = labels.at<int>(y + dy, x + dx);
        if (b < 2 || b == a) continue;
        const Eigen::Vector3d p =
            k.BackProject(Eigen::Vector2d(x, y), depth.at<float>(y, x));
        const Eigen::Vector3d q = k.BackProject(
            Eigen::Vector2d(x + dx, y + dy), depth.at<float>(y + dy, x + dx));
        if ((p - q).norm() < 0.01)
          pairs.insert({std::min(a, b), std::max(a, b)});
      }
    }
  }
  return pairs;
}

// Seeds 1-50 at the default options (Kinect noise), generated once; the
// colour and noisy depth are dropped to save memory.
class ClutterScenes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenes_ = new std::vector<SyntheticScene>();
    for (uint64_t seed = 1; seed <= 50; ++seed) {
      absl::StatusOr<SyntheticScene> s = GenerateClutterScene({.seed = seed});
      ASSERT_TRUE(s.ok()) << "seed " << seed << ": " << s.status();
      for (int y = 0; y < s->instance_labels.rows; ++y) {
        for (int x = 0; x < s->instance_labels.cols; ++x) {
          if (s->instance_labels.at<int>(y, x) < 2) continue;
          ++object_pixels_;
          valid_object_depth_ += s->frame.depth.at<float>(y, x) > 0.0f;
        }
      }
      s->frame.color.release();
      s->frame.depth.release();
      scenes_->push_back(*std::move(s));
    }
  }
  static void TearDownTestSuite() {
    delete scenes_;
    scenes_ = nullptr;
  }
  static std::vector<SyntheticScene>* scenes_;
  static long object_pixels_;
  static long valid_object_depth_;
};

std::vector<SyntheticScene>* ClutterScenes::scenes_ = nullptr;
long ClutterScenes::object_pixels_ = 0;
long ClutterScenes::valid_object_depth_ = 0;

// The same seed gives byte-identical colour, depth and labels; another seed a
// different scene.
TEST(GenerateClutterScene, SameSeedGivesIdenticalBytesAndOtherSeedsDiffer) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene a, GenerateClutterScene({.seed = 7}));
  ASSERT_OK_AND_ASSIGN(SyntheticScene b, GenerateClutterScene({.seed = 7}));
  ASSERT_OK_AND_ASSIGN(SyntheticScene c, GenerateClutterScene({.seed = 8}));
  EXPECT_TRUE(SameMat(a.frame.color, b.frame.color));
  EXPECT_TRUE(SameMat(a.frame.depth, b.frame.depth));
  EXPECT_TRUE(SameMat(a.instance_labels, b.instance_labels));
  EXPECT_TRUE(SameMat(a.ideal_depth, b.ideal_depth));
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_TRUE(a.objects[i].pose.isApprox(b.objects[i].pose, 0.0));
  }
  EXPECT_EQ(a.frame.frame_id, "clutter_000000");
  EXPECT_FALSE(SameMat(a.frame.color, c.frame.color));
  EXPECT_FALSE(SameMat(a.instance_labels, c.instance_labels));
}

// The noise level changes only the noise: labels and exact depth are the
// same at every level.
TEST(GenerateClutterScene, NoiseLevelDoesNotChangeTheLayout) {
  ASSERT_OK_AND_ASSIGN(
      SyntheticScene none,
      GenerateClutterScene({.seed = 3, .noise_level = NoiseLevel::kNone}));
  ASSERT_OK_AND_ASSIGN(
      SyntheticScene strong,
      GenerateClutterScene({.seed = 3, .noise_level = NoiseLevel::kStrong}));
  EXPECT_TRUE(SameMat(none.instance_labels, strong.instance_labels));
  EXPECT_TRUE(SameMat(none.ideal_depth, strong.ideal_depth));
  EXPECT_TRUE(SameMat(none.frame.depth, none.ideal_depth));
  EXPECT_FALSE(SameMat(strong.frame.depth, strong.ideal_depth));
}

// Seeds 1-50: 8..20 objects per scene, mean near 12, and the range is used
// (measured: 8..19, mean 12.46; 12 scenes with 8).
TEST_F(ClutterScenes, ObjectCountsSpanEightToTwentyWithMeanNearTwelve) {
  int lo = 100, hi = 0, total = 0;
  for (const SyntheticScene& s : *scenes_) {
    const int n = static_cast<int>(s.objects.size());
    lo = std::min(lo, n);
    hi = std::max(hi, n);
    total += n;
  }
  const double mean = static_cast<double>(total) / scenes_->size();
  std::printf("objects per scene: %d..%d, mean %.2f\n", lo, hi, mean);
  EXPECT_GE(lo, 8);
  EXPECT_LE(hi, 20);
  EXPECT_NEAR(mean, 12.0, 1.0);
  EXPECT_LE(lo, 9);
  EXPECT_GE(hi, 17);
}

// Every object is in the label image with at least 400 pixels and a quarter of
// its in-image pixels visible, its pixel count and box are those of the label
// image, and the label image holds exactly 0, 1 and the object ids.
TEST_F(ClutterScenes, EveryObjectIsVisibleAndCountedInTheLabelImage) {
  int smallest = 1 << 30;
  double least_visible = 1.0;
  for (const SyntheticScene& s : *scenes_) {
    std::map<int, int> counts;
    std::map<int, PixelBox> boxes;
    for (int y = 0; y < s.instance_labels.rows; ++y) {
      for (int x = 0; x < s.instance_labels.cols; ++x) {
        const int l = s.instance_labels.at<int>(y, x);
        ++counts[l];
        auto [it, fresh] = boxes.try_emplace(l, PixelBox{x, y, x, y});
        PixelBox& b = it->second;
        b = {std::min(b.x_min, x), std::min(b.y_min, y), std::max(b.x_max, x),
             std::max(b.y_max, y)};
      }
    }
    ASSERT_EQ(counts.size(), s.objects.size() + 2) << s.frame.frame_id;
    EXPECT_GT(counts[0], 0);
    for (size_t i = 0; i < s.objects.size(); ++i) {
      const SceneObject& o = s.objects[i];
      EXPECT_EQ(o.id, static_cast<int>(i) + 2);
      EXPECT_EQ(counts[o.id], o.visible_pixel_count);
      EXPECT_GE(o.visible_pixel_count, 400);
      EXPECT_GE(o.visible_fraction, 0.25);
      EXPECT_GE(o.unoccluded_pixel_count, o.visible_pixel_count);
      EXPECT_EQ(o.box.x_min, boxes[o.id].x_min);
      EXPECT_EQ(o.box.y_max, boxes[o.id].y_max);
      smallest = std::min(smallest, o.visible_pixel_count);
      least_visible = std::min(least_visible, o.visible_fraction);
    }
  }
  std::printf("smallest object %d px, least visible fraction %.3f\n", smallest,
              least_visible);
}

// Label 1 is the support table, always in view with a large area, and its
// plane is the first; objects have valid (noisy Kinect) depth on almost all of
// their pixels (measured 93.5 %; the rest are edge and dropout holes).
TEST_F(ClutterScenes, SupportTableIsLabelOneAndDepthIsValidOnObjects) {
  for (const SyntheticScene& s : *scenes_) {
    int table = 0;
    for (int y = 0; y < s.instance_labels.rows; ++y) {
      for (int x = 0; x < s.instance_labels.cols; ++x)
        table += s.instance_labels.at<int>(y, x) == 1;
    }
    EXPECT_GT(table, 20000) << s.frame.frame_id;
    ASSERT_GE(s.planes.size(), 3u);
    EXPECT_EQ(s.planes[0].name, "table");
    EXPECT_EQ(s.planes[0].label, 1);
    for (size_t i = 1; i < s.planes.size(); ++i)
      EXPECT_EQ(s.planes[i].label, 0);
  }
  const double valid =
      static_cast<double>(valid_object_depth_) / object_pixels_;
  std::printf("object pixels with valid depth: %.4f\n", valid);
  EXPECT_GT(valid, 0.9);
}

// Clutter: in most scenes some objects are seen touching (adjacent labels
// within 1 cm in 3D) and some are stacked with the two in contact in the
// image; most scenes have occluded objects. Measured over seeds 1-50: touching
// 46/50 (134 touching pairs), stacked 41/50, occluded (visible fraction < 0.9)
// 50/50.
TEST_F(ClutterScenes, MostScenesHaveTouchingAndStackedPairs) {
  int touching = 0, stacked = 0, occluded = 0, touching_pairs = 0;
  for (const SyntheticScene& s : *scenes_) {
    const std::set<std::pair<int, int>> contacts = ContactPairs(s);
    bool any_stacked = false, any_touching = false, any_occluded = false;
    for (const auto& [a, b] : contacts) {
      const SceneObject& oa = s.objects[a - 2];
      const SceneObject& ob = s.objects[b - 2];
      const bool stack = oa.resting_on == b || ob.resting_on == a;
      any_stacked = any_stacked || stack;
      if (!stack) {
        any_touching = true;
        ++touching_pairs;
      }
    }
    for (const SceneObject& o : s.objects)
      any_occluded = any_occluded || o.visible_fraction < 0.9;
    touching += any_touching;
    stacked += any_stacked;
    occluded += any_occluded;
  }
  std::printf(
      "scenes with touching %d, stacked %d, occluded %d of %zu; %d "
      "touching pairs\n",
      touching, stacked, occluded, scenes_->size(), touching_pairs);
  EXPECT_GE(touching, 40);
  EXPECT_GE(stacked, 35);
  EXPECT_GE(occluded, 45);
}

// The scenes mix every shape kind, leaning objects, compounds of 2-3 parts,
// objects on a second surface, objects cut by the image border and touching
// objects of the same colour. Measured over seeds 1-50 (623 objects): box 167,
// cylinder 127, sphere 18, bowl 65, cup 60, ellipsoid 64, compound 122;
// leaning 48; 53 objects on a second surface in 31 scenes; side walls in 25;
// 54 objects cut by the border; same-colour contact in 26 scenes.
TEST_F(ClutterScenes, ShapesAndPlacementsAreVaried) {
  std::map<ShapeKind, int> kinds;
  int leaning = 0, on_second = 0, second_scenes = 0, side_walls = 0, cut = 0,
      same_color_scenes = 0, objects = 0;
  for (const SyntheticScene& s : *scenes_) {
    const ScenePlane* second = FindPlane(s, "second_surface");
    second_scenes += second != nullptr;
    side_walls += FindPlane(s, "side_wall") != nullptr;
    for (const SceneObject& o : s.objects) {
      ++objects;
      ++kinds[o.shape];
      if (o.shape == ShapeKind::kCompound) {
        EXPECT_GE(o.parts.size(), 2u);
        EXPECT_LE(o.parts.size(), 3u);
      } else {
        EXPECT_TRUE(o.parts.empty());
      }
      if (o.leaning_on > 0) {
        ++leaning;
        // Tilted: its axis is 12-30 degrees from the vertical.
        const Eigen::Vector3d up =
            (s.world_to_color.inverse() * o.pose).linear().col(2);
        const double tilt_deg = std::acos(up.z()) * 180.0 / M_PI;
        EXPECT_GT(tilt_deg, 11.9);
        EXPECT_LT(tilt_deg, 30.1);
      }
      if (o.resting_on == 0) {
        ++on_second;
        EXPECT_NE(second, nullptr);
      }
      cut += o.box.x_min == 0 || o.box.y_min == 0 ||
             o.box.x_max == s.instance_labels.cols - 1 ||
             o.box.y_max == s.instance_labels.rows - 1;
    }
    bool same = false;
    for (const auto& [a, b] : ContactPairs(s))
      same = same || s.objects[a - 2].color == s.objects[b - 2].color;
    same_color_scenes += same;
  }
  std::printf(
      "objects %d: box %d cylinder %d sphere %d bowl %d cup %d "
      "ellipsoid %d compound %d; leaning %d, on second surface %d "
      "(scenes with one %d, side walls %d), cut by the border %d, "
      "scenes with same-colour contact %d\n",
      objects, kinds[ShapeKind::kBox], kinds[ShapeKind::kCylinder],
      kinds[ShapeKind::kSphere], kinds[ShapeKind::kBowl],
      kinds[ShapeKind::kOpenCylinder], kinds[ShapeKind::kEllipsoid],
      kinds[ShapeKind::kCompound], leaning, on_second, second_scenes,
      side_walls, cut, same_color_scenes);
  for (ShapeKind k : {ShapeKind::kBox, ShapeKind::kCylinder, ShapeKind::kSphere,
                      ShapeKind::kBowl, ShapeKind::kOpenCylinder,
                      ShapeKind::kEllipsoid, ShapeKind::kCompound}) {
    EXPECT_GE(kinds[k], 10) << static_cast<int>(k);
  }
  EXPECT_GE(leaning, 20);
  EXPECT_GE(second_scenes, 25);
  EXPECT_GE(on_second, 30);
  EXPECT_GE(side_walls, 10);
  EXPECT_GE(cut, 20);
  EXPECT_GE(same_color_scenes, 10);
}

// Objects rest exactly on what they stand on: the table top, the second
// surface or the top of the object below; and no two objects share a point
// more than 1 mm inside both (random points in each nearby pair's bounds).
TEST_F(ClutterScenes, ObjectsRestOnTheirSupportsWithoutInterpenetrating) {
  int pairs_checked = 0;
  for (int index = 0; index < 20; ++index) {
    const SyntheticScene& s = (*scenes_)[index];
    const Eigen::Isometry3d to_world = s.world_to_color.inverse();
    const ScenePlane* second = FindPlane(s, "second_surface");
    for (const SceneObject& o : s.objects) {
      const double bottom = ObjectBottom(o, to_world);
      if (o.resting_on == 1) {
        EXPECT_NEAR(bottom, s.table_height_m, 1e-6) << o.id;
      } else if (o.resting_on == 0) {
        ASSERT_NE(second, nullptr);
        const Eigen::Vector3d p =
            s.world_to_color *
            Eigen::Vector3d((to_world * o.pose).translation().x(),
                            (to_world * o.pose).translation().y(), bottom);
        EXPECT_NEAR(PlaneDistance(*second, p), 0.0, 1e-6) << o.id;
      } else {
        const SceneObject& base = s.objects[o.resting_on - 2];
        const double top = (to_world * base.pose).translation().z() +
                           0.5 * base.dimensions.z();
        EXPECT_NEAR(bottom, top, 1e-6) << o.id;
        EXPECT_TRUE(base.shape == ShapeKind::kBox ||
                    base.shape == ShapeKind::kCylinder);
      }
    }
    uint64_t state = 12345 + index;
    auto uniform = [&state]() {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      return static_cast<double>(state >> 11) * 0x1.0p-53;
    };
    for (size_t i = 0; i < s.objects.size(); ++i) {
      for (size_t j = i + 1; j < s.objects.size(); ++j) {
        const SceneObject &a = s.objects[i], &b = s.objects[j];
        const double ra = 0.5 * a.dimensions.norm(),
                     rb = 0.5 * b.dimensions.norm();
        if ((a.pose.translation() - b.pose.translation()).norm() > ra + rb)
          continue;
        ++pairs_checked;
        for (int n = 0; n < 3000; ++n) {
          const Eigen::Vector3d local((uniform() - 0.5) * a.dimensions.x(),
                                      (uniform() - 0.5) * a.dimensions.y(),
                                      (uniform() - 0.5) * a.dimensions.z());
          const Eigen::Vector3d p = a.pose * local;
          ASSERT_FALSE(ObjectDistance(a, p) < -1e-3 &&
                       ObjectDistance(b, p) < -1e-3)
              << s.frame.frame_id << " objects " << a.id << " and " << b.id;
        }
      }
    }
  }
  EXPECT_GT(pairs_checked, 100);
}

// Noise-free: every object pixel back-projects onto its object's surface
// within 1 mm (bowls and cups included: their insides are seen from above),
// every table pixel onto the table plane inside its rectangle, and background
// pixels onto the wall, floor, side wall or second surface planes, or below
// the second surface (the front and sides of the shelf or second table).
TEST(GenerateClutterScene, LabelsMatchGeometry) {
  for (uint64_t seed : {2u, 11u, 29u}) {
    ASSERT_OK_AND_ASSIGN(
        SyntheticScene s,
        GenerateClutterScene({.seed = seed, .noise_level = NoiseLevel::kNone}));
    const CameraIntrinsics& k = s.frame.color_intrinsics;
    const Eigen::Isometry3d to_world = s.world_to_color.inverse();
    const ScenePlane* second = FindPlane(s, "second_surface");
    int object_pixels = 0, background = 0, on_planes = 0;
    for (int y = 0; y < k.height; ++y) {
      for (int x = 0; x < k.width; ++x) {
        const float z = s.frame.depth.at<float>(y, x);
        const int label = s.instance_labels.at<int>(y, x);
        ASSERT_GT(z, 0.0f);
        const Eigen::Vector3d p = k.BackProject(Eigen::Vector2d(x, y), z);
        if (label >= 2) {
          ASSERT_LT(std::abs(ObjectDistance(s.objects[label - 2], p)), 1e-3)
              << "seed " << seed << " pixel " << x << "," << y << " shape "
              << static_cast<int>(s.objects[label - 2].shape);
          ++object_pixels;
        } else if (label == 1) {
          ASSERT_LT(std::abs(PlaneDistance(s.planes[0], p)), 1e-3);
          const Eigen::Vector3d w = to_world * p;
          ASSERT_LE(std::abs(w.x()), 0.5 * s.table_size_m.x() + 1e-3);
          ASSERT_LE(std::abs(w.y()), 0.5 * s.table_size_m.y() + 1e-3);
        } else {
          ++background;
          bool on = false;
          for (size_t i = 1; i < s.planes.size(); ++i)
            on = on || std::abs(PlaneDistance(s.planes[i], p)) < 1e-3;
          on_planes += on;
          if (on) continue;
          // Else the front or side of the shelf or second table: below its
          // top.
          ASSERT_NE(second, nullptr) << "pixel " << x << "," << y;
          const double height = (to_world * p).z();
          ASSERT_GE(height, -1e-3);
          ASSERT_LE(PlaneDistance(*second, p), 1e-3);
        }
      }
    }
    EXPECT_GT(object_pixels, 10000);
    std::printf(
        "seed %d: %d object pixels, %d of %d background pixels on "
        "the planes\n",
        static_cast<int>(seed), object_pixels, on_planes, background);
  }
}

// The noise levels: kNone leaves depth exact with no holes; kKinect gives the
// Kinect model's sigma on table pixels at 0.95-1.05 m; kStrong its own model's
// (2.75 times larger) and more holes on objects (measured for seeds 1-4:
// sigma 1.69 / 4.64 mm against the models' 1.69 / 4.65 mm; object pixels
// without depth 7.4 / 18.3 %).
TEST(GenerateClutterScene, NoiseLevelsChangeDepthStatisticsAsStated) {
  struct Stats {
    double sigma = 0.0, mean = 0.0, hole_fraction = 0.0;
  };
  auto measure = [](NoiseLevel level) {
    double sum = 0, sum2 = 0;
    long n = 0, object = 0, holes = 0;
    for (uint64_t seed : {1u, 2u, 3u, 4u}) {
      absl::StatusOr<SyntheticScene> s =
          GenerateClutterScene({.seed = seed, .noise_level = level});
      EXPECT_TRUE(s.ok()) << s.status();
      if (!s.ok()) continue;
      for (int y = 0; y < s->frame.depth.rows; ++y) {
        for (int x = 0; x < s->frame.depth.cols; ++x) {
          const double z = s->frame.depth.at<float>(y, x),
                       z0 = s->ideal_depth.at<float>(y, x);
          const int label = s->instance_labels.at<int>(y, x);
          if (label >= 2) {
            ++object;
            holes += z == 0.0;
          }
          if (z <= 0 || label != 1 || z0 < 0.95 || z0 > 1.05) continue;
          sum += z - z0;
          sum2 += (z - z0) * (z - z0);
          ++n;
        }
      }
    }
    Stats st;
    st.mean = n > 0 ? sum / n : 0.0;
    st.sigma =
        n > 0 ? std::sqrt(std::max(0.0, sum2 / n - st.mean * st.mean)) : 0.0;
    st.hole_fraction = static_cast<double>(holes) / std::max(1L, object);
    EXPECT_GT(n, 5000);
    return st;
  };
  const Stats none = measure(NoiseLevel::kNone);
  const Stats kinect = measure(NoiseLevel::kKinect);
  const Stats strong = measure(NoiseLevel::kStrong);
  const double kinect_model = DepthNoiseSigmaM(
      1.0, DepthNoiseModel::kKinect, NoiseOptionsForLevel(NoiseLevel::kKinect));
  const double strong_model = DepthNoiseSigmaM(
      1.0, DepthNoiseModel::kKinect, NoiseOptionsForLevel(NoiseLevel::kStrong));
  std::printf(
      "sigma none %.5f kinect %.5f (model %.5f) strong %.5f (model "
      "%.5f); object holes %.4f / %.4f / %.4f\n",
      none.sigma, kinect.sigma, kinect_model, strong.sigma, strong_model,
      none.hole_fraction, kinect.hole_fraction, strong.hole_fraction);
  EXPECT_EQ(none.sigma, 0.0);
  EXPECT_EQ(none.hole_fraction, 0.0);
  EXPECT_NEAR(kinect.sigma, kinect_model, 0.3 * kinect_model);
  EXPECT_NEAR(strong.sigma, strong_model, 0.3 * strong_model);
  EXPECT_NEAR(strong_model / kinect_model, 2.75, 0.05);
  EXPECT_LT(std::abs(kinect.mean), 0.3 * kinect_model);
  EXPECT_LT(std::abs(strong.mean), 0.3 * strong_model);
  EXPECT_GT(kinect.hole_fraction, 0.0);
  EXPECT_GT(strong.hole_fraction, 2.0 * kinect.hole_fraction);
}

// The clutter scenes work with every rig: valid frames of the rig's sizes,
// labels in the colour camera.
TEST(GenerateClutterScene, AllSensorRigsGiveValidFrames) {
  for (const SensorRig& rig :
       {RegisteredKinectRig(), ThirdResolutionRig(), TimeOfFlightRig()}) {
    ClutterOptions o{.seed = 5, .sensors = rig};
    if (rig.noise_model == DepthNoiseModel::kTimeOfFlight) {
      o.camera.min_distance_m = 1.8;  // the GC1350's narrow view
      o.camera.max_distance_m = 2.2;
    }
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateClutterScene(o));
    ASSERT_OK(Validate(s.frame));
    EXPECT_EQ(s.frame.color.cols, rig.color.width);
    EXPECT_EQ(s.frame.depth.cols, rig.range.width);
    EXPECT_EQ(s.instance_labels.cols, rig.color.width);
    EXPECT_GE(s.objects.size(), 8u);
  }
}

TEST(GenerateClutterScene, RejectsInvalidOptions) {
  EXPECT_THAT(
      GenerateClutterScene({.min_objects = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("min_objects")));
  EXPECT_THAT(
      GenerateClutterScene({.min_objects = 8, .max_objects = 31}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_objects")));
  EXPECT_THAT(GenerateClutterScene({.mean_objects = 30.0}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ClutterOptions.mean_objects")));
  EXPECT_THAT(
      GenerateClutterScene({.noise_level = static_cast<NoiseLevel>(7)}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("noise_level")));
  ClutterOptions o;
  o.camera.max_pitch_deg = 20;
  EXPECT_THAT(GenerateClutterScene(o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ClutterOptions.camera.max_pitch_deg")));
  o = {};
  o.sensors.color.fx = -1;
  EXPECT_THAT(GenerateClutterScene(o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("ClutterOptions.sensors.color")));
  o = {};
  o.leaning_probability = 0.5;
  EXPECT_THAT(GenerateClutterScene(o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("touching_probability")));
  o = {};
  o.same_color_probability = -0.1;
  EXPECT_THAT(GenerateClutterScene(o),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("same_color_probability")));
}

// Impossible constraints end in kFailedPrecondition, not a hang.
TEST(GenerateClutterScene, ImpossibleConstraintsFailCleanly) {
  ClutterOptions o;
  o.min_object_pixels = 100000;
  o.max_layout_attempts = 3;
  EXPECT_THAT(GenerateClutterScene(o),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("min_object_pixels")));
}

// The Kinect level is NoiseOptions{}; kNone turns noise off.
TEST(NoiseOptionsForLevel, KinectIsTheDefaultAndNoneIsOff) {
  EXPECT_FALSE(NoiseOptionsForLevel(NoiseLevel::kNone).enabled);
  const NoiseOptions kinect = NoiseOptionsForLevel(NoiseLevel::kKinect);
  const NoiseOptions defaults;
  EXPECT_TRUE(kinect.enabled);
  EXPECT_EQ(kinect.kinect_sigma_coeff_per_m, defaults.kinect_sigma_coeff_per_m);
  EXPECT_EQ(kinect.dropout_probability, defaults.dropout_probability);
  EXPECT_EQ(kinect.color_sigma, defaults.color_sigma);
}

}  // namespace
}  // namespace discern::synth
