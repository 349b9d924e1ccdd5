// File: core/store/model_codec.h
//
// The stored form of a training view, shared by both back ends: little-endian
// blobs (x86-64/ARM64 hosts) of keypoints 6 x 4 bytes each (x, y, size, angle,
// response as float32, octave as int32), descriptors N x 128 float32, outline
// M x 2 float32 and points_3d N x 3 float32 (empty when the view has none),
// with an FNV-1a 64 checksum over the dimensions and the blobs, verified on
// every read. Internal to discern::store.

#ifndef DISCERN_CORE_STORE_MODEL_CODEC_H_
#define DISCERN_CORE_STORE_MODEL_CODEC_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/recognition/object_model.h"

namespace discern::store::internal {

struct EncodedView {
  int width = 0, height = 0, count = 0;
  std::string keypoints, descriptors, outline, points;
  int64_t checksum = 0;

  // Bytes of the four blobs.
  int64_t ByteSize() const {
    return static_cast<int64_t>(keypoints.size() + descriptors.size() +
                                outline.size() + points.size());
  }
};

int64_t Checksum(const EncodedView& e);
EncodedView Encode(const recognition::TrainingView& v);
// kDataLoss naming the model and view when the checksum fails or the blob
// sizes disagree with the keypoint count.
absl::StatusOr<recognition::TrainingView> Decode(const EncodedView& e,
                                                 int64_t model_id,
                                                 int view_index);

// Wall-clock milliseconds since 1970.
int64_t NowUnixMs();

}  // namespace discern::store::internal

#endif  // DISCERN_CORE_STORE_MODEL_CODEC_H_
