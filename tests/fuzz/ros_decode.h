// File: tests/fuzz/ros_decode.h
//
// Decodes one ROS message of `type` ("sensor_msgs/Image", ...) the way the
// robot-recording layouts of core/io/sequence.h do, down to discern's types,
// for the mcap and cdr fuzz targets. Errors are dropped: the targets look for
// crashes, reads past a buffer and hangs, not for statuses.

#ifndef DISCERN_TESTS_FUZZ_ROS_DECODE_H_
#define DISCERN_TESTS_FUZZ_ROS_DECODE_H_

#include <string_view>

#include "core/io/recording.h"
#include "core/io/ros_messages.h"

namespace discern::fuzz {

inline void DecodeRosMessage(std::string_view type, std::string_view bytes,
                             io::MessageEncoding encoding) {
  if (type == "sensor_msgs/Image") {
    absl::StatusOr<io::RosImage> m = io::DecodeImage(bytes, encoding);
    if (!m.ok()) return;
    (void)io::ColorFromImage(*m);
    (void)io::DepthFromImage(*m, 1000.0);
  } else if (type == "sensor_msgs/CompressedImage") {
    absl::StatusOr<io::RosCompressedImage> m =
        io::DecodeCompressedImage(bytes, encoding);
    if (!m.ok()) return;
    (void)io::ColorFromCompressedImage(*m);
    (void)io::DepthFromCompressedImage(*m, 1000.0);
  } else if (type == "sensor_msgs/CameraInfo") {
    absl::StatusOr<io::RosCameraInfo> m = io::DecodeCameraInfo(bytes, encoding);
    if (m.ok()) (void)io::IntrinsicsFromCameraInfo(*m);
  } else if (type == "sensor_msgs/PointCloud2") {
    absl::StatusOr<io::RosPointCloud2> m =
        io::DecodePointCloud2(bytes, encoding);
    if (m.ok()) (void)io::CloudFromPointCloud2(*m);
  } else if (type == "tf2_msgs/TFMessage") {
    (void)io::DecodeTfMessage(bytes, encoding);
  } else {
    (void)io::DecodeHeader(bytes, encoding);
  }
}

// Every message of an opened recording (mcap and ros1bag targets), read back
// and decoded as its topic's type.
inline void DecodeRecording(const io::Recording& rec) {
  (void)rec.DescribeTopics();
  for (const io::RecordingMessage& m : rec.messages()) {
    absl::StatusOr<std::string> bytes = rec.Read(m);
    if (!bytes.ok()) continue;
    const io::RecordingTopic& t = rec.topics()[m.topic];
    DecodeRosMessage(t.type, *bytes, t.encoding);
  }
}

}  // namespace discern::fuzz

#endif  // DISCERN_TESTS_FUZZ_ROS_DECODE_H_
