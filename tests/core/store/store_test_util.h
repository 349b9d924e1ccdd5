// File: tests/core/store/store_test_util.h
//
// Deterministic synthetic models and a per-test scratch directory for the model
// store tests.

#ifndef DISCERN_TESTS_CORE_STORE_STORE_TEST_UTIL_H_
#define DISCERN_TESTS_CORE_STORE_STORE_TEST_UTIL_H_

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <string>

#include "core/recognition/object_model.h"
#include "gtest/gtest.h"
#include "opencv2/core.hpp"

namespace discern::store {

// A model whose every value follows from `seed`: `keypoints` keypoints with
// random geometry and descriptors, a quadrilateral outline, and 3D points
// (every fifth one NaN) when `with_points`.
inline recognition::ObjectModel SyntheticModel(const std::string& label,
                                               uint64_t seed, int keypoints,
                                               bool with_points,
                                               int views = 1) {
  cv::RNG rng(seed);
  recognition::ObjectModel m;
  m.label = label;
  for (int v = 0; v < views; ++v) {
    recognition::TrainingView view;
    view.image_size = cv::Size(320 + v, 240);
    for (int i = 0; i < keypoints; ++i) {
      // One draw per statement (a call's arguments are evaluated in
      // unspecified order), last argument first as g++ evaluated the former
      // one-call forms, so every compiler builds the same models.
      const int octave = rng.uniform(0, 1 << 20);
      const float response = rng.uniform(0.f, 0.1f);
      const float angle = rng.uniform(0.f, 360.f);
      const float size = rng.uniform(2.f, 40.f);
      const float y = rng.uniform(0.f, 240.f);
      const float x = rng.uniform(0.f, 320.f);
      view.keypoints.push_back(
          cv::KeyPoint(x, y, size, angle, response, octave));
      if (with_points) {
        if (i % 5 == 4) {
          view.points_3d.push_back(Eigen::Vector3f::Constant(
              std::numeric_limits<float>::quiet_NaN()));
        } else {
          const float pz = rng.uniform(0.3f, 4.f);
          const float py = rng.uniform(-1.f, 1.f);
          const float px = rng.uniform(-1.f, 1.f);
          view.points_3d.push_back(Eigen::Vector3f(px, py, pz));
        }
      }
    }
    view.descriptors.create(keypoints, 128, CV_32F);
    rng.fill(view.descriptors, cv::RNG::UNIFORM, 0.0, 255.0);
    view.outline = {{0, 0}, {319, 0}, {319, 239}, {0, 239}};
    m.views.push_back(std::move(view));
  }
  return m;
}

// Byte-exact equality of the stored content (NaNs compare by bits).
inline bool SameContent(const recognition::ObjectModel& a,
                        const recognition::ObjectModel& b, std::string* why) {
  auto fail = [&](const std::string& w) {
    *why = w;
    return false;
  };
  if (a.label != b.label) return fail("label " + a.label + " vs " + b.label);
  if (a.views.size() != b.views.size()) return fail("view count");
  for (size_t v = 0; v < a.views.size(); ++v) {
    const auto& x = a.views[v];
    const auto& y = b.views[v];
    if (x.image_size != y.image_size) return fail("image_size");
    if (x.keypoints.size() != y.keypoints.size()) return fail("keypoint count");
    for (size_t i = 0; i < x.keypoints.size(); ++i) {
      const cv::KeyPoint& p = x.keypoints[i];
      const cv::KeyPoint& q = y.keypoints[i];
      if (p.pt != q.pt || p.size != q.size || p.angle != q.angle ||
          p.response != q.response || p.octave != q.octave) {
        return fail("keypoint " + std::to_string(i));
      }
    }
    if (x.descriptors.size() != y.descriptors.size() ||
        x.descriptors.type() != y.descriptors.type() ||
        std::memcmp(x.descriptors.data, y.descriptors.data,
                    x.descriptors.total() * x.descriptors.elemSize()) != 0) {
      return fail("descriptors");
    }
    if (x.outline != y.outline) return fail("outline");
    if (x.points_3d.size() != y.points_3d.size() ||
        (!x.points_3d.empty() &&
         std::memcmp(x.points_3d.data(), y.points_3d.data(),
                     x.points_3d.size() * sizeof(Eigen::Vector3f)) != 0)) {
      return fail("points_3d");
    }
  }
  return true;
}

// A fresh directory for this test (removed first if it exists).
inline std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) /
      ("discern_store_" + std::string(info->test_suite_name()) + "_" +
       info->name() + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace discern::store

#endif  // DISCERN_TESTS_CORE_STORE_STORE_TEST_UTIL_H_
