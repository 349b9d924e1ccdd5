// File: core/synth/scene_generator.h
//
// Seeded synthetic RGB-D tabletop scenes with exact ground truth: a finite
// table top before a wall and above a floor, with boxes, cylinders and spheres
// on it (some touching, some stacked, some occluding others), rendered by ray
// casting analytic primitives per pixel (exact depth and instance per pixel,
// Lambertian shading), and a Kinect-like (or time-of-flight) depth noise model.
// The same options give byte-identical frames.
//
//   DISCERN_ASSIGN_OR_RETURN(synth::SyntheticScene scene,
//   synth::GenerateScene({.seed = 7}));
//   // scene.frame is a valid RgbdFrame; scene.instance_labels: 0 background, 1
//   table, 2.. objects.

#ifndef DISCERN_CORE_SYNTH_SCENE_GENERATOR_H_
#define DISCERN_CORE_SYNTH_SCENE_GENERATOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/label_image.h"
#include "core/common/point_cloud.h"
#include "core/common/rgbd_frame.h"
#include "opencv2/core.hpp"

namespace discern::synth {

enum class DepthNoiseModel {
  kKinect,        // sigma = kinect_sigma_coeff * z^2, disparity quantisation
                  // (structured light)
  kTimeOfFlight,  // sigma = tof_sigma_m + tof_sigma_relative * z, no
                  // quantisation
};

// The sensors: colour camera, range camera (always a depth image) and range ->
// colour transform.
struct SensorRig {
  CameraIntrinsics color = KinectIntrinsics();
  CameraIntrinsics range = KinectIntrinsics();
  Eigen::Isometry3d range_to_color = Eigen::Isometry3d::Identity();
  DepthNoiseModel noise_model = DepthNoiseModel::kKinect;
};

// Registered Kinect: colour and depth 640x480 with KinectIntrinsics(), identity
// transform.
SensorRig RegisteredKinectRig();
// Kinect colour 640x480 with depth at a third of the resolution (213x160,
// KinectIntrinsics().Scaled(1/3)).
SensorRig ThirdResolutionRig();
// The second paper's set-up: SR3000 176x144 time-of-flight range beside a
// GC1350 1360x1024 colour camera. range_to_color: the ToF camera sits 6 cm left
// of and 1 cm above the colour camera, turned 1 degree about y towards it: t =
// (-0.06, -0.01, 0) m, R = AngleAxis(+1 deg, y).
SensorRig TimeOfFlightRig();

struct NoiseOptions {
  // False: exact depth everywhere (no holes) and exact colour.
  bool enabled = true;
  // Kinect model (Khoshelham & Elberink 2012): depth sigma =
  // kinect_sigma_coeff_per_m * z^2. >= 0.
  double kinect_sigma_coeff_per_m = 1.425e-3;
  // Disparity quantisation: disparity = focal * baseline / z in pixels, rounded
  // to this step. >= 0 (0 = off).
  double disparity_step_px = 0.125;
  double baseline_m = 0.075;  // > 0
  // The Kinect's native focal length, independent of the rig. > 0.
  double disparity_focal_px = 525.0;
  // Time-of-flight model: sigma = tof_sigma_m + tof_sigma_relative * z. >= 0.
  double tof_sigma_m = 0.004;
  double tof_sigma_relative = 0.004;
  // Holes: a pixel whose ray meets the surface at more than this angle from the
  // normal is 0. (0, 90].
  double grazing_angle_deg = 75.0;
  // Depth edges: a neighbour (8-connected) nearer or farther by more than
  // edge_jump_m + edge_jump_relative * z makes an edge; pixels on its far side
  // become holes with edge_hole_probability_far, on its near side with
  // edge_hole_probability_near. Probabilities in [0, 1].
  double edge_jump_m = 0.02;
  double edge_jump_relative = 0.02;
  double edge_hole_probability_far = 0.8;
  double edge_hole_probability_near = 0.25;
  double dropout_probability = 0.002;  // isolated random holes, [0, 1]
  // Readings outside [min_range_m, max_range_m] are 0. >= 0.
  double min_range_m = 0.4;
  double max_range_m = 6.0;  // > min_range_m
  // Gaussian colour noise per channel, grey levels. >= 0.
  double color_sigma = 2.5;
};

struct CameraPoseOptions {
  // Distance from the camera centre to the table-top centre, metres. 0 < min <=
  // max.
  double min_distance_m = 0.8;
  double max_distance_m = 1.3;
  // Viewing direction below the horizontal, degrees. 0 < min <= max < 90.
  double min_pitch_deg = 30.0;
  double max_pitch_deg = 50.0;
  // Azimuth around the table's vertical axis (0 = facing the wall squarely),
  // degrees in [-max, max]. [0, 90].
  double max_azimuth_deg = 25.0;
  double max_roll_deg = 3.0;  // camera roll, degrees in [-max, max]. [0, 45]
  // The look-at point is the table centre moved by up to this much in x and y.
  // >= 0.
  double max_target_offset_m = 0.05;
};

struct SceneOptions {
  uint64_t seed = 1;
  int min_objects = 3;  // 1 <= min_objects <= max_objects <= 10
  int max_objects = 6;
  SensorRig sensors = RegisteredKinectRig();
  NoiseOptions noise = {};
  bool textures = true;  // false: every surface has one flat colour
  CameraPoseOptions camera = {};
  // Fairness constraints every object meets in the colour image: at least
  // min_visible_fraction of its unoccluded pixels visible, and at least
  // min_object_pixels visible pixels at 640x480 (scaled by the colour image's
  // area for other sizes); the whole object inside the image. Fraction in [0,
  // 1]; pixels >= 0.
  double min_visible_fraction = 0.4;
  int min_object_pixels = 1500;
  // Chance an object is placed touching an earlier one. [0, 1]
  double touching_probability = 0.35;
  // Chance a box is stacked on an earlier box (touching + stacking <= 1).
  double stacking_probability = 0.15;
  // Layouts tried before giving up (kFailedPrecondition). >= 1.
  int max_layout_attempts = 400;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const SceneOptions& options);

// GenerateScene uses the first three; the clutter scenes
// (clutter_generator.h) all of them.
enum class ShapeKind {
  kBox,
  kCylinder,
  kSphere,
  // An open hemispherical shell, rim up: outer radius r, wall
  // wall_thickness_m; dimensions 2r, 2r, r, origin at the box centre (the
  // rim's plane is z = +r/2).
  kBowl,
  // A cylindrical shell open at the top with a bottom (cup, pot, bin): radius
  // r, height h, wall and bottom wall_thickness_m; dimensions 2r, 2r, h.
  kOpenCylinder,
  kEllipsoid,  // semi-axes half the dimensions along x, y, z
  kCompound,   // the union of `parts` (2 or 3 primitives that overlap)
};
enum class TextureKind { kPlain, kStripes, kChecker, kNoise };

// One primitive of a kCompound object.
struct ObjectPart {
  ShapeKind shape = ShapeKind::kBox;                       // never kCompound
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // -> colour camera
  Eigen::Vector3d dimensions = Eigen::Vector3d::Zero();    // as SceneObject's
  double wall_thickness_m = 0.0;  // kBowl, kOpenCylinder
};

struct SceneObject {
  int id = 0;  // its label in instance_labels, 2..N+1
  ShapeKind shape = ShapeKind::kBox;
  TextureKind texture = TextureKind::kPlain;
  Rgb8 color;  // base albedo (textures mix it with a second colour)
  // Object -> colour camera: the object's centre (box centre, cylinder axis
  // midpoint, sphere centre) and axes (z up, x/y the box sides), in the colour
  // camera's frame. Clutter scenes tilt some objects, so z need not be up.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  // Full side lengths along the object's x, y, z, metres (cylinder: 2r, 2r, h;
  // sphere: 2r, 2r, 2r).
  Eigen::Vector3d dimensions = Eigen::Vector3d::Zero();
  // 1 = the table, else the id of the object it is stacked on (GenerateScene:
  // always a box); 0 = a background surface (the clutter scenes' second
  // surface).
  int resting_on = 1;
  // The id of the object it leans against (tilted, bottom on its support); 0 =
  // none. Only the clutter scenes lean objects.
  int leaning_on = 0;
  double wall_thickness_m = 0.0;  // kBowl, kOpenCylinder
  // kCompound: its primitives (pose, dimensions) whose union is the object;
  // then pose and dimensions are those of the parts' bounding box in the
  // object's frame. Empty for the other shapes.
  std::vector<ObjectPart> parts;
  PixelBox box;  // of its visible pixels in instance_labels
  int visible_pixel_count = 0;
  // Pixels whose colour-camera ray meets the object at all (occluded or not).
  int unoccluded_pixel_count = 0;
  // Visible / unoccluded pixels in the colour image.
  double visible_fraction = 0.0;
};

struct ScenePlane {
  std::string name;  // "table", "wall", "floor", "side_wall", "second_surface"
  // n . x + d = 0 in the colour camera's frame, |n| = 1, n towards the camera
  // (d > 0).
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();
  int label = 0;  // its label in instance_labels: 1 for the table, 0 otherwise
};

struct SyntheticScene {
  // RGB8 colour, depth image (kDepthImage) per the rig, noise applied when
  // enabled.
  RgbdFrame frame;
  // CV_32SC1 of the colour image's size, from the geometry seen by the colour
  // camera: 0 = wall, floor or nothing; 1 = table; 2..N+1 = objects (the mOSD
  // convention).
  cv::Mat instance_labels;
  // CV_32FC1 of the range image's size: exact depth before noise (0 = no
  // surface).
  cv::Mat ideal_depth;
  std::vector<SceneObject> objects;
  // table, wall, floor; clutter scenes add "side_wall" and "second_surface"
  // (the top of the shelf or second table) when they have them, label 0.
  std::vector<ScenePlane> planes;
  // World (z up, table top centre at (0, 0, h)) -> colour camera.
  Eigen::Isometry3d world_to_color;
  Eigen::Vector2d table_size_m{0.0,
                               0.0};  // table top extent along world x and y
  double table_height_m = 0.0;        // above the floor
};

// A scene per the options. kInvalidArgument for invalid options;
// kFailedPrecondition when no layout meeting the fairness constraints is found
// within max_layout_attempts (e.g. objects too small for the camera).
absl::StatusOr<SyntheticScene> GenerateScene(const SceneOptions& options = {});

// The depth noise standard deviation the model gives at depth z (Kinect:
// sqrt((c z^2)^2 + q^2 / 12) with q the depth step of one disparity quantum;
// time-of-flight: tof_sigma_m + tof_sigma_relative z), metres.
double DepthNoiseSigmaM(double z_m, DepthNoiseModel model,
                        const NoiseOptions& noise);

// A CV_8UC3 RGB image showing each label of a CV_32SC1 image in a fixed
// distinct colour (0 black, 1 grey, negative dark red); any other input type
// gives an all-black image of its size.
cv::Mat ColorizeLabels(const cv::Mat& labels);

}  // namespace discern::synth

#endif  // DISCERN_CORE_SYNTH_SCENE_GENERATOR_H_
