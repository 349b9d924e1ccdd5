// File: tests/bench/digest.h
//
// FNV-1a digests of the pipelines' outputs, for the benchmarks' --digest
// modes: a speed change must leave them unchanged, so quality figures cannot
// move because of it (docs/performance.md).
//
//   return PrintThreadDigests(frames.size(), [&](size_t i, int threads)
//       -> absl::StatusOr<uint64_t> {
//     Fnv1a d;
//     HashStructure(d, Run(frames[i], threads)->structures[0]);
//     return d.h;
//   });

#ifndef DISCERN_TESTS_BENCH_DIGEST_H_
#define DISCERN_TESTS_BENCH_DIGEST_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::bench {

// FNV-1a, 64 bit.
struct Fnv1a {
  uint64_t h = 1469598103934665603ull;
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <typename T>
  void Pod(const T& v) {
    Bytes(&v, sizeof(v));
  }
  void Int(int64_t v) { Pod(v); }
  template <typename T>
  void Vec(const std::vector<T>& v) {
    Pod(static_cast<uint64_t>(v.size()));
    if (!v.empty()) Bytes(v.data(), v.size() * sizeof(T));
  }
  void Str(const std::string& s) {
    Pod(static_cast<uint64_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  // A CV_32SC1 image, row by row (nothing for an empty one).
  void Mat32(const cv::Mat& m) {
    for (int y = 0; y < m.rows; ++y)
      Bytes(m.ptr<int32_t>(y), sizeof(int32_t) * m.cols);
  }
};

// Everything a Structure holds but its role: rank, score, modality, k,
// feature names and values, box, mask, counts, centroid, oriented box and
// detection.
inline void HashStructure(Fnv1a& d, const Structure& s) {
  d.Int(s.rank);
  d.Pod(s.score);
  d.Int(static_cast<int>(s.modality));
  d.Pod(s.threshold_k);
  for (const auto& [name, value] : s.features) {
    d.Bytes(name.data(), name.size());
    d.Pod(value);
  }
  d.Int(s.box.x_min);
  d.Int(s.box.y_min);
  d.Int(s.box.x_max);
  d.Int(s.box.y_max);
  for (int y = 0; y < s.mask.rows; ++y)
    d.Bytes(s.mask.ptr<uint8_t>(y), s.mask.cols);
  d.Int(s.pixel_count);
  d.Int(s.point_count);
  d.Bytes(s.centroid.data(), sizeof(float) * 3);
  d.Bytes(s.box3d.center.data(), sizeof(float) * 3);
  d.Bytes(s.box3d.axes.data(), sizeof(float) * 9);
  d.Bytes(s.box3d.extent.data(), sizeof(float) * 3);
  d.Int(s.detection);
}

// Prints digest_of(i, threads) for every frame i < count with 1 and 2
// threads, then the digest of all (of the 1-thread digests). Returns 1 when a
// frame fails (its error printed) or its thread counts disagree, else 0.
template <typename F>
int PrintThreadDigests(size_t count, F&& digest_of) {
  Fnv1a all;
  int status = 0;
  for (size_t i = 0; i < count; ++i) {
    uint64_t h[2] = {0, 0};
    for (int t = 1; t <= 2; ++t) {
      absl::StatusOr<uint64_t> d = digest_of(i, t);
      if (!d.ok()) {
        std::printf("frame %zu: %s\n", i,
                    std::string(d.status().message()).c_str());
        return 1;
      }
      h[t - 1] = *d;
    }
    std::printf("frame %zu: %016llx%s\n", i,
                static_cast<unsigned long long>(h[0]),
                h[0] == h[1] ? "" : " (2 threads differ)");
    if (h[0] != h[1]) status = 1;
    all.Int(static_cast<int64_t>(h[0]));
  }
  std::printf("all %zu frames: %016llx\n", count,
              static_cast<unsigned long long>(all.h));
  return status;
}

}  // namespace discern::bench

#endif  // DISCERN_TESTS_BENCH_DIGEST_H_
