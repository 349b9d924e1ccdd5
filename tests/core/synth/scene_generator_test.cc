#include "core/synth/scene_generator.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

#include "core/geometry/range_projection.h"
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

// Signed distance from a point in the object's frame to its surface, metres.
double SurfaceDistance(const SceneObject& o, const Eigen::Vector3d& p) {
  const Eigen::Vector3d h = 0.5 * o.dimensions;
  switch (o.shape) {
    case ShapeKind::kBox: {
      const Eigen::Vector3d q = p.cwiseAbs() - h;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case ShapeKind::kCylinder: {
      const Eigen::Vector2d d(p.head<2>().norm() - h.x(),
                              std::abs(p.z()) - h.z());
      return std::min(d.maxCoeff(), 0.0) + d.cwiseMax(0.0).norm();
    }
    case ShapeKind::kSphere:
      return p.norm() - h.x();
    default:  // GenerateScene makes only the three shapes above
      break;
  }
  return 1e9;
}

double PlaneDistance(const ScenePlane& plane, const Eigen::Vector3d& p) {
  return plane.coefficients.head<3>().dot(p) + plane.coefficients.w();
}

// The labels of the surfaces a colour-frame point lies on (within tol_m),
// judged from the ground-truth geometry alone: objects, the finite table top,
// then the wall and floor planes (label 0). Several where surfaces meet (an
// object standing on the table); empty when it lies on none of them.
std::vector<int> SurfaceLabels(const SyntheticScene& s,
                               const Eigen::Vector3d& p, double tol_m) {
  std::vector<int> labels;
  for (const SceneObject& o : s.objects) {
    if (std::abs(SurfaceDistance(o, o.pose.inverse() * p)) < tol_m) {
      labels.push_back(o.id);
    }
  }
  const Eigen::Vector3d w = s.world_to_color.inverse() * p;
  if (std::abs(PlaneDistance(s.planes[0], p)) < tol_m &&
      std::abs(w.x()) <= 0.5 * s.table_size_m.x() + tol_m &&
      std::abs(w.y()) <= 0.5 * s.table_size_m.y() + tol_m) {
    labels.push_back(1);
  }
  for (size_t i = 1; i < s.planes.size(); ++i) {
    if (labels.empty() && std::abs(PlaneDistance(s.planes[i], p)) < tol_m) {
      labels.push_back(0);
    }
  }
  return labels;
}

bool Contains(const std::vector<int>& v, int x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// True when a surface other than those in `own` lies between the colour
// camera's centre and p: sphere tracing against the objects, and the crossing
// of the finite table top.
bool HiddenFromColorCamera(const SyntheticScene& s, const Eigen::Vector3d& p,
                           const std::vector<int>& own) {
  const double length = p.norm();
  const Eigen::Vector3d dir = p / length;
  if (!Contains(own, 1)) {
    const Eigen::Vector4d& c = s.planes[0].coefficients;
    const double t = -c.w() / c.head<3>().dot(dir);
    const Eigen::Vector3d w = s.world_to_color.inverse() * (t * dir);
    if (t > 0 && t < length - 1e-3 &&
        std::abs(w.x()) <= 0.5 * s.table_size_m.x() &&
        std::abs(w.y()) <= 0.5 * s.table_size_m.y()) {
      return true;
    }
  }
  for (double t = 0.0; t < length - 1e-3;) {
    double d = 1e9;
    for (const SceneObject& o : s.objects) {
      if (Contains(own, o.id)) continue;
      d = std::min(d, SurfaceDistance(o, o.pose.inverse() * (t * dir)));
    }
    if (d < 1e-6) return true;
    t += d;
  }
  return false;
}

SceneOptions NoiseFree(uint64_t seed) {
  SceneOptions o;
  o.seed = seed;
  o.noise.enabled = false;
  return o;
}

// The same seed gives byte-identical colour, depth and labels; another seed a
// different scene.
TEST(GenerateScene, SameSeedGivesIdenticalFramesAndOtherSeedsDiffer) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene a, GenerateScene({.seed = 7}));
  ASSERT_OK_AND_ASSIGN(SyntheticScene b, GenerateScene({.seed = 7}));
  ASSERT_OK_AND_ASSIGN(SyntheticScene c, GenerateScene({.seed = 8}));
  EXPECT_TRUE(SameMat(a.frame.color, b.frame.color));
  EXPECT_TRUE(SameMat(a.frame.depth, b.frame.depth));
  EXPECT_TRUE(SameMat(a.instance_labels, b.instance_labels));
  ASSERT_EQ(a.objects.size(), b.objects.size());
  EXPECT_FALSE(SameMat(a.frame.color, c.frame.color));
  EXPECT_FALSE(SameMat(a.instance_labels, c.instance_labels));
  EXPECT_FALSE(SameMat(a.frame.depth, c.frame.depth));
}

