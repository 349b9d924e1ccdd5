// File: core/synth/clutter_generator.h
//
// Seeded synthetic cluttered tabletops for measuring unseen-object instance
// segmentation away from the uncluttered scenes the project tunes on: 8-20
// objects (12 on average) of boxes, cylinders, spheres, bowls, cups,
// ellipsoids and compound shapes, touching, stacked, leaning on and occluding
// each other, some of the same colour side by side, on a table before a
// wall, with a shelf or a second table at another height (objects on it too),
// a side wall, the floor, and objects cut by the image border. Rendered and
// noised by the same ray caster and sensor models as GenerateScene, with the
// same ground-truth convention (0 background, 1 the support table, 2..
// objects). The same options give byte-identical frames.
//
//   DISCERN_ASSIGN_OR_RETURN(synth::SyntheticScene scene,
//                            synth::GenerateClutterScene({.seed = 7}));
//   // scene.instance_labels: 0 background, 1 table, 2..N+1 objects.

#ifndef DISCERN_CORE_SYNTH_CLUTTER_GENERATOR_H_
#define DISCERN_CORE_SYNTH_CLUTTER_GENERATOR_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/synth/scene_generator.h"

namespace discern::synth {

enum class NoiseLevel {
  kNone,    // exact depth and colour, no holes
  kKinect,  // NoiseOptions{} (the Kinect model GenerateScene uses)
  kStrong,  // three times the Kinect sigma, coarser disparity, more holes
};

// The noise options of a level (see docs/synthetic-scenes.md for the
// numbers): kNone disables noise, kKinect is NoiseOptions{}, kStrong has
// kinect_sigma_coeff_per_m 4.275e-3, disparity_step_px 0.25,
// grazing_angle_deg 65, edge holes 0.95 / 0.5, dropouts 0.02 and colour sigma
// 6 (depth sigma 4.65 mm at 1 m against the Kinect's 1.69 mm).
NoiseOptions NoiseOptionsForLevel(NoiseLevel level);

struct ClutterOptions {
  uint64_t seed = 1;
  // Objects per scene, min..max, with mean near mean_objects:
  // 1 <= min_objects <= max_objects <= 30, mean in [min, max].
  int min_objects = 8;
  int max_objects = 20;
  double mean_objects = 12.0;
  NoiseLevel noise_level = NoiseLevel::kKinect;
  SensorRig sensors = RegisteredKinectRig();
  bool textures = true;  // false: every surface has one flat colour
  CameraPoseOptions camera = {.min_distance_m = 0.9,
                              .max_distance_m = 1.3,
                              .min_pitch_deg = 30.0,
                              .max_pitch_deg = 48.0,
                              .max_azimuth_deg = 30.0,
                              .max_roll_deg = 3.0,
                              .max_target_offset_m = 0.06};
  // Chance that a drawn layout has a second surface (a shelf behind the table
  // or a second table beside it, at another height, with 1-4 of the objects
  // on it), and a side wall. Layouts whose second surface is out of view
  // cannot place its objects and are drawn again, so fewer scenes keep one
  // (31 of seeds 1-50 at 0.8). [0, 1]
  double second_surface_probability = 0.8;
  double side_wall_probability = 0.5;
  // How each object on the table is placed: touching an earlier one, stacked
  // on an upright box or cylinder, leaning (tilted 12-30 degrees) against a
  // taller object; otherwise anywhere on the table in view. Each in [0, 1],
  // their sum <= 1.
  double touching_probability = 0.4;
  double stacking_probability = 0.2;
  double leaning_probability = 0.1;
  // Chance that a touching, stacked or leaning object takes the colour and
  // texture of the object it touches. [0, 1]
  double same_color_probability = 0.25;
  // Fairness constraints every object meets in the colour image: at least
  // min_object_pixels visible pixels at 640x480 (scaled by the image area) and
  // min_visible_fraction of the pixels whose ray meets it inside the image
  // (objects may be cut by the border). Fraction in [0, 1]; pixels >= 0.
  double min_visible_fraction = 0.25;
  int min_object_pixels = 400;
  // Layouts tried before giving up (kFailedPrecondition). 1..100000.
  int max_layout_attempts = 200;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const ClutterOptions& options);

// A cluttered scene per the options. SceneObject::shape may be any ShapeKind;
// resting_on is 1 (the table), 0 (the second surface) or the id of the object
// below; leaning_on the id of the object leant against. planes: table, wall,
// floor, then side_wall and second_surface when present (label 0: only the
// support table is labelled). frame_id "clutter_000000", timestamp 0.
// kInvalidArgument for invalid options; kFailedPrecondition when no layout
// meets the fairness constraints within max_layout_attempts.
absl::StatusOr<SyntheticScene> GenerateClutterScene(
    const ClutterOptions& options = {});

}  // namespace discern::synth

#endif  // DISCERN_CORE_SYNTH_CLUTTER_GENERATOR_H_
