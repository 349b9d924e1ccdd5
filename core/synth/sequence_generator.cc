#include "core/synth/sequence_generator.h"

#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/synth/internal/scene_layout.h"

namespace discern::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

absl::Status Bad(absl::string_view field, absl::string_view reason) {
  return absl::InvalidArgumentError(
      absl::StrCat("SequenceOptions.", field, ": ", reason));
}

}  // namespace

absl::Status Validate(const SequenceOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options.scene));
  if (options.frame_count < 1 || options.frame_count > 10000)
    return Bad("frame_count", "must be in 1..10000");
  if (!std::isfinite(options.arc_deg) || options.arc_deg < 0 ||
      options.arc_deg > 120) {
    return Bad("arc_deg", "must be in [0, 120]");
  }
  if (!std::isfinite(options.height_change_m) ||
      std::abs(options.height_change_m) > 0.5) {
    return Bad("height_change_m", "must be in [-0.5, 0.5]");
  }
  if (!std::isfinite(options.frame_rate_hz) || options.frame_rate_hz <= 0 ||
      options.frame_rate_hz > 1000) {
    return Bad("frame_rate_hz", "must be in (0, 1000]");
  }
  if (options.start_timestamp_ns < 0)
    return Bad("start_timestamp_ns", "must be >= 0");
  return absl::OkStatus();
}

absl::StatusOr<SyntheticSequence> GenerateSequence(
    const SequenceOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  synth_internal::LayoutSampler sampler(options.scene);
  DISCERN_ASSIGN_OR_RETURN(synth_internal::Layout layout,
                           sampler.Next(/*full_check=*/true));
  SyntheticSequence sequence;
  sequence.frames.reserve(options.frame_count);
  const int n = options.frame_count;
  for (int i = 0; i < n; ++i) {
    // s runs from -0.5 (first frame) to +0.5 (last frame); a single frame sits
    // at the middle pose.
    const double s = n > 1 ? static_cast<double>(i) / (n - 1) - 0.5 : 0.0;
    synth_internal::CameraPose pose = layout.pose;
    pose.azimuth_rad += s * options.arc_deg * kPi / 180.0;
    pose.height_offset_m += s * options.height_change_m;
    SyntheticScene frame = synth_internal::RenderScene(
        layout.world, synth_internal::WorldToCamera(layout.world, pose),
        options.scene,
        synth_internal::MixSeed(options.scene.seed,
                                2 + static_cast<uint64_t>(i)));
    char id[32];
    std::snprintf(id, sizeof(id), "synth_%06d", i);
    frame.frame.frame_id = id;
    frame.frame.timestamp_ns =
        options.start_timestamp_ns +
        static_cast<int64_t>(std::llround(i * 1e9 / options.frame_rate_hz));
    sequence.frames.push_back(std::move(frame));
  }
  return sequence;
}

}  // namespace discern::synth
