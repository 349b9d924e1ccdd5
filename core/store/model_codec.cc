// File: core/store/model_codec.cc

#include "core/store/model_codec.h"

#include <chrono>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace discern::store::internal {
namespace {

using recognition::TrainingView;

template <typename T>
void Put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

template <typename T>
T Take(const std::string& in, size_t& pos) {
  T v;
  std::memcpy(&v, in.data() + pos, sizeof(T));
  pos += sizeof(T);
  return v;
}

uint64_t Fnv1a(uint64_t h, const std::string& data) {
  for (unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

int64_t Checksum(const EncodedView& e) {
  std::string dims;
  Put<int32_t>(dims, e.width);
  Put<int32_t>(dims, e.height);
  Put<int32_t>(dims, e.count);
  uint64_t h = 14695981039346656037ull;
  const std::string* parts[] = {&dims, &e.keypoints, &e.descriptors, &e.outline,
                                &e.points};
  for (const std::string* s : parts) h = Fnv1a(h, *s);
  return static_cast<int64_t>(h);
}

EncodedView Encode(const TrainingView& v) {
  EncodedView e;
  e.width = v.image_size.width;
  e.height = v.image_size.height;
  e.count = static_cast<int>(v.keypoints.size());
  for (const cv::KeyPoint& k : v.keypoints) {
    Put<float>(e.keypoints, k.pt.x);
    Put<float>(e.keypoints, k.pt.y);
    Put<float>(e.keypoints, k.size);
    Put<float>(e.keypoints, k.angle);
    Put<float>(e.keypoints, k.response);
    Put<int32_t>(e.keypoints, k.octave);
  }
  const cv::Mat d =
      v.descriptors.isContinuous() ? v.descriptors : v.descriptors.clone();
  e.descriptors.assign(reinterpret_cast<const char*>(d.data),
                       d.total() * d.elemSize());
  for (const Eigen::Vector2f& p : v.outline) {
    Put<float>(e.outline, p.x());
    Put<float>(e.outline, p.y());
  }
  for (const Eigen::Vector3f& p : v.points_3d) {
    Put<float>(e.points, p.x());
    Put<float>(e.points, p.y());
    Put<float>(e.points, p.z());
  }
  e.checksum = Checksum(e);
  return e;
}

absl::StatusOr<TrainingView> Decode(const EncodedView& e, int64_t model_id,
                                    int view_index) {
  const std::string where =
      absl::StrCat("model ", model_id, " view ", view_index);
  if (Checksum(e) != e.checksum) {
    return absl::DataLossError(
        absl::StrCat(where, ": checksum mismatch, the stored view is damaged"));
  }
  const size_t n = static_cast<size_t>(e.count);
  if (e.count < 0 || e.keypoints.size() != n * 24 ||
      e.descriptors.size() != n * 128 * 4 || e.outline.size() % 8 != 0 ||
      (!e.points.empty() && e.points.size() != n * 12)) {
    return absl::DataLossError(absl::StrCat(
        where, ": blob sizes disagree with its keypoint count ", e.count));
  }
  TrainingView v;
  v.image_size = cv::Size(e.width, e.height);
  size_t pos = 0;
  v.keypoints.resize(n);
  for (cv::KeyPoint& k : v.keypoints) {
    k.pt.x = Take<float>(e.keypoints, pos);
    k.pt.y = Take<float>(e.keypoints, pos);
    k.size = Take<float>(e.keypoints, pos);
    k.angle = Take<float>(e.keypoints, pos);
    k.response = Take<float>(e.keypoints, pos);
    k.octave = Take<int32_t>(e.keypoints, pos);
  }
  v.descriptors.create(e.count, 128, CV_32F);
  if (n > 0)
    std::memcpy(v.descriptors.data, e.descriptors.data(), e.descriptors.size());
  pos = 0;
  while (pos < e.outline.size()) {
    const float x = Take<float>(e.outline, pos);
    const float y = Take<float>(e.outline, pos);
    v.outline.emplace_back(x, y);
  }
  pos = 0;
  while (pos < e.points.size()) {
    const float x = Take<float>(e.points, pos);
    const float y = Take<float>(e.points, pos);
    const float z = Take<float>(e.points, pos);
    v.points_3d.emplace_back(x, y, z);
  }
  return v;
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace discern::store::internal