// Noise on and off share the layout: the labels are the same, the depth
// differs.
TEST(GenerateScene, NoiseDoesNotChangeTheLayout) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene noisy, GenerateScene({.seed = 3}));
  ASSERT_OK_AND_ASSIGN(SyntheticScene clean, GenerateScene(NoiseFree(3)));
  EXPECT_TRUE(SameMat(noisy.instance_labels, clean.instance_labels));
  EXPECT_TRUE(SameMat(noisy.ideal_depth, clean.frame.depth));
  EXPECT_FALSE(SameMat(noisy.frame.depth, clean.frame.depth));
}

// Over many seeds: 3..6 objects, each at least 1500 pixels and 40 % visible,
// all labels present, and the label image uses exactly 0, 1 and the object ids.
TEST(GenerateScene, EveryObjectIsFairlyVisible) {
  int occluded = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene({.seed = seed}));
    EXPECT_GE(s.objects.size(), 3u);
    EXPECT_LE(s.objects.size(), 6u);
    std::map<int, int> counts;
    for (int y = 0; y < s.instance_labels.rows; ++y) {
      for (int x = 0; x < s.instance_labels.cols; ++x)
        ++counts[s.instance_labels.at<int>(y, x)];
    }
    EXPECT_GT(counts[0], 0) << "seed " << seed;
    EXPECT_GT(counts[1], 20000) << "seed " << seed;
    EXPECT_EQ(counts.size(), s.objects.size() + 2) << "seed " << seed;
    for (const SceneObject& o : s.objects) {
      EXPECT_GE(o.visible_pixel_count, 1500)
          << "seed " << seed << " object " << o.id;
      EXPECT_GE(o.visible_fraction, 0.4)
          << "seed " << seed << " object " << o.id;
      EXPECT_EQ(counts[o.id], o.visible_pixel_count);
      EXPECT_GE(o.unoccluded_pixel_count, o.visible_pixel_count);
      EXPECT_DOUBLE_EQ(o.visible_fraction,
                       static_cast<double>(o.visible_pixel_count) /
                           o.unoccluded_pixel_count);
      if (o.visible_fraction < 0.999) ++occluded;
    }
  }
  // Occlusion happens: a good share of objects are partly hidden by others.
  EXPECT_GE(occluded, 10);
}

