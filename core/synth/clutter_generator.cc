#include "core/synth/clutter_generator.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/synth/internal/clutter_layout.h"
#include "core/synth/internal/scene_layout.h"

namespace discern::synth {
namespace {

absl::Status Bad(absl::string_view field, absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("ClutterOptions.", field, ": ", reason));
}

bool InRange(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

// Noise and clutter layouts draw from their own streams, so a clutter scene
// shares no random numbers with GenerateScene's scene of the same seed.
constexpr uint64_t kNoiseStream = 1001;

}  // namespace

NoiseOptions NoiseOptionsForLevel(NoiseLevel level) {
  NoiseOptions noise;
  switch (level) {
    case NoiseLevel::kNone:
      noise.enabled = false;
      break;
    case NoiseLevel::kKinect:
      break;
    case NoiseLevel::kStrong:
      noise.kinect_sigma_coeff_per_m = 3.0 * 1.425e-3;
      noise.disparity_step_px = 0.25;
      noise.tof_sigma_m = 0.012;
      noise.tof_sigma_relative = 0.012;
      noise.grazing_angle_deg = 65.0;
      noise.edge_hole_probability_far = 0.95;
      noise.edge_hole_probability_near = 0.5;
      noise.dropout_probability = 0.02;
      noise.color_sigma = 6.0;
      break;
  }
  return noise;
}

absl::Status Validate(const ClutterOptions& options) {
  if (options.min_objects < 1 || options.min_objects > 30)
    return Bad("min_objects", "must be in 1..30");
  if (options.max_objects < options.min_objects || options.max_objects > 30)
    return Bad("max_objects", "must be in min_objects..30");
  if (!InRange(options.mean_objects, options.min_objects, options.max_objects))
    return Bad("mean_objects", "must be in [min_objects, max_objects]");
  if (options.noise_level != NoiseLevel::kNone &&
      options.noise_level != NoiseLevel::kKinect &&
      options.noise_level != NoiseLevel::kStrong)
    return Bad("noise_level", "must be kNone, kKinect or kStrong");
  // The rig and camera checks are GenerateScene's, reported under this
  // struct's name.
  SceneOptions scene;
  scene.sensors = options.sensors;
  scene.camera = options.camera;
  const absl::Status shared = Validate(scene);
  if (!shared.ok()) {
    return absl::Status(
        shared.code(),
        absl::StrReplaceAll(shared.message(),
                            {{"SceneOptions.", "ClutterOptions."}}));
  }
  const struct {
    const char* name;
    double value;
  } probabilities[] = {
      {"second_surface_probability", options.second_surface_probability},
      {"side_wall_probability", options.side_wall_probability},
      {"touching_probability", options.touching_probability},
      {"stacking_probability", options.stacking_probability},
      {"leaning_probability", options.leaning_probability},
      {"same_color_probability", options.same_color_probability},
      {"min_visible_fraction", options.min_visible_fraction},
  };
  for (const auto& p : probabilities) {
    if (!InRange(p.value, 0, 1)) return Bad(p.name, "must be in [0, 1]");
  }
  if (options.touching_probability + options.stacking_probability +
          options.leaning_probability >
      1.0) {
    return Bad("touching_probability",
               "touching + stacking + leaning probabilities must be <= 1");
  }
  if (options.min_object_pixels < 0)
    return Bad("min_object_pixels", "must be >= 0");
  if (options.max_layout_attempts < 1 || options.max_layout_attempts > 100000)
    return Bad("max_layout_attempts", "must be in 1..100000");
  return absl::OkStatus();
}

absl::StatusOr<SyntheticScene> GenerateClutterScene(
    const ClutterOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  SceneOptions render;
  render.sensors = options.sensors;
  render.noise = NoiseOptionsForLevel(options.noise_level);
  // The check that decides is made on the final full-size render itself.
  SceneOptions constraints;
  constraints.min_object_pixels = options.min_object_pixels;
  constraints.min_visible_fraction = options.min_visible_fraction;
  synth_internal::ClutterSampler sampler(options);
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(synth_internal::ClutterLayout layout,
                             sampler.Next());
    SyntheticScene scene = synth_internal::RenderScene(
        layout.world, synth_internal::WorldToCamera(layout.world, layout.pose),
        render, synth_internal::MixSeed(options.seed, kNoiseStream));
    if (!synth_internal::MeetsConstraints(scene, constraints)) continue;
    synth_internal::FillClutterTruth(layout, &scene);
    scene.frame.frame_id = "clutter_000000";
    scene.frame.timestamp_ns = 0;
    return scene;
  }
}

}  // namespace discern::synth
