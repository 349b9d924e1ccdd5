#include "core/planes/tabletop.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/project_inliers.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_polygonal_prism_data.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/surface/convex_hull.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/planes/internal/frame_points.h"
#include "core/planes/internal/key_index.h"
#include "core/planes/internal/option_table.h"
#include "core/planes/internal/timer.h"

namespace discern::planes {
namespace {

// Work budgets: the RANSAC point tests (hypotheses x working points x
// candidate planes, known before it runs; PCL's RANSAC cannot be interrupted,
// so the bound is a few tenths of a second, and the defaults over a whole
// 640x480 cloud without a voxel grid fit) and the neighbours the Euclidean
// clustering visits (known as it runs; about a second).
constexpr double kMaxRansacTests = 2.5e8;
constexpr int64_t kMaxClusterVisits = 20'000'000;

// PCL's Euclidean cluster extraction (pcl::extractEuclideanClusters: seeds in
// index order, breadth-first growth over radius neighbours, clusters of
// [min_size, max_size] points, each sorted, the list by decreasing size with
// the same std::sort), with cancellation and a budget on the neighbours
// visited: a wide tolerance over dense points (every point every other's
// neighbour) is refused with kResourceExhausted instead of running for
// minutes.
absl::Status ExtractEuclideanClusters(
    const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::Indices& indices,
    const pcl::search::KdTree<pcl::PointXYZ>& tree, double tolerance,
    int min_size, int max_size, std::vector<pcl::PointIndices>& clusters) {
  std::vector<char> processed(cloud.size(), 0);
  pcl::Indices nn_indices;
  std::vector<float> nn_distances;
  auto too_many = [&](const char* known) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "tabletop.cluster_tolerance_m: Euclidean clustering at ", tolerance,
        " m ", known, " more than ", kMaxClusterVisits, " neighbours over ",
        indices.size(),
        " points above the support; lower cluster_tolerance_m or raise "
        "leaf_size_m"));
  };
  // The visits estimated first, from the neighbours of 64 evenly spread
  // points (each counted up to twice the mean the budget allows, which
  // bounds the estimate's own cost), so that a hopeless tolerance is refused
  // at once; the count as it runs is the bound.
  const int64_t n = static_cast<int64_t>(indices.size());
  if (n > 0) {
    const int64_t samples = std::min<int64_t>(64, n);
    const int cap =
        static_cast<int>(std::min<int64_t>(n, 2 * (kMaxClusterVisits / n) + 1));
    int64_t found = 0;
    for (int64_t k = 0; k < samples; ++k) {
      const int r = tree.radiusSearch(cloud[indices[k * n / samples]],
                                      tolerance, nn_indices, nn_distances, cap);
      found += std::max(0, r);
    }
    if (static_cast<double>(found) / samples * n >
        static_cast<double>(kMaxClusterVisits))
      return too_many("would visit");
  }
  int64_t visits = 0, searches = 0;
  for (const pcl::index_t seed : indices) {
    if (processed[seed]) continue;
    pcl::Indices queue{seed};
    processed[seed] = 1;
    for (size_t q = 0; q < queue.size(); ++q) {
      if (++searches % 256 == 0) {
        if (absl::Status s = CheckCancel("euclidean_clusters"); !s.ok())
          return s;
      }
      if (tree.radiusSearch(cloud[queue[q]], tolerance, nn_indices,
                            nn_distances) <= 0)
        continue;
      visits += static_cast<int64_t>(nn_indices.size());
      if (visits > kMaxClusterVisits) return too_many("visits");
      for (const pcl::index_t j : nn_indices) {
        if (processed[j]) continue;
        processed[j] = 1;
        queue.push_back(j);
      }
    }
    if (static_cast<int>(queue.size()) >= min_size &&
        static_cast<int>(queue.size()) <= max_size) {
      pcl::PointIndices r;
      r.indices = std::move(queue);
      std::sort(r.indices.begin(), r.indices.end());
      clusters.push_back(std::move(r));
    }
  }
  std::sort(clusters.rbegin(), clusters.rend(),
            [](const pcl::PointIndices& a, const pcl::PointIndices& b) {
              return a.indices.size() < b.indices.size();
            });
  return absl::OkStatus();
}

using planes_internal::ColorPoints;
using planes_internal::Field;
using planes_internal::OptionField;
using O = TabletopOptions;