// Object placement: objects rest exactly on the table top or on a box below
// (inside its top face), never interpenetrate, and some pairs touch (footprint
// gap below 1.5 mm), over seeds 1-20.
TEST(GenerateScene, ObjectsRestOnSupportsAndSomeTouch) {
  int touching = 0, stacked = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    // More stacking than the default, so that the stacked case is exercised.
    SceneOptions options;
    options.seed = seed;
    options.touching_probability = 0.4;
    options.stacking_probability = 0.4;
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene(options));
    const Eigen::Isometry3d color_to_world = s.world_to_color.inverse();
    struct Footprint {
      Eigen::Vector2d c;
      double yaw;
      Eigen::Vector3d half;
      double bottom;
      bool round;
      int resting_on;
    };
    std::vector<Footprint> f;
    for (const SceneObject& o : s.objects) {
      const Eigen::Isometry3d w = color_to_world * o.pose;
      // Objects stay upright: their z axis is the world's.
      ASSERT_NEAR(w.linear().col(2).z(), 1.0, 1e-9);
      f.push_back({w.translation().head<2>(),
                   std::atan2(w.linear()(1, 0), w.linear()(0, 0)),
                   0.5 * o.dimensions,
                   w.translation().z() - 0.5 * o.dimensions.z(),
                   o.shape != ShapeKind::kBox, o.resting_on});
    }
    for (size_t i = 0; i < f.size(); ++i) {
      if (f[i].resting_on == 1) {
        EXPECT_NEAR(f[i].bottom, s.table_height_m, 1e-9);
        continue;
      }
      ++stacked;
      const Footprint& base = f[f[i].resting_on - 2];
      EXPECT_FALSE(base.round);
      EXPECT_NEAR(f[i].bottom, base.bottom + 2 * base.half.z(), 1e-9);
      const Eigen::Vector2d local =
          Eigen::Rotation2Dd(-base.yaw) * (f[i].c - base.c);
      EXPECT_LE(std::abs(local.x()), base.half.x());
      EXPECT_LE(std::abs(local.y()), base.half.y());
    }
    // Gaps between footprints of objects on the table (round-round and
    // box-round pairs, where the distance is exact): never negative, sometimes
    // (touching) below 1.5 mm.
    for (size_t i = 0; i < f.size(); ++i) {
      for (size_t j = 0; j < f.size(); ++j) {
        if (i == j || f[i].resting_on != 1 || f[j].resting_on != 1 ||
            !f[j].round)
          continue;
        if (f[i].round && j < i) continue;
        double gap;
        if (f[i].round) {
          gap = (f[i].c - f[j].c).norm() - f[i].half.x() - f[j].half.x();
        } else {
          const Eigen::Vector2d q =
              Eigen::Rotation2Dd(-f[i].yaw) * (f[j].c - f[i].c);
          const Eigen::Vector2d clamped(
              std::clamp(q.x(), -f[i].half.x(), f[i].half.x()),
              std::clamp(q.y(), -f[i].half.y(), f[i].half.y()));
          gap = (q - clamped).norm() - f[j].half.x();
        }
        EXPECT_GE(gap, -1e-9) << "seed " << seed;
        touching += gap < 1.5e-3;
      }
    }
  }
  EXPECT_GE(touching, 5);
  EXPECT_GE(stacked, 5);
}

// Noise-free: every object pixel back-projects onto that object's surface
// within 1 mm, every table pixel onto the table plane, every background pixel
// onto the wall or the floor.
TEST(GenerateScene, LabelsMatchGeometry) {
  for (uint64_t seed : {2u, 11u, 29u}) {
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene(NoiseFree(seed)));
    const CameraIntrinsics& k = s.frame.color_intrinsics;
    std::map<int, const SceneObject*> by_id;
    for (const SceneObject& o : s.objects) by_id[o.id] = &o;
    int checked = 0;
    for (int y = 0; y < k.height; ++y) {
      for (int x = 0; x < k.width; ++x) {
        const float z = s.frame.depth.at<float>(y, x);
        const int label = s.instance_labels.at<int>(y, x);
        ASSERT_GT(z, 0.0f);
        const Eigen::Vector3d p = k.BackProject(Eigen::Vector2d(x, y), z);
        if (label >= 2) {
          const SceneObject& o = *by_id.at(label);
          ASSERT_LT(std::abs(SurfaceDistance(o, o.pose.inverse() * p)), 1e-3)
              << "pixel " << x << "," << y;
        } else if (label == 1) {
          ASSERT_LT(std::abs(PlaneDistance(s.planes[0], p)), 1e-3);
          ASSERT_EQ(s.planes[0].name, "table");
        } else {
          ASSERT_LT(std::min(std::abs(PlaneDistance(s.planes[1], p)),
                             std::abs(PlaneDistance(s.planes[2], p))),
                    1e-3);
        }
        ++checked;
      }
    }
    EXPECT_EQ(checked, 640 * 480);
  }
}

// The planes face the camera (d > 0), have unit normals, and the table normal
// points up in the image.
TEST(GenerateScene, PlanesAreOrientedTowardsTheCamera) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene({.seed = 5}));
  ASSERT_EQ(s.planes.size(), 3u);
  EXPECT_EQ(s.planes[0].name, "table");
  EXPECT_EQ(s.planes[0].label, 1);
  EXPECT_EQ(s.planes[1].name, "wall");
  EXPECT_EQ(s.planes[2].name, "floor");
  for (const ScenePlane& p : s.planes) {
    EXPECT_NEAR(p.coefficients.head<3>().norm(), 1.0, 1e-9);
    EXPECT_GT(p.coefficients.w(), 0.0);
  }
  // Camera y points down, so an upward table normal has negative y; 30-50
  // degrees down means the normal's angle to the optical axis is 40-60 degrees
  // from -z.
  EXPECT_LT(s.planes[0].coefficients.y(), -0.5);
  EXPECT_LT(s.planes[0].coefficients.z(), 0.0);
}

