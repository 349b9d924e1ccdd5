// File: core/synth/sequence_generator.h
//
// A recorded-looking sequence of one static synthetic scene: the camera moves
// smoothly along an arc around the table (azimuth sweep at constant distance
// and pitch, with a gentle height change), frames are 30 Hz apart, and each
// frame comes with its own ground truth (labels, object poses and planes in
// that frame's camera).
//
//   DISCERN_ASSIGN_OR_RETURN(synth::SyntheticSequence seq,
//   synth::GenerateSequence({.frame_count = 10})); for (const
//   synth::SyntheticScene& f : seq.frames) Use(f.frame, f.instance_labels);

#ifndef DISCERN_CORE_SYNTH_SEQUENCE_GENERATOR_H_
#define DISCERN_CORE_SYNTH_SEQUENCE_GENERATOR_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/synth/scene_generator.h"

namespace discern::synth {

struct SequenceOptions {
  // The scene (seed, objects, sensors, noise). The layout is chosen, and
  // checked against the fairness constraints, at the arc's middle pose; its
  // camera options give that pose.
  SceneOptions scene = {};
  int frame_count = 30;  // 1..10000
  // Total azimuth sweep, centred on the middle pose. [0, 120]
  double arc_deg = 20.0;
  // The camera rises by this much from first to last frame. [-0.5, 0.5]
  double height_change_m = 0.05;
  double frame_rate_hz = 30.0;     // (0, 1000]
  int64_t start_timestamp_ns = 0;  // >= 0
};

// OK, or kInvalidArgument naming the first field out of range (scene fields as
// Validate(SceneOptions)).
absl::Status Validate(const SequenceOptions& options);

struct SyntheticSequence {
  // Frame i has frame_id "synth_%06d" and timestamp start + i / frame_rate;
  // noise is drawn per frame from the seed and the frame index.
  std::vector<SyntheticScene> frames;
};

// Errors as GenerateScene.
absl::StatusOr<SyntheticSequence> GenerateSequence(
    const SequenceOptions& options = {});

}  // namespace discern::synth

#endif  // DISCERN_CORE_SYNTH_SEQUENCE_GENERATOR_H_
