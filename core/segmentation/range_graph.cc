#include "core/segmentation/range_graph.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/segmentation/parallel.h"
#include "pcl/kdtree/kdtree_flann.h"
#include "pcl/point_cloud.h"
#include "pcl/point_types.h"

namespace discern::segmentation {
namespace {

// Features and normal from accumulated first and second moments of n points.
bool FeaturesFromMoments(const Eigen::Vector3d& sum,
                         const Eigen::Matrix3d& sum_sq, int n,
                         Eigen::Vector3f* f, Eigen::Vector3f* normal,
                         const Eigen::Vector3f& towards) {
  if (n < 3) return false;
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Matrix3d cov = sum_sq / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(cov);
  const Eigen::Vector3d ev = solver.eigenvalues();  // ascending
  const double l1 = std::max(ev(2), 0.0), l2 = std::max(ev(1), 0.0),
               l3 = std::max(ev(0), 0.0);
  if (!(l1 > 0.0)) {
    *f = {0.0f, 0.0f, 1.0f};
    *normal = {0.0f, 0.0f, 0.0f};
    return true;
  }
  *f = Eigen::Vector3f(static_cast<float>((l1 - l2) / l1),
                       static_cast<float>((l2 - l3) / l1),
                       static_cast<float>(l3 / l1));
  Eigen::Vector3f nrm = solver.eigenvectors().col(0).cast<float>();
  if (nrm.dot(towards) < 0.0f) nrm = -nrm;
  *normal = nrm;
  return true;
}

}  // namespace

absl::Status Validate(const RangeGraphOptions& o) {
  if (o.max_neighbors < 3 || o.max_neighbors > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_neighbors: must be in [3, 64], got ", o.max_neighbors));
  }
  if (o.window_radius_cells < 1 || o.window_radius_cells > 5) {
    return absl::InvalidArgumentError(absl::StrCat(
        "window_radius_cells: must be in [1, 5], got ", o.window_radius_cells));
  }
  if (!(o.max_relative_jump > 0.0f && o.max_relative_jump <= 1.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_relative_jump: must be in (0, 1], got ", o.max_relative_jump));
  }
  if (!(o.normal_weight >= 0.0f && o.normal_weight <= 100.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "normal_weight: must be in [0, 100], got ", o.normal_weight));
  }
  if (!(o.concavity_weight >= 0.0f && o.concavity_weight <= 1000.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "concavity_weight: must be in [0, 1000], got ", o.concavity_weight));
  }
  if (!(o.feature_scale > 0.0f && o.feature_scale <= 1000.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "feature_scale: must be in (0, 1000], got ", o.feature_scale));
  }
  if (!(o.weight_quantum > 0.0f && o.weight_quantum <= 1.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "weight_quantum: must be in (0, 1], got ", o.weight_quantum));
  }
  if (o.knn_edges < 1 || o.knn_edges > 32) {
    return absl::InvalidArgumentError(
        absl::StrCat("knn_edges: must be in [1, 32], got ", o.knn_edges));
  }
  if (o.num_threads < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_threads: must be >= 0, got ", o.num_threads));
  }
  return absl::OkStatus();
}

bool EigenFeaturesOf(const std::vector<Eigen::Vector3f>& points,
                     Eigen::Vector3f* features, Eigen::Vector3f* normal) {
  if (points.size() < 3) return false;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>();
    sum += d;
    sq += d * d.transpose();
  }
  const Eigen::Vector3f towards = -(sum / points.size()).cast<float>();
  return FeaturesFromMoments(sum, sq, static_cast<int>(points.size()), features,
                             normal, towards);
}