// Object boxes and pixel counts are those of the label image.
TEST(GenerateScene, ObjectBoxesMatchTheLabelImage) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene({.seed = 13}));
  for (const SceneObject& o : s.objects) {
    PixelBox b{10000, 10000, -1, -1};
    int n = 0;
    for (int y = 0; y < s.instance_labels.rows; ++y) {
      for (int x = 0; x < s.instance_labels.cols; ++x) {
        if (s.instance_labels.at<int>(y, x) != o.id) continue;
        ++n;
        b = {std::min(b.x_min, x), std::min(b.y_min, y), std::max(b.x_max, x),
             std::max(b.y_max, y)};
      }
    }
    EXPECT_EQ(n, o.visible_pixel_count);
    EXPECT_EQ(o.box.x_min, b.x_min);
    EXPECT_EQ(o.box.y_min, b.y_min);
    EXPECT_EQ(o.box.x_max, b.x_max);
    EXPECT_EQ(o.box.y_max, b.y_max);
    // Whole object inside the image: its box does not touch the border.
    EXPECT_GT(o.box.x_min, 0);
    EXPECT_GT(o.box.y_min, 0);
    EXPECT_LT(o.box.x_max, 639);
    EXPECT_LT(o.box.y_max, 479);
  }
}

// All three rigs give valid frames of the right sizes, and (noise-free) every
// range point, moved into the colour camera, lands on a pixel labelled with the
// surface it lies on, or is hidden from the colour camera by another surface
// (ToF parallax), or sits on an outline (a neighbouring pixel has its label).
TEST(GenerateScene, AllSensorSetupsProjectRangeOntoTheRightLabels) {
  struct Case {
    const char* name;
    SensorRig rig;
    int color_w, range_w;
  };
  for (const Case& c : {Case{"kinect", RegisteredKinectRig(), 640, 640},
                        Case{"third", ThirdResolutionRig(), 640, 213},
                        Case{"tof", TimeOfFlightRig(), 1360, 176}}) {
    SCOPED_TRACE(c.name);
    SceneOptions options = NoiseFree(21);
    options.sensors = c.rig;
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene(options));
    ASSERT_OK(Validate(s.frame));
    EXPECT_EQ(s.frame.color.cols, c.color_w);
    EXPECT_EQ(s.frame.depth.cols, c.range_w);
    EXPECT_EQ(s.instance_labels.cols, c.color_w);
    ASSERT_OK_AND_ASSIGN(PointCloud cloud,
                         geometry::RangeInColorFrame(s.frame));
    const std::vector<Eigen::Vector2f> uv =
        geometry::ProjectPoints(cloud, s.frame.color_intrinsics);
    int inside = 0, agree = 0, outline = 0, occluded = 0, on_objects = 0;
    for (size_t i = 0; i < cloud.size(); ++i) {
      if (!IsValidPoint(cloud.points[i]) ||
          !s.frame.color_intrinsics.Contains(uv[i].cast<double>()))
        continue;
      const Eigen::Vector3d p = cloud.points[i].cast<double>();
      const std::vector<int> truth = SurfaceLabels(s, p, 1e-3);
      ASSERT_FALSE(truth.empty()) << "range point off every surface";
      const int px = static_cast<int>(std::lround(uv[i].x()));
      const int py = static_cast<int>(std::lround(uv[i].y()));
      ++inside;
      on_objects += truth[0] >= 2;
      if (Contains(truth, s.instance_labels.at<int>(py, px))) {
        ++agree;
        continue;
      }
      // Hidden from the colour camera by another surface (parallax).
      if (HiddenFromColorCamera(s, p, truth)) {
        ++occluded;
        continue;
      }
      // Otherwise it must be an outline pixel: next to its label.
      bool near = false;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = std::clamp(px + dx, 0, s.instance_labels.cols - 1);
          const int y = std::clamp(py + dy, 0, s.instance_labels.rows - 1);
          near = near || Contains(truth, s.instance_labels.at<int>(y, x));
        }
      }
      EXPECT_TRUE(near) << "range point of label " << truth[0] << " at pixel "
                        << px << "," << py << " labelled "
                        << s.instance_labels.at<int>(py, px);
      outline += near;
    }
    EXPECT_GT(inside, 1000);
    EXPECT_GT(on_objects, 100);
    // Seed 21 gives: Kinect 307200 of 307200 agree; third resolution 34029 of
    // 34080 agree, 51 outline; ToF 7286 of 7540 agree, 246 hidden by
    // parallax, 8 outline.
    if (std::string(c.name) == "kinect") EXPECT_EQ(agree, inside);
    EXPECT_GT(static_cast<double>(agree) / inside, 0.95);
    EXPECT_LT(static_cast<double>(outline) / inside, 0.01);
    // Only the ToF camera sits beside the colour camera.
    if (std::string(c.name) != "tof") EXPECT_EQ(occluded, 0);
  }
}

