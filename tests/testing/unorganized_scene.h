// A labelled organized PCD (an mOSD scene) made unorganized the way three of
// the database's scenes are stored: the valid points only, with their colours
// and labels, and no grid.
//
//   ASSERT_OK_AND_ASSIGN(size_t points,
//                        WriteUnorganizedCopy(dir + "/learn0.pcd", out));

#ifndef DISCERN_TESTS_TESTING_UNORGANIZED_SCENE_H_
#define DISCERN_TESTS_TESTING_UNORGANIZED_SCENE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/common/point_cloud.h"
#include "core/common/status_macros.h"
#include "core/io/pcd_io.h"

namespace discern::testing {

// Writes the unorganized copy of `organized_pcd` to `path`; returns its point
// count.
inline absl::StatusOr<size_t> WriteUnorganizedCopy(
    const std::string& organized_pcd, const std::string& path) {
  DISCERN_ASSIGN_OR_RETURN(io::PcdContents in,
                           io::ReadPcdContents(organized_pcd));
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;
  std::vector<int32_t> labels;
  for (size_t i = 0; i < in.cloud.size(); ++i) {
    if (!IsValidPoint(in.cloud.points[i])) continue;
    points.push_back(in.cloud.points[i]);
    if (in.cloud.HasColors()) colors.push_back(in.cloud.colors[i]);
    if (!in.labels.empty()) labels.push_back(in.labels[i]);
  }
  PointCloud cloud = PointCloud::Unorganized(std::move(points));
  cloud.colors = std::move(colors);
  DISCERN_RETURN_IF_ERROR(io::WritePcd(path, cloud, {}, labels));
  return cloud.size();
}

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_UNORGANIZED_SCENE_H_
