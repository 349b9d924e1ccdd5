// File: client/frame_result.h
//
// What the client keeps of one analysed frame, in core types
// (core/common/scene.h): the server's answer converted back from discern.v1
// messages, plus what the client measured. Every writer of the output contract
// (JSON, label PNG, overlays, report) reads this type, so that they are
// testable without a server.
//
//   FrameResult r = ...;                       // from DiscernClient::Analyze
//   or a stream nlohmann::json j = FrameResultToJson(r);   //
//   client/result_json.h

#ifndef DISCERN_CLIENT_FRAME_RESULT_H_
#define DISCERN_CLIENT_FRAME_RESULT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/camera_intrinsics.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::client {

struct FrameResult {
  std::string frame_id;
  int64_t timestamp_ns = 0;
  int image_width = 0;  // the colour image's size, pixels
  int image_height = 0;
  std::vector<StageTiming> timings;
  // Ranked structures, masks box-sized as scene.h describes (255 inside);
  // `detection` indexes `detections`.
  std::vector<Structure> structures;
  std::vector<Plane> planes;
  std::vector<Detection> detections;
  // The colour camera of the frame the client sent (width 0 when unknown):
  // the overlay projects detections' pose axes with it.
  CameraIntrinsics color_intrinsics;
  // The server's scene label image when it sent one (CV_16UC1, 1 + rank of the
  // owning structure, 0 none), else empty.
  cv::Mat label_image;
  // The server's object segmentation when it sent one (CV_16UC1, 1 + the
  // object's index among the OBJECT structures, which lead the list; 0 none),
  // else empty.
  cv::Mat object_image;
  int object_count = 0;  // OBJECT structures of the first pipeline
  std::vector<std::string> warnings;
  int dropped_frames =
      0;  // frames the server dropped (real-time mode) just before this one
  double latency_ms =
      0.0;  // measured by the client: frame sent -> result received
};

// The label of the object recognised in structure `s`, or empty when none was.
std::string StructureLabel(const FrameResult& result, const Structure& s);

}  // namespace discern::client

#endif  // DISCERN_CLIENT_FRAME_RESULT_H_
