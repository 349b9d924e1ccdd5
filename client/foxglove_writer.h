// File: client/foxglove_writer.h
//
// `--mcap OUT.mcap` (stream, analyze): the results of a run as an MCAP file
// with protobuf channels in the Foxglove schemas (proto/foxglove), for Foxglove
// and Lichtblick to open and scrub through. Every message is stamped with its
// frame's recorded timestamp. Channels (frame_id "camera", the colour camera):
//   /discern/image            foxglove.RawImage, the colour image (rgb8)
//   /discern/camera_info      foxglove.CameraCalibration (K, P, plumb_bob D)
//   /discern/annotations      foxglove.ImageAnnotations: per structure its mask
//                             outline (filled for objects) and box in its role
//                             colour, a "#rank role label" text; plane
//                             outlines; recognised objects' quads
//   /discern/scene            foxglove.SceneUpdate: per structure its 3D box
//                             and centroid, per plane its outline on the plane
//                             (the image outline cast onto it); each update
//                             replaces the previous frame's entities
//   /discern/result           discern.v1.AnalyzeResult, the whole answer
// Each schema holds the FileDescriptorSet of its message, as Foxglove expects.
// Role colours: object green, support blue, background grey, unknown orange.
//
//   DISCERN_ASSIGN_OR_RETURN(auto mcap, FoxgloveWriter::Create("run.mcap"));
//   DISCERN_RETURN_IF_ERROR(mcap->Write(frame.timestamp_ns, result, proto, rgb,
//   intrinsics)); DISCERN_RETURN_IF_ERROR(mcap->Close());

#ifndef DISCERN_CLIENT_FOXGLOVE_WRITER_H_
#define DISCERN_CLIENT_FOXGLOVE_WRITER_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/frame_result.h"
#include "core/common/camera_intrinsics.h"
#include "core/io/mcap_writer.h"
#include "discern/v1/scene.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "opencv2/core.hpp"

namespace discern::client {

// The /discern/scene message of one frame at `ns`: per structure with 3D points
// its oriented box, centroid and label; per posed detection its axes (0.1 m
// lines at the pose: x red, y green, z blue); with intrinsics (width > 0) the
// planes' outlines cast onto them. All in the colour camera frame.
foxglove::SceneUpdate SceneUpdateOf(const FrameResult& r, int64_t ns,
                                    const CameraIntrinsics& k);

class FoxgloveWriter {
 public:
  // Creates `path` (zstd chunks). Errors: McapWriter::Create's.
  static absl::StatusOr<std::unique_ptr<FoxgloveWriter>> Create(
      const std::string& path);

  // One frame at `timestamp_ns` (the frame's recorded time; < 0 is written
  // as 0): `result` (its structures' masks box-sized, as FrameResult holds
  // them), the server's `proto` of it, the colour image `rgb` (CV_8UC3 RGB or
  // CV_8UC1; empty: no image message) and the colour camera's intrinsics
  // (width 0: no calibration message, no 3D planes). Errors: the writer's.
  absl::Status Write(int64_t timestamp_ns, const FrameResult& result,
                     const v1::AnalyzeResult& proto, const cv::Mat& rgb,
                     const CameraIntrinsics& intrinsics);

  absl::Status Close();  // the summary; the file is complete
  const std::string& path() const { return mcap_->path(); }
  int frames_written() const { return frames_; }

 private:
  explicit FoxgloveWriter(std::unique_ptr<io::McapWriter> mcap)
      : mcap_(std::move(mcap)) {}
  absl::Status Open();

  std::unique_ptr<io::McapWriter> mcap_;
  uint16_t image_ = 0, calibration_ = 0, annotations_ = 0, scene_ = 0,
           result_ = 0;
  int frames_ = 0;
};

}  // namespace discern::client

#endif  // DISCERN_CLIENT_FOXGLOVE_WRITER_H_
