// Fuzz target: one serialized ROS message through the CDR and ROS 1 decoders
// and the conversions to discern's types. The first byte chooses the message
// (its value mod 6: Image, CompressedImage, CameraInfo, PointCloud2,
// TFMessage, a bare Header) and the serialization (bit 7: ROS 1, else CDR);
// the rest is the message.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "tests/fuzz/ros_decode.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static constexpr std::string_view kTypes[] = {
      "sensor_msgs/Image",      "sensor_msgs/CompressedImage",
      "sensor_msgs/CameraInfo", "sensor_msgs/PointCloud2",
      "tf2_msgs/TFMessage",     "std_msgs/Header"};
  const std::string_view type = kTypes[(data[0] & 0x7f) % 6];
  const discern::io::MessageEncoding encoding =
      (data[0] & 0x80) != 0 ? discern::io::MessageEncoding::kRos1
                            : discern::io::MessageEncoding::kCdr;
  discern::fuzz::DecodeRosMessage(
      type, std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1),
      encoding);
  return 0;
}