// The Kinect noise: on table pixels at about 1 m the depth error's standard
// deviation is within 30 % of the model's sigma (z^2 term and disparity
// quantisation), the error is unbiased, and depths sit on disparity steps.
TEST(GenerateScene, KinectDepthNoiseFollowsTheModel) {
  double sum = 0, sum2 = 0;
  int n = 0, off_step = 0;
  const NoiseOptions noise;
  for (uint64_t seed : {1u, 2u, 3u, 4u}) {
    ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene({.seed = seed}));
    for (int y = 0; y < s.frame.depth.rows; ++y) {
      for (int x = 0; x < s.frame.depth.cols; ++x) {
        const double z = s.frame.depth.at<float>(y, x),
                     z0 = s.ideal_depth.at<float>(y, x);
        if (z <= 0 || s.instance_labels.at<int>(y, x) != 1 || z0 < 0.95 ||
            z0 > 1.05)
          continue;
        sum += z - z0;
        sum2 += (z - z0) * (z - z0);
        ++n;
        const double steps = noise.disparity_focal_px * noise.baseline_m / z /
                             noise.disparity_step_px;
        off_step += std::abs(steps - std::round(steps)) > 1e-3;
      }
    }
  }
  ASSERT_GT(n, 5000);
  const double mean = sum / n;
  const double std = std::sqrt(sum2 / n - mean * mean);
  const double model = DepthNoiseSigmaM(1.0, DepthNoiseModel::kKinect, noise);
  EXPECT_NEAR(model, 1.70e-3, 0.02e-3);
  EXPECT_NEAR(std, model, 0.3 * model);
  EXPECT_LT(std::abs(mean), 0.3 * model);
  EXPECT_EQ(off_step, 0);
}

// Holes: most pixels on the far side of a depth edge read 0, pixels away from
// edges almost never do.
TEST(GenerateScene, HolesAppearAtDepthEdges) {
  ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene({.seed = 9}));
  const cv::Mat& z0 = s.ideal_depth;
  int edge = 0, edge_holes = 0, flat = 0, flat_holes = 0;
  for (int y = 2; y < z0.rows - 2; ++y) {
    for (int x = 2; x < z0.cols - 2; ++x) {
      const float z = z0.at<float>(y, x);
      bool far_side = false, near_edge = false;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          const float zn = z0.at<float>(y + dy, x + dx);
          const bool jump = std::abs(zn - z) > 0.02f + 0.02f * z;
          near_edge = near_edge || jump;
          if (std::max(std::abs(dx), std::abs(dy)) == 1 &&
              zn < z - (0.02f + 0.02f * z))
            far_side = true;
        }
      }
      const bool hole = s.frame.depth.at<float>(y, x) == 0.0f;
      if (far_side) {
        ++edge;
        edge_holes += hole;
      } else if (!near_edge && s.instance_labels.at<int>(y, x) == 1) {
        ++flat;
        flat_holes += hole;
      }
    }
  }
  ASSERT_GT(edge, 300);
  EXPECT_GT(static_cast<double>(edge_holes) / edge, 0.6);
  EXPECT_LT(static_cast<double>(flat_holes) / flat, 0.01);
  EXPECT_GT(flat_holes, 0);  // the random dropouts
}

