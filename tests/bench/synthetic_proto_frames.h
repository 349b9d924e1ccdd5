// File: tests/bench/synthetic_proto_frames.h
//
// The frames the server benchmarks stream (server_bench, soak_bench): the
// eight 640x480 frames of synthetic sequence seed 9, as discern.v1 Frame
// messages, built once per process. Empty when generation or conversion fails
// (the benchmarks then skip with an error).

#ifndef DISCERN_TESTS_BENCH_SYNTHETIC_PROTO_FRAMES_H_
#define DISCERN_TESTS_BENCH_SYNTHETIC_PROTO_FRAMES_H_

#include <vector>

#include "core/synth/sequence_generator.h"
#include "discern/v1/frame.pb.h"
#include "proto/wire_conversions.h"

namespace discern::bench {

inline const std::vector<v1::Frame>& SyntheticProtoFrames() {
  static const auto* frames = [] {
    auto* out = new std::vector<v1::Frame>();
    absl::StatusOr<synth::SyntheticSequence> seq =
        synth::GenerateSequence({.scene = {.seed = 9}, .frame_count = 8});
    if (!seq.ok()) return out;
    for (const synth::SyntheticScene& s : seq->frames) {
      v1::Frame f;
      if (wire::FrameToProto(s.frame, &f).ok()) out->push_back(std::move(f));
    }
    return out;
  }();
  return *frames;
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_SYNTHETIC_PROTO_FRAMES_H_
