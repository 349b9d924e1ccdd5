// File: client/frame_source.h
//
// The recorded sequences `stream` sends, behind one interface: every layout
// core/io's SequenceReader reads (a TUM RGB-D folder, a folder or glob of PCD
// files, the PCL grabber layout, the color/depth/pose.txt rgbd-sequence layout,
// robot recordings: ROS 2 MCAP files, rosbag2 folders, .db3 files and ROS 1
// .bag files; see
// core/io/sequence.h), or the project's synthetic sequence ("synthetic" or
// "synthetic:N" for N frames, core/synth). Recorded frames are loaded on
// demand, so long sequences stream in constant memory.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source,
//   OpenFrameSource("synthetic:30")); for (int i = 0; i < source->size(); ++i)
//   { DISCERN_ASSIGN_OR_RETURN(RgbdFrame f, source->Frame(i)); ... }

#ifndef DISCERN_CLIENT_FRAME_SOURCE_H_
#define DISCERN_CLIENT_FRAME_SOURCE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/common/rgbd_frame.h"
#include "core/io/sequence.h"

namespace discern::client {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int size() const = 0;                 // frames in one pass, >= 1
  virtual std::string description() const = 0;  // "TUM folder x (30 frames)"
  // Frame `index` (0 <= index < size()) with its recorded timestamp; errors are
  // the readers'.
  virtual absl::StatusOr<RgbdFrame> Frame(int index) = 0;
  // For the user: which topics a robot recording plays (notes) and what was
  // wrong with it but did not stop it, such as a file cut short (warnings).
  virtual std::vector<std::string> notes() const { return {}; }
  virtual std::vector<std::string> warnings() const { return {}; }
};

struct FrameSourceOptions {
  // The synthetic sequence: its seed and default length (a "synthetic:N" spec
  // overrides the length).
  uint64_t synthetic_seed = 1;
  int synthetic_frames = 30;  // 1..10000
  // Recorded sequences: intrinsics overriding the sequence's own files (width 0
  // = none), or an intrinsics file (core/io/intrinsics_io.h); see
  // SequenceReaderOptions for the order of precedence.
  CameraIntrinsics intrinsics;
  std::string intrinsics_path;
  // The part of the source to play, in seconds of its timestamps from the
  // first frame: [start_s, start_s + duration_s). >= 0; duration_s 0 = to the
  // end.
  double start_s = 0.0;
  double duration_s = 0.0;
  // Colour-depth pairing window of sequences that pair by timestamp (TUM
  // lists, robot recordings). > 0
  double max_time_difference_s = 0.02;
  // Robot recordings: topics to play instead of the automatic choice.
  io::RecordingTopics topics;
};

// Opens `spec` (see the file comment). Errors: an invalid "synthetic:N"
// (kInvalidArgument), the generator's, and SequenceReader::Create's (kNotFound
// for a missing path, kInvalidArgument for an unknown layout).
absl::StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(
    const std::string& spec, const FrameSourceOptions& options = {});

}  // namespace discern::client

#endif  // DISCERN_CLIENT_FRAME_SOURCE_H_