const std::vector<OptionField<O>>& Table() {
  static const auto* table = new std::vector<OptionField<O>>{
      Field<O>("leaf_size_m", 0, 0.1,
               "voxel-grid leaf of the working cloud, metres (0 = none)",
               [](O& o) -> double& { return o.leaf_size_m; }),
      Field<O>("ransac_distance_m", 0.001, 0.5,
               "RANSAC plane inlier distance, metres",
               [](O& o) -> double& { return o.ransac_distance_m; }),
      Field<O>("ransac_max_iterations", 1, 100000, "RANSAC iterations at most",
               [](O& o) -> int& { return o.ransac_max_iterations; }),
      Field<O>("candidate_planes", 1, 10, "RANSAC planes tried as the support",
               [](O& o) -> int& { return o.candidate_planes; }),
      Field<O>("min_plane_points", 3, 1e8,
               "least inliers of a plane, working points",
               [](O& o) -> int& { return o.min_plane_points; }),
      Field<O>("support_max_tilt_deg", 0, 180,
               "support normal from the camera's up, degrees",
               [](O& o) -> double& { return o.support_max_tilt_deg; }),
      Field<O>("prism_min_height_m", 0, 5,
               "prism above the hull starts at, metres",
               [](O& o) -> double& { return o.prism_min_height_m; }),
      Field<O>("prism_max_height_m", 0, 10,
               "prism above the hull ends at, metres",
               [](O& o) -> double& { return o.prism_max_height_m; }),
      Field<O>("cluster_tolerance_m", 0.001, 1,
               "Euclidean clustering distance, metres",
               [](O& o) -> double& { return o.cluster_tolerance_m; }),
      Field<O>("min_cluster_points", 1, 1e8,
               "smallest Euclidean cluster, working points",
               [](O& o) -> int& { return o.min_cluster_points; }),
      Field<O>("max_cluster_points", 1, 1e9,
               "largest Euclidean cluster, working points",
               [](O& o) -> int& { return o.max_cluster_points; }),
      Field<O>("min_cluster_pixels", 1, 1e8,
               "smaller clusters are dropped, colour pixels",
               [](O& o) -> int& { return o.min_cluster_pixels; }),
  };
  return *table;
}

// A voxel-grid downsampling that remembers, for every input point, the voxel
// (working point) it went to.
struct Voxelized {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  std::vector<int> voxel_of;  // per input point
};

Voxelized Voxelize(const std::vector<Eigen::Vector3f>& pts, double leaf) {
  Voxelized v;
  v.voxel_of.resize(pts.size());
  if (leaf <= 0.0) {
    v.cloud->points.reserve(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      v.cloud->points.emplace_back(pts[i].x(), pts[i].y(), pts[i].z());
      v.voxel_of[i] = static_cast<int>(i);
    }
  } else {
    const float inv = static_cast<float>(1.0 / leaf);
    planes_internal::KeyIndex index(pts.size() / 8 + 16);
    std::vector<Eigen::Vector3d> sums;
    std::vector<int> counts;
    uint64_t last_key = ~uint64_t{0};
    int last = -1;
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3f& p = pts[i];
      const uint64_t key = planes_internal::CellKey(
          static_cast<int64_t>(std::floor(p.x() * inv)),
          static_cast<int64_t>(std::floor(p.y() * inv)),
          static_cast<int64_t>(std::floor(p.z() * inv)));
      if (key != last_key) {
        last = index.FindOrInsert(key);
        if (last == static_cast<int>(sums.size())) {
          sums.emplace_back(Eigen::Vector3d::Zero());
          counts.push_back(0);
        }
        last_key = key;
      }
      sums[last] += p.cast<double>();
      ++counts[last];
      v.voxel_of[i] = last;
    }
    v.cloud->points.reserve(sums.size());
    for (size_t k = 0; k < sums.size(); ++k) {
      const Eigen::Vector3d m = sums[k] / counts[k];
      v.cloud->points.emplace_back(static_cast<float>(m.x()),
                                   static_cast<float>(m.y()),
                                   static_cast<float>(m.z()));
    }
  }
  v.cloud->width = static_cast<uint32_t>(v.cloud->points.size());
  v.cloud->height = 1;
  v.cloud->is_dense = true;
  return v;
}

struct Candidate {
  Eigen::Vector4f plane;
  std::vector<int> inliers;  // working points
  std::vector<int> prism;    // working points above its hull
  bool has_prism = false;    // a support candidate (roughly horizontal)
  pcl::ModelCoefficients::Ptr coefficients;
};

}  // namespace