absl::StatusOr<RangeGraph> BuildRangeGraph(const PointCloud& cloud,
                                           const RangeGraphOptions& o) {
  if (absl::Status s = Validate(o); !s.ok()) return s;
  if (absl::Status s = Validate(cloud); !s.ok()) return s;
  const int n = static_cast<int>(cloud.size());
  RangeGraph out;
  out.features.assign(n, Eigen::Vector3f::Zero());
  out.normals.assign(n, Eigen::Vector3f::Zero());
  std::vector<uint8_t> active(n, 0);
  auto jump_ok = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& q) {
    return std::abs(p.z() - q.z()) <=
           o.max_relative_jump * std::min(p.z(), q.z());
  };
  auto weight = [&](int i, int j) {
    float w = o.feature_scale * (out.features[i] - out.features[j]).norm();
    const float bend = 1.0f - std::abs(out.normals[i].dot(out.normals[j]));
    if (o.normal_weight > 0.0f) w += o.normal_weight * bend;
    // LCCP's convexity test: the connection is concave when the normals
    // (towards the sensor) turn towards each other, (n_i - n_j).(p_i - p_j) <
    // 0.
    if (o.concavity_weight > 0.0f &&
        (out.normals[i] - out.normals[j])
                .dot(cloud.points[i] - cloud.points[j]) < 0.0f) {
      w += o.concavity_weight * bend;
    }
    return QuantiseWeight(w, o.weight_quantum);
  };
  std::vector<GraphEdge> edges;

  if (cloud.IsOrganized()) {
    const int w = cloud.width, h = cloud.height, r = o.window_radius_cells;
    // Grid entries hold a vertex number (4x4 tiles, partial tiles padded) in
    // 30 bits, as BuildImageGraph's.
    if ((static_cast<int64_t>(w) + 15) * (h + 15) >= (int64_t{1} << 30)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "cloud: organized ", w, "x", h, " is too large (2^30 points)"));
    }
    // Rows are independent: each writes only its own points' features.
    // Candidates are visited in ForEachGridNeighbor's order (rows, then
    // columns, the point itself included) into a fixed buffer, the nearest
    // max_neighbors chosen by the same nth_element, and the moments summed in
    // the same order with the six distinct products only (the second-moment
    // matrix is symmetric), so the features are exactly those of the plain
    // formulation.
    // A candidate is the key (bits of its squared distance << 32) | slot, its
    // place in the visiting order: squared distances are finite and >= +0,
    // whose IEEE bits order like the values, and slots ascend with the point
    // index (the window is visited in raster order), so these keys compare
    // exactly as the (distance, index) pairs did and nth_element makes the same
    // moves, on 8-byte integers. The slot finds the candidate's offset from p,
    // kept from the distance computation, in a small local array.
    constexpr int kMaxWindow = 11 * 11;  // window_radius_cells <= 5
    std::vector<uint8_t> valid(n);
    for (int i = 0; i < n; ++i) valid[i] = IsValidPoint(cloud.points[i]);
    ParallelFor(h, o.num_threads, [&](int y) {
      if (CancelRequested()) return;  // as the unorganized branch
      uint64_t cand[kMaxWindow];
      Eigen::Vector3f offset[kMaxWindow];
      const int y0 = std::max(0, y - r), y1 = std::min(h - 1, y + r);
      for (int x = 0; x < w; ++x) {
        const int i = y * w + x;
        const Eigen::Vector3f p = cloud.points[i];
        if (!valid[i] || p.z() <= 0.0f) continue;
        const int x0 = std::max(0, x - r), x1 = std::min(w - 1, x + r);
        const float jump = o.max_relative_jump;
        int nc = 0;
        for (int ny = y0; ny <= y1; ++ny) {
          const Eigen::Vector3f* row = cloud.points.data() + ny * w;
          const uint8_t* row_valid = valid.data() + ny * w;
          for (int nx = x0; nx <= x1; ++nx) {
            const Eigen::Vector3f& q = row[nx];
            if (!row_valid[nx]) continue;
            if (!(std::abs(p.z() - q.z()) <= jump * std::min(p.z(), q.z())))
              continue;
            const Eigen::Vector3f d = q - p;
            const float d2 = d.squaredNorm();
            uint32_t bits;
            std::memcpy(&bits, &d2, sizeof(bits));
            offset[nc] = d;
            cand[nc] =
                (static_cast<uint64_t>(bits) << 32) | static_cast<uint32_t>(nc);
            ++nc;
          }
        }
        if (nc > o.max_neighbors) {
          std::nth_element(cand, cand + o.max_neighbors, cand + nc);
          nc = o.max_neighbors;
        }
        double s0 = 0, s1 = 0, s2 = 0;
        double q00 = 0, q01 = 0, q02 = 0, q11 = 0, q12 = 0, q22 = 0;
        for (int c = 0; c < nc; ++c) {
          // Centre on p for numerical stability; features are translation
          // invariant.
          const Eigen::Vector3f& df = offset[static_cast<uint32_t>(cand[c])];
          const double d0 = df.x(), d1 = df.y(), d2 = df.z();
          s0 += d0;
          s1 += d1;
          s2 += d2;
          q00 += d0 * d0;
          q01 += d0 * d1;
          q02 += d0 * d2;
          q11 += d1 * d1;
          q12 += d1 * d2;
          q22 += d2 * d2;
        }
        const Eigen::Vector3d sum(s0, s1, s2);
        Eigen::Matrix3d sq;
        sq << q00, q01, q02, q01, q11, q12, q02, q12, q22;
        if (FeaturesFromMoments(sum, sq, nc, &out.features[i], &out.normals[i],
                                -p)) {
          active[i] = 1;
        }
      }
    });
    // The edges in grid form (BuildImageGraph's): one weight per point and
    // direction, bands of rows in parallel (features are final now), then the
    // stable counting sort, so the sequence is that of one raster-order loop
    // over the points and the directions right, down, down-right, down-left.
    // Several bands per thread even out rows of different cost; the graph is
    // the same for any band and thread count. Each band has a histogram as
    // long as the largest weight, which the options bound (features lie in
    // [0, 1]^3, so their distance is at most sqrt(3); the bend terms at most
    // their weights): the bands are capped so that the histograms take at
    // most 2^24 bins (64 MB) whatever the options and the thread count.
    const int dx[4] = {1, 0, 1, -1}, dy[4] = {0, 1, 1, 1};
    std::vector<uint32_t> slots(static_cast<size_t>(n) * 4);
    const double max_weight =
        o.feature_scale * std::sqrt(3.0) + o.normal_weight + o.concavity_weight;
    const int64_t max_bins = static_cast<int64_t>(
        std::min<double>(max_weight / o.weight_quantum + 2.0, (1 << 24) + 2.0));
    const int64_t bands_wanted = std::min<int64_t>(
        {h, 4 * int64_t{ResolveThreadCount(o.num_threads)},
         std::max<int64_t>(1, (int64_t{1} << 24) / max_bins)});
    std::vector<std::vector<uint32_t>> counts(
        static_cast<size_t>(bands_wanted));
    const int bands = static_cast<int>(counts.size());
    ParallelFor(bands, o.num_threads, [&](int b) {
      std::vector<uint32_t>& count = counts[b];
      count.clear();
      for (int y = GridBandRow(h, b, bands); y < GridBandRow(h, b + 1, bands);
           ++y) {
        for (int x = 0; x < w; ++x) {
          const int i = y * w + x;
          uint32_t* slot = slots.data() + static_cast<size_t>(i) * 4;
          for (int e = 0; e < 4; ++e) {
            slot[e] = kNoGridEdge;
            if (!active[i]) continue;
            const int nx = x + dx[e], ny = y + dy[e];
            if (nx < 0 || nx >= w || ny >= h) continue;
            const int j = ny * w + nx;
            if (!active[j] || !jump_ok(cloud.points[i], cloud.points[j]))
              continue;
            const uint32_t wq = weight(i, j);
            slot[e] = wq;
            if (wq >= count.size())
              count.resize(static_cast<size_t>(wq) + 1, 0);
            ++count[wq];
          }
        }
      }
    });
    out.graph.num_vertices = n;
    out.graph.weight_quantum = o.weight_quantum;
    out.graph.active = std::move(active);
    out.graph.grid = SortGridSlots(w, h, slots.data(), counts, o.num_threads);
    return out;
  } else {
    // Exact duplicates (merged scans, a degenerate cloud) enter the kd-tree
    // once: FLANN cannot split equal points, so N equal points would make
    // every query visit all of them, O(N^2). A duplicate takes the features of
    // its first occurrence and an edge to it.
    std::vector<int> first(n, -1);  // first occurrence of a duplicate
    {
      std::vector<int> sorted;
      for (int i = 0; i < n; ++i)
        if (IsValidPoint(cloud.points[i])) sorted.push_back(i);
      auto bits = [&](int i) {
        std::array<uint32_t, 3> b;
        std::memcpy(b.data(), cloud.points[i].data(), sizeof(b));
        return b;
      };
      std::sort(sorted.begin(), sorted.end(), [&](int a, int b) {
        const auto ba = bits(a), bb = bits(b);
        return ba != bb ? ba < bb : a < b;
      });
      for (size_t k = 1; k < sorted.size(); ++k) {
        if (bits(sorted[k]) == bits(sorted[k - 1])) {
          const int f = first[sorted[k - 1]];
          first[sorted[k]] = f >= 0 ? f : sorted[k - 1];
        }
      }
    }
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<int> ids;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      if (!IsValidPoint(p) || first[i] >= 0) continue;
      pc->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      ids.push_back(i);
    }
    const int m = static_cast<int>(ids.size());
    std::vector<std::vector<int>> nbrs(m);
    if (m >= 3) {
      pcl::KdTreeFLANN<pcl::PointXYZ> tree;
      tree.setInputCloud(pc);
      const int kq = std::min(m, std::max(o.max_neighbors, o.knn_edges + 1));
      ParallelFor(m, o.num_threads, [&](int a) {
        // A cancelled analysis skips the rest (inactive points, no edges);
        // the caller's CheckCancel reports it.
        if (CancelRequested()) return;
        std::vector<int> idx;
        std::vector<float> d2;
        tree.nearestKSearch((*pc)[a], kq, idx, d2);
        const Eigen::Vector3f& p = cloud.points[ids[a]];
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
        int count = 0;
        for (size_t t = 0; t < idx.size() && count < o.max_neighbors;
             ++t, ++count) {
          const Eigen::Vector3d d =
              (cloud.points[ids[idx[t]]] - p).cast<double>();
          sum += d;
          sq += d * d.transpose();
        }
        const int i = ids[a];
        if (FeaturesFromMoments(sum, sq, count, &out.features[i],
                                &out.normals[i], -p))
          active[i] = 1;
        for (size_t t = 0;
             t < idx.size() && static_cast<int>(nbrs[a].size()) < o.knn_edges;
             ++t) {
          if (idx[t] != a) nbrs[a].push_back(idx[t]);
        }
      });
    }
    for (int a = 0; a < m; ++a) {
      const int i = ids[a];
      if (!active[i]) continue;
      for (int b : nbrs[a]) {
        const int j = ids[b];
        // Each undirected pair once: from the lower index, or from the higher
        // when the lower does not list it.
        if (!active[j]) continue;
        const bool mutual =
            std::find(nbrs[b].begin(), nbrs[b].end(), a) != nbrs[b].end();
        if (mutual && j < i) continue;
        edges.push_back(
            {static_cast<uint32_t>(i), static_cast<uint32_t>(j), weight(i, j)});
      }
    }
    for (int i = 0; i < n; ++i) {
      const int f = first[i];
      if (f < 0) continue;
      out.features[i] = out.features[f];
      out.normals[i] = out.normals[f];
      active[i] = active[f];
      if (active[i])
        edges.push_back(
            {static_cast<uint32_t>(f), static_cast<uint32_t>(i), weight(f, i)});
    }
  }
  out.graph =
      SortEdges(n, std::move(edges), o.weight_quantum, std::move(active));
  return out;
}

}  // namespace discern::segmentation
