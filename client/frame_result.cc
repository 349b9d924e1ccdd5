#include "client/frame_result.h"

namespace discern::client {

std::string StructureLabel(const FrameResult& result, const Structure& s) {
  if (s.detection < 0 ||
      s.detection >= static_cast<int>(result.detections.size()))
    return "";
  return result.detections[s.detection].label;
}

}  // namespace discern::client