absl::Status Validate(const TabletopOptions& options) {
  if (absl::Status s =
          planes_internal::ValidateFields(Table(), options, "TabletopOptions.");
      !s.ok())
    return s;
  if (!(options.prism_max_height_m > options.prism_min_height_m)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "TabletopOptions.prism_max_height_m: ", options.prism_max_height_m,
        " must exceed prism_min_height_m (", options.prism_min_height_m, ")"));
  }
  if (options.max_cluster_points < options.min_cluster_points) {
    return absl::InvalidArgumentError(absl::StrCat(
        "TabletopOptions.max_cluster_points: ", options.max_cluster_points,
        " is below min_cluster_points (", options.min_cluster_points, ")"));
  }
  return absl::OkStatus();
}

absl::Status SetTabletopOption(TabletopOptions& options, std::string_view name,
                               double value) {
  return planes_internal::SetField(Table(), options, name, value,
                                   "TabletopOptions.");
}

std::vector<OptionInfo> ListTabletopOptions() {
  return planes_internal::ListFields(Table());
}

absl::StatusOr<PlaneSegmentation> SegmentTabletop(
    const RgbdFrame& frame, const TabletopOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  PlaneSegmentation result;
  planes_internal::StageTimer timer(result.timings);
  absl::StatusOr<ColorPoints> aligned =
      planes_internal::ColorAlignedPoints(frame, /*upsample=*/false, 0.05f);
  if (!aligned.ok()) return aligned.status();
  const ColorPoints& cp = *aligned;
  const int n = static_cast<int>(cp.points.size());
  timer.Lap("range_to_color");

  const Voxelized work = Voxelize(cp.points, options.leaf_size_m);
  const int m = static_cast<int>(work.cloud->size());
  timer.Lap("voxel_grid");
  const double ransac_tests = static_cast<double>(m) *
                              options.ransac_max_iterations *
                              options.candidate_planes;
  if (ransac_tests > kMaxRansacTests) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "tabletop.ransac_max_iterations: ", options.ransac_max_iterations,
        " hypotheses x ", m, " working points x ", options.candidate_planes,
        " candidate planes are ", ransac_tests,
        " point tests, over the limit of ", kMaxRansacTests,
        "; use fewer iterations or a larger leaf_size_m"));
  }

  std::vector<Candidate> candidates;
  std::vector<int> labels_work(m, -1);
  int cluster_count = 0;
  int support = -1;
  try {
    // RANSAC planes, each with the prism above its convex hull.
    pcl::PointIndices::Ptr remaining(new pcl::PointIndices);
    remaining->indices.resize(m);
    for (int i = 0; i < m; ++i) remaining->indices[i] = i;
    for (int c = 0; c < options.candidate_planes; ++c) {
      if (absl::Status s = CheckCancel("ransac_hull_prism"); !s.ok()) return s;
      if (static_cast<int>(remaining->indices.size()) <
          options.min_plane_points)
        break;
      pcl::SACSegmentation<pcl::PointXYZ> sac;
      sac.setOptimizeCoefficients(true);
      sac.setModelType(pcl::SACMODEL_PLANE);
      sac.setMethodType(pcl::SAC_RANSAC);
      sac.setDistanceThreshold(options.ransac_distance_m);
      sac.setMaxIterations(options.ransac_max_iterations);
      sac.setInputCloud(work.cloud);
      sac.setIndices(remaining);
      pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
      pcl::ModelCoefficients::Ptr coefficients(new pcl::ModelCoefficients);
      sac.segment(*inliers, *coefficients);
      if (static_cast<int>(inliers->indices.size()) <
              options.min_plane_points ||
          coefficients->values.size() != 4) {
        break;
      }
      Candidate cand;
      cand.plane << coefficients->values[0], coefficients->values[1],
          coefficients->values[2], coefficients->values[3];
      cand.plane /= cand.plane.head<3>().norm();
      if (cand.plane[3] < 0.0f) cand.plane = -cand.plane;
      cand.inliers = inliers->indices;
      cand.coefficients = coefficients;
      // The next RANSAC runs on what this plane left.
      std::vector<char> is_inlier(m, 0);
      for (int i : cand.inliers) is_inlier[i] = 1;
      std::vector<int> rest;
      for (int i : remaining->indices) {
        if (!is_inlier[i]) rest.push_back(i);
      }
      remaining->indices = std::move(rest);
      candidates.push_back(std::move(cand));
    }
    // Hull and prism of each roughly horizontal candidate (of every candidate
    // when none is).
    const double cos_tilt =
        std::cos(options.support_max_tilt_deg * std::numbers::pi / 180.0);
    bool any_flat = false;
    for (const Candidate& cand : candidates) {
      any_flat |= -cand.plane.y() >= cos_tilt;
    }
    for (Candidate& cand : candidates) {
      if (any_flat && -cand.plane.y() < cos_tilt) continue;
      pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
      inliers->indices = cand.inliers;
      pcl::PointCloud<pcl::PointXYZ>::Ptr projected(
          new pcl::PointCloud<pcl::PointXYZ>);
      pcl::ProjectInliers<pcl::PointXYZ> project;
      project.setModelType(pcl::SACMODEL_PLANE);
      project.setInputCloud(work.cloud);
      project.setIndices(inliers);
      project.setModelCoefficients(cand.coefficients);
      project.filter(*projected);
      pcl::PointCloud<pcl::PointXYZ>::Ptr hull(
          new pcl::PointCloud<pcl::PointXYZ>);
      pcl::ConvexHull<pcl::PointXYZ> chull;
      chull.setInputCloud(projected);
      chull.setDimension(2);
      chull.reconstruct(*hull);
      if (hull->size() < 3) continue;
      pcl::ExtractPolygonalPrismData<pcl::PointXYZ> prism;
      prism.setInputCloud(work.cloud);
      prism.setInputPlanarHull(hull);
      prism.setHeightLimits(options.prism_min_height_m,
                            options.prism_max_height_m);
      pcl::PointIndices above;
      prism.segment(above);
      cand.prism = std::move(above.indices);
      cand.has_prism = true;
    }
    timer.Lap("ransac_hull_prism");

    // The support: of the candidates with a prism and at least a quarter of
    // the largest one's inliers (a box top is far smaller than the table), the
    // one with the most points in its prism.
    size_t largest = 0;
    for (const Candidate& cand : candidates) {
      if (cand.has_prism) largest = std::max(largest, cand.inliers.size());
    }
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (!candidates[c].has_prism ||
          4 * candidates[c].inliers.size() < largest) {
        continue;
      }
      if (support < 0 ||
          candidates[c].prism.size() > candidates[support].prism.size()) {
        support = static_cast<int>(c);
      }
    }
    if (support >= 0 && !candidates[support].prism.empty()) {
      pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(
          new pcl::search::KdTree<pcl::PointXYZ>);
      tree->setInputCloud(work.cloud, std::make_shared<const pcl::Indices>(
                                          candidates[support].prism));
      std::vector<pcl::PointIndices> clusters;
      if (absl::Status s = ExtractEuclideanClusters(
              *work.cloud, candidates[support].prism, *tree,
              options.cluster_tolerance_m, options.min_cluster_points,
              options.max_cluster_points, clusters);
          !s.ok()) {
        return s;
      }
      for (const pcl::PointIndices& cl : clusters) {
        for (int i : cl.indices) labels_work[i] = cluster_count;
        ++cluster_count;
      }
    }
    timer.Lap("euclidean_clusters");
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("tabletop: PCL failed: ", e.what()));
  }

  // Full-resolution points take their voxel's cluster; planes report
  // full-resolution inliers.
  std::vector<int> point_labels(n, -1);
  for (int i = 0; i < n; ++i) point_labels[i] = labels_work[work.voxel_of[i]];
  std::vector<int> order;
  if (support >= 0) order.push_back(support);
  for (int c = 0; c < static_cast<int>(candidates.size()); ++c) {
    if (c != support) order.push_back(c);
  }
  for (int c : order) {
    std::vector<char> in(m, 0);
    for (int i : candidates[c].inliers) in[i] = 1;
    std::vector<int> full;
    for (int i = 0; i < n; ++i) {
      if (in[work.voxel_of[i]]) full.push_back(i);
    }
    Plane plane;
    plane.coefficients = candidates[c].plane;
    plane.inlier_count = static_cast<int>(full.size());
    plane.role = c == support ? PlaneRole::kSupport : PlaneRole::kBackground;
    plane.outline = planes_internal::PixelOutline(cp, full);
    result.planes.push_back(std::move(plane));
  }
  std::vector<std::vector<std::pair<std::string, double>>> extra(cluster_count);
  if (support >= 0) {
    const Eigen::Vector4f& pl = candidates[support].plane;
    std::vector<double> sum(cluster_count, 0.0);
    std::vector<int> count(cluster_count, 0);
    for (int i = 0; i < n; ++i) {
      if (point_labels[i] < 0) continue;
      sum[point_labels[i]] += pl.head<3>().dot(cp.points[i]) + pl[3];
      ++count[point_labels[i]];
    }
    for (int c = 0; c < cluster_count; ++c)
      extra[c] = {{"mean_height_m", count[c] ? sum[c] / count[c] : 0.0}};
  }
  result.clusters = planes_internal::RankedStructures(
      cp, point_labels, cluster_count, options.min_cluster_pixels,
      Modality::kTabletop, extra, result.labels);
  timer.Lap("clusters");
  return result;
}

}  // namespace discern::planes
