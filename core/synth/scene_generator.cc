#include "core/synth/scene_generator.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/common/status_macros.h"
#include "core/synth/internal/scene_layout.h"

namespace discern::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

absl::Status Bad(absl::string_view field, absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("SceneOptions.", field, ": ", reason));
}

bool InRange(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

absl::Status Prefixed(const absl::Status& s, absl::string_view prefix) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(prefix, s.message()));
}

absl::Status ValidateNoise(const NoiseOptions& n) {
  if (!InRange(n.kinect_sigma_coeff_per_m, 0, 1))
    return Bad("noise.kinect_sigma_coeff_per_m", "must be in [0, 1]");
  if (!InRange(n.disparity_step_px, 0, 10))
    return Bad("noise.disparity_step_px", "must be in [0, 10]");
  if (!InRange(n.baseline_m, 1e-4, 10) || n.baseline_m <= 0)
    return Bad("noise.baseline_m", "must be > 0");
  if (!InRange(n.disparity_focal_px, 1e-3, 1e6))
    return Bad("noise.disparity_focal_px", "must be > 0");
  if (!InRange(n.tof_sigma_m, 0, 1))
    return Bad("noise.tof_sigma_m", "must be in [0, 1]");
  if (!InRange(n.tof_sigma_relative, 0, 1))
    return Bad("noise.tof_sigma_relative", "must be in [0, 1]");
  if (!InRange(n.grazing_angle_deg, 0, 90) || n.grazing_angle_deg <= 0) {
    return Bad("noise.grazing_angle_deg", "must be in (0, 90]");
  }
  if (!InRange(n.edge_jump_m, 0, 10))
    return Bad("noise.edge_jump_m", "must be in [0, 10]");
  if (!InRange(n.edge_jump_relative, 0, 10))
    return Bad("noise.edge_jump_relative", "must be in [0, 10]");
  if (!InRange(n.edge_hole_probability_far, 0, 1))
    return Bad("noise.edge_hole_probability_far", "must be in [0, 1]");
  if (!InRange(n.edge_hole_probability_near, 0, 1)) {
    return Bad("noise.edge_hole_probability_near", "must be in [0, 1]");
  }
  if (!InRange(n.dropout_probability, 0, 1))
    return Bad("noise.dropout_probability", "must be in [0, 1]");
  if (!InRange(n.min_range_m, 0, 1e3))
    return Bad("noise.min_range_m", "must be >= 0");
  if (!InRange(n.max_range_m, 0, 1e4) || n.max_range_m <= n.min_range_m) {
    return Bad("noise.max_range_m", "must be finite and > noise.min_range_m");
  }
  if (!InRange(n.color_sigma, 0, 255))
    return Bad("noise.color_sigma", "must be in [0, 255]");
  return absl::OkStatus();
}

absl::Status ValidateCamera(const CameraPoseOptions& c) {
  if (!InRange(c.min_distance_m, 0, 100) || c.min_distance_m <= 0) {
    return Bad("camera.min_distance_m", "must be > 0");
  }
  if (!InRange(c.max_distance_m, c.min_distance_m, 100)) {
    return Bad("camera.max_distance_m", "must be >= camera.min_distance_m");
  }
  if (!InRange(c.min_pitch_deg, 0, 90) || c.min_pitch_deg <= 0 ||
      c.min_pitch_deg >= 90) {
    return Bad("camera.min_pitch_deg", "must be in (0, 90)");
  }
  if (!InRange(c.max_pitch_deg, c.min_pitch_deg, 90) || c.max_pitch_deg >= 90) {
    return Bad("camera.max_pitch_deg", "must be in [camera.min_pitch_deg, 90)");
  }
  if (!InRange(c.max_azimuth_deg, 0, 90))
    return Bad("camera.max_azimuth_deg", "must be in [0, 90]");
  if (!InRange(c.max_roll_deg, 0, 45))
    return Bad("camera.max_roll_deg", "must be in [0, 45]");
  if (!InRange(c.max_target_offset_m, 0, 0.3))
    return Bad("camera.max_target_offset_m", "must be in [0, 0.3]");
  return absl::OkStatus();
}

}  // namespace

SensorRig RegisteredKinectRig() { return SensorRig{}; }

SensorRig ThirdResolutionRig() {
  SensorRig rig;
  rig.range = KinectIntrinsics().Scaled(1.0 / 3.0);
  return rig;
}

SensorRig TimeOfFlightRig() {
  SensorRig rig;
  rig.color = Gc1350Intrinsics();
  rig.range = Sr3000Intrinsics();
  rig.range_to_color = Eigen::Translation3d(-0.06, -0.01, 0.0) *
                       Eigen::AngleAxisd(kPi / 180.0, Eigen::Vector3d::UnitY());
  rig.noise_model = DepthNoiseModel::kTimeOfFlight;
  return rig;
}