// Grazing angles: seen from a low camera (15 degrees down), far table pixels
// whose ray is more than 75 degrees from the table normal are all holes, while
// nearer table pixels (below 70 degrees) keep their depth.
TEST(GenerateScene, HolesAppearAtGrazingAngles) {
  SceneOptions o;
  o.seed = 4;
  o.camera.min_pitch_deg = o.camera.max_pitch_deg = 15.0;
  o.camera.min_distance_m = o.camera.max_distance_m = 1.3;
  ASSERT_OK_AND_ASSIGN(SyntheticScene s, GenerateScene(o));
  const CameraIntrinsics& k = s.frame.color_intrinsics;
  const Eigen::Vector3d n = s.planes[0].coefficients.head<3>();
  int grazing = 0, grazing_holes = 0, steep = 0, steep_holes = 0;
  for (int y = 1; y < k.height - 1; ++y) {
    for (int x = 1; x < k.width - 1; ++x) {
      bool all_table = true;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx)
          all_table =
              all_table && s.instance_labels.at<int>(y + dy, x + dx) == 1;
      }
      if (!all_table) continue;
      const Eigen::Vector3d ray =
          k.BackProject(Eigen::Vector2d(x, y), 1.0).normalized();
      const double angle_deg = std::acos(std::abs(n.dot(ray))) * 180.0 / M_PI;
      const bool hole = s.frame.depth.at<float>(y, x) == 0.0f;
      if (angle_deg > 75.5) {
        ++grazing;
        grazing_holes += hole;
      } else if (angle_deg < 70.0) {
        ++steep;
        steep_holes += hole;
      }
    }
  }
  ASSERT_GT(grazing, 1000);
  ASSERT_GT(steep, 1000);
  EXPECT_EQ(grazing_holes, grazing);
  EXPECT_LT(static_cast<double>(steep_holes) / steep, 0.01);
}

TEST(GenerateScene, RejectsInvalidOptions) {
  EXPECT_THAT(
      GenerateScene({.min_objects = 0}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("min_objects")));
  EXPECT_THAT(
      GenerateScene({.min_objects = 4, .max_objects = 3}),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_objects")));
  SceneOptions o;
  o.noise.grazing_angle_deg = 0;
  EXPECT_THAT(GenerateScene(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                         HasSubstr("grazing_angle_deg")));
  o = {};
  o.camera.max_pitch_deg = 20;
  EXPECT_THAT(GenerateScene(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                         HasSubstr("camera.max_pitch_deg")));
  o = {};
  o.sensors.color.fx = -1;
  EXPECT_THAT(GenerateScene(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                         HasSubstr("sensors.color")));
  o = {};
  o.sensors.range_to_color.matrix()(0, 0) = 2.0;
  EXPECT_THAT(GenerateScene(o), StatusIs(absl::StatusCode::kInvalidArgument,
                                         HasSubstr("range_to_color")));
}

// Impossible constraints end in kFailedPrecondition, not a hang.
TEST(GenerateScene, ImpossibleConstraintsFailCleanly) {
  SceneOptions o;
  o.min_object_pixels = 200000;
  o.max_layout_attempts = 5;
  EXPECT_THAT(GenerateScene(o), StatusIs(absl::StatusCode::kFailedPrecondition,
                                         HasSubstr("min_object_pixels")));
}

TEST(ColorizeLabels, GivesFixedDistinctColours) {
  cv::Mat labels(2, 3, CV_32SC1);
  labels.at<int>(0, 0) = 0;
  labels.at<int>(0, 1) = 1;
  labels.at<int>(0, 2) = 2;
  labels.at<int>(1, 0) = 3;
  labels.at<int>(1, 1) = 2;
  labels.at<int>(1, 2) = -1;
  const cv::Mat c = ColorizeLabels(labels);
  ASSERT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(c.at<cv::Vec3b>(0, 1), cv::Vec3b(128, 128, 128));
  EXPECT_EQ(c.at<cv::Vec3b>(0, 2), c.at<cv::Vec3b>(1, 1));
  EXPECT_NE(c.at<cv::Vec3b>(0, 2), c.at<cv::Vec3b>(1, 0));
  EXPECT_EQ(c.at<cv::Vec3b>(1, 2), cv::Vec3b(110, 0, 0));
}

}  // namespace
}  // namespace discern::synth
