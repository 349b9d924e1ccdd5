#include "core/synth/scene_generator.h"

#include <cmath>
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
  }
  return 1e9;
}

double PlaneDistance(const ScenePlane& plane, const Eigen::Vector3d& p) {
  return plane.coefficients.head<3>().dot(p) + plane.coefficients.w();
}

// The label of the surface a colour-frame point lies on (within tol_m), judged
// from the ground-truth geometry alone; -1 when it lies on none of them.
int SurfaceLabel(const SyntheticScene& scene, const Eigen::Vector3d& p,
                 double tol_m) {
  for (const SceneObject& o : scene.objects) {
    if (std::abs(SurfaceDistance(o, o.pose.inverse() * p)) < tol_m) return o.id;
  }
  for (const ScenePlane& plane : scene.planes) {
    if (std::abs(PlaneDistance(plane, p)) < tol_m) return plane.label;
  }
  return -1;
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
  int touching_or_occluded = 0;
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
      if (o.visible_fraction < 0.999) ++touching_or_occluded;
    }
  }
  // Occlusion happens: a good share of objects are partly hidden by others.
  EXPECT_GE(touching_or_occluded, 10);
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

// All three rigs give valid frames of the right sizes, and (noise-free) the
// range points, moved into the colour camera, land on pixels labelled with the
// surface they lie on.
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
    int inside = 0, agree = 0, on_objects = 0;
    for (size_t i = 0; i < cloud.size(); ++i) {
      if (!IsValidPoint(cloud.points[i]) ||
          !s.frame.color_intrinsics.Contains(uv[i].cast<double>()))
        continue;
      const Eigen::Vector3d p = cloud.points[i].cast<double>();
      const int truth = SurfaceLabel(s, p, 1e-3);
      ASSERT_GE(truth, 0) << "range point off every surface";
      const int label =
          s.instance_labels.at<int>(static_cast<int>(std::lround(uv[i].y())),
                                    static_cast<int>(std::lround(uv[i].x())));
      ++inside;
      agree += label == truth;
      on_objects += truth >= 2;
    }
    EXPECT_GT(inside, 1000);
    EXPECT_GT(on_objects, 100);
    // Disagreement only at object outlines (rounding to the nearest pixel, and
    // parallax in the ToF rig).
    EXPECT_GT(static_cast<double>(agree) / inside, 0.97);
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