absl::Status Validate(const SceneOptions& options) {
  if (options.min_objects < 1 || options.min_objects > 10)
    return Bad("min_objects", "must be in 1..10");
  if (options.max_objects < options.min_objects || options.max_objects > 10) {
    return Bad("max_objects", "must be in min_objects..10");
  }
  DISCERN_RETURN_IF_ERROR(Prefixed(Validate(options.sensors.color),
                                   "SceneOptions.sensors.color: "));
  DISCERN_RETURN_IF_ERROR(Prefixed(Validate(options.sensors.range),
                                   "SceneOptions.sensors.range: "));
  DISCERN_RETURN_IF_ERROR(
      Prefixed(ValidateRigidTransform(options.sensors.range_to_color),
               "SceneOptions.sensors."));
  DISCERN_RETURN_IF_ERROR(ValidateNoise(options.noise));
  DISCERN_RETURN_IF_ERROR(ValidateCamera(options.camera));
  if (!InRange(options.min_visible_fraction, 0, 1))
    return Bad("min_visible_fraction", "must be in [0, 1]");
  if (options.min_object_pixels < 0)
    return Bad("min_object_pixels", "must be >= 0");
  if (!InRange(options.touching_probability, 0, 1))
    return Bad("touching_probability", "must be in [0, 1]");
  if (!InRange(options.stacking_probability, 0, 1))
    return Bad("stacking_probability", "must be in [0, 1]");
  if (options.touching_probability + options.stacking_probability > 1.0) {
    return Bad("touching_probability",
               "touching_probability + stacking_probability must be <= 1");
  }
  if (options.max_layout_attempts < 1 || options.max_layout_attempts > 100000) {
    return Bad("max_layout_attempts", "must be in 1..100000");
  }
  return absl::OkStatus();
}

absl::StatusOr<SyntheticScene> GenerateScene(const SceneOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  // Layouts pass a cheap reduced-resolution check; the full-size check is
  // made on the final render itself, so that the scene is rendered once.
  synth_internal::LayoutSampler sampler(options);
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(synth_internal::Layout layout,
                             sampler.Next(/*full_check=*/false));
    SyntheticScene scene = synth_internal::RenderScene(
        layout.world, synth_internal::WorldToCamera(layout.world, layout.pose),
        options, synth_internal::MixSeed(options.seed, 1));
    if (!synth_internal::MeetsConstraints(scene, options)) continue;
    scene.frame.frame_id = "synth_000000";
    scene.frame.timestamp_ns = 0;
    return scene;
  }
}

double DepthNoiseSigmaM(double z_m, DepthNoiseModel model,
                        const NoiseOptions& noise) {
  if (model == DepthNoiseModel::kTimeOfFlight)
    return noise.tof_sigma_m + noise.tof_sigma_relative * z_m;
  const double sigma = noise.kinect_sigma_coeff_per_m * z_m * z_m;
  // One disparity step q_d at disparity f b / z is a depth step of about z^2
  // q_d / (f b).
  const double step = z_m * z_m * noise.disparity_step_px /
                      (noise.disparity_focal_px * noise.baseline_m);
  return std::sqrt(sigma * sigma + step * step / 12.0);
}

cv::Mat ColorizeLabels(const cv::Mat& labels) {
  cv::Mat out(labels.size(), CV_8UC3, cv::Scalar::all(0));
  if (labels.type() != CV_32SC1) return out;
  for (int v = 0; v < labels.rows; ++v) {
    const int* row = labels.ptr<int>(v);
    cv::Vec3b* dst = out.ptr<cv::Vec3b>(v);
    for (int u = 0; u < labels.cols; ++u) {
      const int l = row[u];
      if (l == 0) continue;
      if (l < 0) {
        dst[u] = cv::Vec3b(110, 0, 0);
      } else if (l == 1) {
        dst[u] = cv::Vec3b(128, 128, 128);
      } else {
        // Golden-ratio hues: neighbouring labels get far-apart colours.
        const double hue = std::fmod(l * 0.618033988749895, 1.0) * 6.0;
        const int sector = static_cast<int>(hue);
        const double f = hue - sector;
        const double value = 230.0, sat = (l % 3 == 0) ? 0.6 : 0.9;
        const double p = value * (1 - sat), q = value * (1 - sat * f),
                     t = value * (1 - sat * (1 - f));
        double r = value, g = t, b = p;
        switch (sector) {
          case 1:
            r = q, g = value, b = p;
            break;
          case 2:
            r = p, g = value, b = t;
            break;
          case 3:
            r = p, g = q, b = value;
            break;
          case 4:
            r = t, g = p, b = value;
            break;
          case 5:
            r = value, g = p, b = q;
            break;
          default:
            break;
        }
        dst[u] = cv::Vec3b(static_cast<uint8_t>(r), static_cast<uint8_t>(g),
                           static_cast<uint8_t>(b));
      }
    }
  }
  return out;
}

}  // namespace discern::synth
