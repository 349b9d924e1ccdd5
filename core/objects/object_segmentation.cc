// File: core/objects/object_segmentation.cc

#include "core/objects/object_segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <utility>

#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/common/parallel.h"
#include "core/common/status_macros.h"
#include "core/geometry/range_projection.h"
#include "core/segmentation/graph_segmentation.h"
#include "opencv2/imgproc.hpp"

namespace discern::objects {
namespace {

// ---------------------------------------------------------------------------
// Options by name.

struct Field {
  const char* name;
  double min_value;
  double max_value;
  bool integer;
  const char* doc;
  double ObjectOptions::*real = nullptr;
  int ObjectOptions::*whole = nullptr;
};

const std::vector<Field>& Fields() {
  static const std::vector<Field>* fields = new std::vector<Field>{
      {"cell_px", 1, 8, true,
       "colour pixels a side of the cell the geometry is read on", nullptr,
       &ObjectOptions::cell_px},
      {"ransac_iterations", 1, 5000, true, "support plane RANSAC hypotheses",
       nullptr, &ObjectOptions::ransac_iterations},
      {"ransac_distance_m", 0.001, 0.1, false,
       "support plane RANSAC inlier distance, metres",
       &ObjectOptions::ransac_distance_m},
      {"candidate_planes", 1, 5, true, "support plane candidates", nullptr,
       &ObjectOptions::candidate_planes},
      {"support_max_tilt_deg", 0, 180, false,
       "support normal within this of the camera's up (-y), degrees",
       &ObjectOptions::support_max_tilt_deg},
      {"support_distance_m", 0.001, 0.1, false,
       "a point within this of the support plane is on it, metres",
       &ObjectOptions::support_distance_m},
      {"above_min_m", 0.0, 0.2, false,
       "a point this far over the support (inside its footprint) is above it, "
       "metres",
       &ObjectOptions::above_min_m},
      {"max_height_m", 0.01, 5.0, false,
       "points higher over the support are not above it, metres",
       &ObjectOptions::max_height_m},
      {"support_min_share", 0.0, 1.0, false,
       "SUPPORT: least share of a structure's points on the support",
       &ObjectOptions::support_min_share},
      {"object_min_above", 0.0, 1.0, false,
       "OBJECT: least share of a structure's points above the support",
       &ObjectOptions::object_min_above},
      {"object_max_extent_m", 0.01, 10.0, false,
       "OBJECT: longest 3D side at most, metres",
       &ObjectOptions::object_max_extent_m},
      {"background_min_share", 0.0, 1.0, false,
       "BACKGROUND: least share of points below or outside the support",
       &ObjectOptions::background_min_share},
      {"background_min_extent_m", 0.01, 100.0, false,
       "BACKGROUND: structures longer than this, metres",
       &ObjectOptions::background_min_extent_m},
      {"min_depth_share", 0.0, 1.0, false,
       "structures with less of their cells holding a point are UNKNOWN",
       &ObjectOptions::min_depth_share},
      {"segment_min_above", 0.0, 1.0, false,
       "a scene segment is an object part with this share above the support",
       &ObjectOptions::segment_min_above},
      {"max_relative_jump", 0.001, 1.0, false,
       "neighbouring cells are continuous within this fraction of the depth",
       &ObjectOptions::max_relative_jump},
      {"min_contact_cells", 1, 10000, true,
       "continuous neighbour pairs two parts need to be joined", nullptr,
       &ObjectOptions::min_contact_cells},
      {"probe_cells", 1, 32, true,
       "cells inside each part where the convexity is read", nullptr,
       &ObjectOptions::probe_cells},
      {"min_convexity", -2.0, 2.0, false,
       "parts are joined at a mean convexity of at least this (0 = flat)",
       &ObjectOptions::min_convexity},
      {"split_jump", 0, 1, false,
       "a part's cells are cut into pieces where neighbours' depths differ by "
       "more than this fraction of the depth (0: never)",
       &ObjectOptions::split_jump},
      {"fragment_max_pixels", 0, 1000000, true,
       "smaller parts join their best-connected neighbour", nullptr,
       &ObjectOptions::fragment_max_pixels},
      {"min_object_pixels", 1, 1000000, true, "smaller objects are dropped",
       nullptr, &ObjectOptions::min_object_pixels},
      {"footprint_margin_m", 0.0, 0.5, false,
       "above the support means this far inside its footprint, metres",
       &ObjectOptions::footprint_margin_m},
      {"num_threads", 0, 256, true,
       "threads for the roles (0 = all hardware threads; results identical)",
       nullptr, &ObjectOptions::num_threads},
      {"flat_normal_deg", 0, 90, false,
       "a point of a support's footprint has its normal within this of the "
       "support's, degrees",
       &ObjectOptions::flat_normal_deg},
      {"second_support", 0, 1, true,
       "1: objects also stand on a second surface parallel to the support",
       nullptr, &ObjectOptions::second_support},
      {"support_band_cells", 0, 8, true,
       "rings of cells on the support next to a part's cells above it that "
       "its object keeps",
       nullptr, &ObjectOptions::support_band_cells},
      {"color_split_k", 0, 100000, false,
       "a part's pieces are also cut along chromaticity regions (graph "
       "segmentation of its cells, this threshold; 0: never; needs "
       "split_jump > 0 and a colour image)",
       &ObjectOptions::color_split_k},
      {"keep_no_depth", 0, 2, true,
       "a part's pixels without depth in its object: 0 none, 1 holes, 2 all",
       nullptr, &ObjectOptions::keep_no_depth},
  };
  return *fields;
}

double Get(const Field& f, const ObjectOptions& o) {
  return f.real != nullptr ? o.*f.real : static_cast<double>(o.*f.whole);
}

absl::Status Check(const Field& f, double value) {
  if (!std::isfinite(value) || value < f.min_value || value > f.max_value) {
    return absl::InvalidArgumentError(
        absl::StrCat("objects.", f.name, ": ", value, " is outside [",
                     f.min_value, ", ", f.max_value, "] (", f.doc, ")"));
  }
  if (f.integer && value != std::floor(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("objects.", f.name, ": ", value, " is not an integer"));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// The geometry grid.

enum CellClass : uint8_t { kNoDepth, kOn, kAbove, kBelow, kOutside };

struct Grid {
  int width = 0;                       // cells
  int height = 0;                      // cells
  int cell = 1;                        // colour pixels a side
  std::vector<Eigen::Vector3f> point;  // nearest point per cell, NaN none
  std::vector<float> h;                // height over the support
  std::vector<uint8_t> cls;            // CellClass
  std::vector<int32_t> seg;            // scene segment at the cell's centre

  int Index(int x, int y) const { return y * width + x; }
  bool Valid(int i) const { return IsValidPoint(point[i]); }
};

// The grid of a frame's range data. Each point read is moved into the colour
// camera and projected in bands on the worker threads (the divisions of back-
// and forward projection are most of the cost); the nearest point per cell is
// then kept in one pass in reading order, so the grid is the same for any
// thread count.
absl::StatusOr<Grid> BuildGrid(const RgbdFrame& frame, int cell,
                               int num_threads) {
  Grid g;
  g.cell = cell;
  g.width = (frame.color.cols + cell - 1) / cell;
  g.height = (frame.color.rows + cell - 1) / cell;
  const size_t n = static_cast<size_t>(g.width) * g.height;
  g.point.assign(n, InvalidPoint());
  const Eigen::Isometry3f to_color = frame.range_to_color.cast<float>();
  const bool distorted = frame.color_intrinsics.HasDistortion();
  // The cell of each pixel column and row, looked up rather than divided
  // for every point.
  std::vector<int> col_cell(static_cast<size_t>(g.width) * cell);
  std::vector<int> row_cell(static_cast<size_t>(g.height) * cell);
  for (size_t i = 0; i < col_cell.size(); ++i) col_cell[i] = i / cell;
  for (size_t i = 0; i < row_cell.size(); ++i) row_cell[i] = i / cell;
  const float u_end = static_cast<float>(col_cell.size());
  const float v_end = static_cast<float>(row_cell.size());
  // The cell a point falls in (-1: none), and the point in the colour frame.
  auto place = [&](const Eigen::Vector3f& raw, Eigen::Vector3f& p) {
    if (!IsValidPoint(raw)) return -1;
    p = to_color * raw;
    const Eigen::Vector2f uv =
        geometry::ProjectPoint(p, frame.color_intrinsics, distorted);
    // Inside the cells (false for NaN too).
    if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() < u_end && uv.y() < v_end))
      return -1;
    return g.Index(col_cell[static_cast<int>(uv.x())],
                   row_cell[static_cast<int>(uv.y())]);
  };
  // `rows` x `cols` reads, read(y, x, p) giving the cell of the read at
  // (y, x) and its point: projected in bands, then kept in reading order.
  auto fill = [&](int rows, int cols, auto&& read) {
    const size_t reads = static_cast<size_t>(rows) * cols;
    std::vector<int> cell_of(reads);
    std::vector<Eigen::Vector3f> placed(reads);
    constexpr int kBands = 8;
    ParallelFor(rows > 0 ? kBands : 0, num_threads, [&](int band) {
      for (int y = band * rows / kBands; y < (band + 1) * rows / kBands; ++y) {
        const size_t base = static_cast<size_t>(y) * cols;
        for (int x = 0; x < cols; ++x)
          cell_of[base + x] = read(y, x, placed[base + x]);
      }
    });
    for (size_t j = 0; j < reads; ++j) {
      if (cell_of[j] < 0) continue;
      const Eigen::Vector3f& p = placed[j];
      Eigen::Vector3f& slot = g.point[cell_of[j]];
      if (!IsValidPoint(slot) || p.z() < slot.z()) slot = p;
    }
  };
  // Range data denser than the grid is read with a stride (one point per
  // cell is all the grid keeps).
  if (frame.range_kind == RangeKind::kDepthImage &&
      !frame.range_intrinsics.HasDistortion()) {
    // Only the pixels read are back-projected.
    const CameraIntrinsics& k = frame.range_intrinsics;
    const int sx = std::max(1, frame.depth.cols / g.width);
    const int sy = std::max(1, frame.depth.rows / g.height);
    fill((frame.depth.rows + sy - 1) / sy, (frame.depth.cols + sx - 1) / sx,
         [&](int y, int x, Eigen::Vector3f& p) {
           const int u = x * sx, v = y * sy;
           const float z = frame.depth.ptr<float>(v)[u];
           if (!(z > 0.0f) || !std::isfinite(z)) return -1;
           return place({static_cast<float>((u - k.cx) * z / k.fx),
                         static_cast<float>((v - k.cy) * z / k.fy), z},
                        p);
         });
    return g;
  }
  PointCloud back_projected;
  if (frame.range_kind == RangeKind::kDepthImage) {
    DISCERN_ASSIGN_OR_RETURN(back_projected,
                             geometry::RangeInSensorFrame(frame));
  }
  const PointCloud& cloud =
      frame.range_kind == RangeKind::kPoints ? frame.points : back_projected;
  // An unorganized cloud is read in rows of kRow points, for the bands.
  constexpr int kRow = 1024;
  const bool organized = cloud.IsOrganized();
  const int sx = organized ? std::max(1, cloud.width / g.width) : 1;
  const int sy = organized ? std::max(1, cloud.height / g.height) : 1;
  const int width = organized ? cloud.width : kRow;
  const int rows = organized
                       ? (cloud.height + sy - 1) / sy
                       : (static_cast<int>(cloud.size()) + kRow - 1) / kRow;
  const int cols = organized ? (cloud.width + sx - 1) / sx : kRow;
  fill(rows, cols, [&](int y, int x, Eigen::Vector3f& p) {
    const size_t i =
        static_cast<size_t>(y) * sy * width + static_cast<size_t>(x) * sx;
    if (i >= cloud.points.size()) return -1;
    return place(cloud.points[i], p);
  });
  return g;
}

// ---------------------------------------------------------------------------
// Support plane.

// The unit normal at a cell from central differences `r` cells apart, towards
// the camera; false where a difference spans a depth jump or a hole.
bool CellNormal(const Grid& g, int x, int y, int r, float jump,
                Eigen::Vector3f& n) {
  if (x - r < 0 || y - r < 0 || x + r >= g.width || y + r >= g.height)
    return false;
  const Eigen::Vector3f& c = g.point[g.Index(x, y)];
  const Eigen::Vector3f& l = g.point[g.Index(x - r, y)];
  const Eigen::Vector3f& rr = g.point[g.Index(x + r, y)];
  const Eigen::Vector3f& u = g.point[g.Index(x, y - r)];
  const Eigen::Vector3f& d = g.point[g.Index(x, y + r)];
  if (!IsValidPoint(c) || !IsValidPoint(l) || !IsValidPoint(rr) ||
      !IsValidPoint(u) || !IsValidPoint(d))
    return false;
  const float lim = jump * c.z() * r;
  if (std::abs(l.z() - c.z()) > lim || std::abs(rr.z() - c.z()) > lim ||
      std::abs(u.z() - c.z()) > lim || std::abs(d.z() - c.z()) > lim)
    return false;
  n = (rr - l).cross(d - u);
  const float norm = n.norm();
  if (!(norm > 1e-12f)) return false;
  n /= norm;
  if (n.dot(c) > 0) n = -n;
  return true;
}

// A small deterministic generator (the same picks on every platform).
struct Lcg {
  uint64_t state = 0x853c49e6748fea9bULL;
  uint32_t Next() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<uint32_t>(state >> 33);
  }
};

bool PlaneThrough(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                  const Eigen::Vector3f& c, Eigen::Vector4f& plane) {
  Eigen::Vector3f n = (b - a).cross(c - a);
  const float norm = n.norm();
  if (!(norm > 1e-9f)) return false;
  n /= norm;
  float d = -n.dot(a);
  if (d < 0) {
    n = -n;
    d = -d;
  }
  // Set by parts: with `plane << n, d` GCC 12 warns of a 16-byte load of the
  // 3-vector n (-Warray-bounds, a false positive).
  plane.head<3>() = n;
  plane[3] = d;
  return true;
}

// The points' mean and the eigen decomposition of their scatter matrix
// (eigenvalues increasing).
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> Scatter(
    const std::vector<Eigen::Vector3f>& pts, Eigen::Vector3d& mean) {
  mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : pts) mean += p.cast<double>();
  mean /= static_cast<double>(std::max<size_t>(1, pts.size()));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : pts) {
    const Eigen::Vector3d q = p.cast<double>() - mean;
    cov += q * q.transpose();
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov);
}

bool FitPlaneLs(const std::vector<Eigen::Vector3f>& pts,
                Eigen::Vector4f& plane) {
  if (pts.size() < 3) return false;
  Eigen::Vector3d mean;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es = Scatter(pts, mean);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  double d = -n.dot(mean);
  if (d < 0) {
    n = -n;
    d = -d;
  }
  plane << n.cast<float>(), static_cast<float>(d);
  return true;
}

// The 2D convex hull of points in the plane's own coordinates.
struct Footprint {
  Eigen::Vector3f origin, u, v;
  std::vector<cv::Point2f> hull;
  std::vector<cv::Point2f> edge;  // hull[i + 1] - hull[i]
  int orientation = 1;            // the hull's: the sign of its area
  cv::Point2f lo, hi;             // the hull's bounding box
  // A box inside the hull, every point of it at least kIn inside every edge.
  static constexpr double kIn = 1e-3;
  bool has_inner = false;
  cv::Point2f in_lo, in_hi;

  void Build(const Eigen::Vector4f& plane,
             const std::vector<Eigen::Vector3f>& inliers) {
    const Eigen::Vector3f n = plane.head<3>();
    origin = -plane[3] * n;
    u = n.unitOrthogonal();
    v = n.cross(u);
    std::vector<cv::Point2f> pts;
    pts.reserve(inliers.size());
    for (const Eigen::Vector3f& p : inliers) pts.push_back(Project(p));
    hull.clear();
    if (pts.size() >= 3) cv::convexHull(pts, hull);
    edge.clear();
    for (size_t i = 0; i < hull.size(); ++i)
      edge.push_back(hull[(i + 1) % hull.size()] - hull[i]);
    double area = 0.0;
    for (size_t i = 0; i < hull.size(); ++i)
      area += static_cast<double>(hull[i].x) * edge[i].y -
              static_cast<double>(hull[i].y) * edge[i].x;
    orientation = area > 0 ? 1 : -1;
    lo = hi = hull.empty() ? cv::Point2f(0, 0) : hull[0];
    for (const cv::Point2f& h : hull) {
      lo = {std::min(lo.x, h.x), std::min(lo.y, h.y)};
      hi = {std::max(hi.x, h.x), std::max(hi.y, h.y)};
    }
    // The largest box of the bounding box's shape about its centre whose
    // corners are 1 mm inside every edge (bisection on its scale; the hull is
    // convex, so the whole box is then inside).
    in_lo = in_hi = (lo + hi) * 0.5f;
    if (hull.size() < 3) return;
    const cv::Point2f mid = in_lo, half = (hi - lo) * 0.5f;
    std::vector<double> min_side(hull.size());  // kIn x the edge's length
    for (size_t i = 0; i < hull.size(); ++i)
      min_side[i] = kIn * std::hypot(edge[i].x, edge[i].y);
    auto inside = [&](const cv::Point2f& q) {
      for (size_t i = 0; i < hull.size(); ++i) {
        const double side = static_cast<double>(q.y - hull[i].y) * edge[i].x -
                            static_cast<double>(q.x - hull[i].x) * edge[i].y;
        if (side * orientation < min_side[i]) return false;
      }
      return true;
    };
    double s_in = 0.0, s_out = 1.0;
    for (int it = 0; it < 10; ++it) {
      const double sc = 0.5 * (s_in + s_out);
      const cv::Point2f a = mid - half * static_cast<float>(sc);
      const cv::Point2f b = mid + half * static_cast<float>(sc);
      const bool ok =
          inside(a) && inside(b) && inside({a.x, b.y}) && inside({b.x, a.y});
      (ok ? s_in : s_out) = sc;
    }
    if (s_in > 0.0) {
      in_lo = mid - half * static_cast<float>(s_in);
      in_hi = mid + half * static_cast<float>(s_in);
      has_inner = true;
    }
  }
  cv::Point2f Project(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f q = p - origin;
    return {q.dot(u), q.dot(v)};
  }
  // Inside the hull by at least `margin` (metres; 0: inside or on it). With
  // no margin, on the inner side of (or on) every edge, each side's cross
  // product computed as cv::pointPolygonTest computes it (float differences,
  // double products), without its per-call overhead.
  bool Contains(const Eigen::Vector3f& p, double margin = 0.0) const {
    if (hull.size() < 3) return false;
    const cv::Point2f q = Project(p);
    if (margin > 0.0) return cv::pointPolygonTest(hull, q, true) >= margin;
    // Two shortcuts that give the edge test's answer: clearly outside the
    // bounding box (by 1 mm, far beyond the rounding of the sides below),
    // and inside the inner box. Without them the support stage takes about
    // 4-5 % longer (objects_bench; the first is most of it on clutter
    // frames, where a second surface's footprint is tested too).
    constexpr float kOut = 1e-3f;
    if (q.x < lo.x - kOut || q.y < lo.y - kOut || q.x > hi.x + kOut ||
        q.y > hi.y + kOut)
      return false;
    if (has_inner && q.x >= in_lo.x && q.y >= in_lo.y && q.x <= in_hi.x &&
        q.y <= in_hi.y)
      return true;
    for (size_t i = 0; i < hull.size(); ++i) {
      const double side = static_cast<double>(q.y - hull[i].y) * edge[i].x -
                          static_cast<double>(q.x - hull[i].x) * edge[i].y;
      if (side * orientation < 0) return false;
    }
    return true;
  }
};

float Height(const Eigen::Vector4f& plane, const Eigen::Vector3f& p) {
  return plane.head<3>().dot(p) + plane[3];
}

struct SupportSearch {
  SupportSurface surface;
  Footprint footprint;
  // A second surface parallel to the support at another height (a shelf, a
  // second table), with its own footprint; objects stand on it too.
  bool second_found = false;
  Eigen::Vector4f second_plane = Eigen::Vector4f::Zero();
  Footprint second_footprint;
};

SupportSearch FindSupport(const Grid& g, const ObjectOptions& o,
                          std::optional<Eigen::Vector4f> hint) {
  SupportSearch out;
  // A fixed, even subsample of the points: RANSAC scores hypotheses on it.
  std::vector<int> valid;
  for (size_t i = 0; i < g.point.size(); ++i)
    if (IsValidPoint(g.point[i])) valid.push_back(static_cast<int>(i));
  if (valid.size() < 50) return out;
  constexpr size_t kSample = 1500;
  std::vector<Eigen::Vector3f> sample;
  std::vector<int> sample_cell;
  const size_t step = std::max<size_t>(1, valid.size() / kSample);
  for (size_t i = 0; i < valid.size(); i += step) {
    sample.push_back(g.point[valid[i]]);
    sample_cell.push_back(valid[i]);
  }
  // A sample point is flat for a plane when its surface normal can be read
  // and is within flat_normal_deg of the plane's; the points of a wall that
  // meet a plane along a line are not.
  const float jump = static_cast<float>(o.max_relative_jump);
  const float cos_flat = static_cast<float>(
      std::cos(o.flat_normal_deg * 3.14159265358979323846 / 180.0));
  std::vector<Eigen::Vector3f> sample_normal(sample.size());
  std::vector<char> has_normal(sample.size(), 0);
  for (size_t i = 0; i < sample.size(); ++i) {
    has_normal[i] =
        CellNormal(g, sample_cell[i] % g.width, sample_cell[i] / g.width, 2,
                   jump, sample_normal[i]);
  }
  auto flat = [&](size_t i, const Eigen::Vector4f& plane) {
    return has_normal[i] &&
           std::abs(sample_normal[i].dot(plane.head<3>())) >= cos_flat;
  };
  // The footprint of a plane: the hull of its flat inliers in the sample.
  auto footprint_of = [&](const Eigen::Vector4f& plane, Footprint& fp) {
    std::vector<Eigen::Vector3f> in;
    for (size_t i = 0; i < sample.size(); ++i)
      if (std::abs(Height(plane, sample[i])) <= o.ransac_distance_m &&
          flat(i, plane))
        in.push_back(sample[i]);
    fp.Build(plane, in);
  };
  const float dist = static_cast<float>(o.ransac_distance_m);
  const float above_min = static_cast<float>(o.above_min_m);
  const float max_h = static_cast<float>(o.max_height_m);
  const float cos_tilt = static_cast<float>(
      std::cos(o.support_max_tilt_deg * 3.14159265358979323846 / 180.0));

  auto inliers_of = [&](const Eigen::Vector4f& plane,
                        const std::vector<Eigen::Vector3f>& pts) {
    std::vector<Eigen::Vector3f> in;
    for (const Eigen::Vector3f& p : pts)
      if (std::abs(Height(plane, p)) <= dist) in.push_back(p);
    return in;
  };

  struct Candidate {
    Eigen::Vector4f plane;
    int inliers = 0;
    Footprint footprint;
    int above = 0;
  };
  std::vector<Candidate> candidates;
  if (hint.has_value()) {
    Candidate c;
    c.plane = *hint;
    candidates.push_back(c);
  } else {
    std::vector<Eigen::Vector3f> remaining = sample;
    Lcg rng;
    for (int k = 0; k < o.candidate_planes && remaining.size() >= 50; ++k) {
      Eigen::Vector4f best = Eigen::Vector4f::Zero();
      int best_count = 0;
      const uint32_t n = static_cast<uint32_t>(remaining.size());
      // Adaptive termination (Hartley & Zisserman, Alg. 4.5): stop once a
      // better plane is unlikely (p = 0.999) given the inlier share so far.
      int needed = o.ransac_iterations;
      // The points' coordinates apart, so that the count below runs on whole
      // SIMD registers; the height is summed in Height's order (Eigen's dot:
      // a x + (b y + c z), then + d), so the counts are Height's.
      std::vector<float> xs(n), ys(n), zs(n);
      for (uint32_t j = 0; j < n; ++j) {
        xs[j] = remaining[j].x();
        ys[j] = remaining[j].y();
        zs[j] = remaining[j].z();
      }
      for (int it = 0; it < needed; ++it) {
        Eigen::Vector4f plane;
        if (!PlaneThrough(remaining[rng.Next() % n], remaining[rng.Next() % n],
                          remaining[rng.Next() % n], plane))
          continue;
        const float a = plane[0], b = plane[1], c = plane[2], d = plane[3];
        int count = 0;
        for (uint32_t j = 0; j < n; ++j)
          count += std::abs(a * xs[j] + (b * ys[j] + c * zs[j]) + d) <= dist;
        if (count > best_count) {
          best_count = count;
          best = plane;
          const double w = static_cast<double>(count) / n;
          const double miss = 1.0 - w * w * w;
          if (miss <= 0.0) {
            needed = 0;
          } else if (miss < 1.0) {
            needed = std::min(
                o.ransac_iterations,
                static_cast<int>(std::ceil(std::log(0.001) / std::log(miss))));
          }
        }
      }
      if (best_count < 50) break;
      Eigen::Vector4f refined;
      if (FitPlaneLs(inliers_of(best, remaining), refined)) best = refined;
      Candidate c;
      c.plane = best;
      std::vector<Eigen::Vector3f> left;
      for (const Eigen::Vector3f& p : remaining)
        if (std::abs(Height(best, p)) > dist) left.push_back(p);
      c.inliers = static_cast<int>(remaining.size() - left.size());
      candidates.push_back(c);
      remaining.swap(left);
    }
  }
  // The support: roughly horizontal, at least a quarter of the largest such
  // plane's inliers, and the most points above it inside its footprint (a wall
  // or floor that outnumbers the table does not win, nor does a box top).
  int largest = 0;
  for (const Candidate& c : candidates)
    if (hint.has_value() || -c.plane.y() >= cos_tilt)
      largest = std::max(largest, c.inliers);
  const Candidate* chosen = nullptr;
  for (Candidate& c : candidates) {
    if (!hint.has_value() &&
        (-c.plane.y() < cos_tilt || 4 * c.inliers < largest))
      continue;
    footprint_of(c.plane, c.footprint);
    for (const Eigen::Vector3f& p : sample) {
      const float h = Height(c.plane, p);
      c.above += h > above_min && h <= max_h && c.footprint.Contains(p);
    }
    if (chosen == nullptr || c.above > chosen->above) chosen = &c;
  }
  if (chosen == nullptr) return out;
  out.surface.found = true;
  out.surface.plane = chosen->plane;
  out.footprint = chosen->footprint;
  if (!o.second_support) return out;
  // A second surface: the height over the support (within max_height_m of it
  // either way) shared by the most flat points that are neither on the
  // support nor above it, within +-ransac_distance_m, refitted; read on every
  // third cell each way (a shelf's strip of board holds few of the sample's
  // points).
  constexpr int kSecondStride = 3;
  std::vector<std::pair<float, int>> heights;
  const Eigen::Vector3f up = out.surface.plane.head<3>();
  for (int y = 0; y < g.height; y += kSecondStride) {
    for (int x = 0; x < g.width; x += kSecondStride) {
      const int i = g.Index(x, y);
      if (!g.Valid(i)) continue;
      const float h = Height(out.surface.plane, g.point[i]);
      if (std::abs(h) <= dist || std::abs(h) > max_h) continue;
      Eigen::Vector3f nrm;
      if (!CellNormal(g, x, y, 2, jump, nrm) ||
          std::abs(nrm.dot(up)) < cos_flat)
        continue;
      if (h > above_min && out.footprint.Contains(g.point[i])) continue;
      heights.emplace_back(h, i);
    }
  }
  std::sort(heights.begin(), heights.end());
  size_t best_lo = 0, best_count = 0;
  for (size_t lo = 0, hi = 0; lo < heights.size(); ++lo) {
    while (hi < heights.size() &&
           heights[hi].first - heights[lo].first <= 2.0f * dist)
      ++hi;
    if (hi - lo > best_count) {
      best_count = hi - lo;
      best_lo = lo;
    }
  }
  if (best_count < 50) return out;
  std::vector<Eigen::Vector3f> in;
  for (size_t j = best_lo; j < best_lo + best_count; ++j)
    in.push_back(g.point[heights[j].second]);
  Eigen::Vector4f second;
  if (!FitPlaneLs(in, second) || std::abs(second.head<3>().dot(up)) < cos_flat)
    return out;
  // Its footprint: the flat points within ransac_distance_m of it.
  in.clear();
  for (const auto& [h, i] : heights)
    if (std::abs(Height(second, g.point[i])) <= dist) in.push_back(g.point[i]);
  out.second_found = true;
  out.second_plane = second;
  out.second_footprint.Build(second, in);
  return out;
}

// Each cell's class and height; cells are independent, so they are read in
// bands on ParallelFor.
void Classify(Grid& g, const SupportSearch& support, const ObjectOptions& o,
              int num_threads) {
  const size_t n = g.point.size();
  g.h.assign(n, std::numeric_limits<float>::quiet_NaN());
  g.cls.assign(n, kNoDepth);
  const float dist = static_cast<float>(o.support_distance_m);
  const float above_min = static_cast<float>(o.above_min_m);
  const float max_h = static_cast<float>(o.max_height_m);
  constexpr int kBands = 8;
  ParallelFor(kBands, num_threads, [&](int band) {
    for (size_t i = band * n / kBands; i < (band + 1) * n / kBands; ++i) {
      const Eigen::Vector3f& p = g.point[i];
      if (!IsValidPoint(p)) continue;
      if (!support.surface.found) {
        g.cls[i] = kOutside;
        continue;
      }
      const float h = Height(support.surface.plane, p);
      g.h[i] = h;
      if (std::abs(h) <= dist) {
        g.cls[i] = kOn;
      } else if (h < -dist) {
        g.cls[i] = kBelow;
      } else if (h > above_min && h <= max_h &&
                 support.footprint.Contains(p, o.footprint_margin_m)) {
        g.cls[i] = kAbove;
      } else {
        g.cls[i] = kOutside;
      }
      if (g.cls[i] == kAbove || !support.second_found) continue;
      // Above the second surface inside its footprint: above a support too.
      const float h2 = Height(support.second_plane, p);
      if (h2 > above_min && h2 <= max_h &&
          support.second_footprint.Contains(p, o.footprint_margin_m)) {
        g.cls[i] = kAbove;
        g.h[i] = h2;
      }
    }
  });
}

// ---------------------------------------------------------------------------
// Roles.

struct CellStats {
  int cells = 0, depth = 0, on = 0, above = 0, below = 0, outside = 0;
  float max_height = 0.0f;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  // The upper triangle of the sum of p p^T: xx, xy, xz, yy, yz, zz.
  double sum_sq[6] = {0, 0, 0, 0, 0, 0};

  void Add(const Grid& g, int i) {
    ++cells;
    if (g.cls[i] == kNoDepth) return;
    ++depth;
    const Eigen::Vector3d p = g.point[i].cast<double>();
    sum += p;
    sum_sq[0] += p.x() * p.x();
    sum_sq[1] += p.x() * p.y();
    sum_sq[2] += p.x() * p.z();
    sum_sq[3] += p.y() * p.y();
    sum_sq[4] += p.y() * p.z();
    sum_sq[5] += p.z() * p.z();
    switch (g.cls[i]) {
      case kOn:
        ++on;
        break;
      case kAbove:
        ++above;
        max_height = std::max(max_height, g.h[i]);
        break;
      case kBelow:
        ++below;
        break;
      default:
        ++outside;
    }
  }
  // The longest side of the points' extent: sqrt(12 var) along the principal
  // axis (the side of a uniform distribution of that variance).
  double Extent() const {
    if (depth < 3) return 0.0;
    const Eigen::Vector3d mean = sum / depth;
    Eigen::Matrix3d sq;
    sq << sum_sq[0], sum_sq[1], sum_sq[2], sum_sq[1], sum_sq[3], sum_sq[4],
        sum_sq[2], sum_sq[4], sum_sq[5];
    const Eigen::Matrix3d cov = sq / depth - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov,
                                                      Eigen::EigenvaluesOnly);
    return std::sqrt(12.0 * std::max(0.0, es.eigenvalues()[2]));
  }
};

// At most about this many cells of a structure's box are read for its role:
// a share read on 2000 cells is within a few per cent of the full count, and
// the table and wall hypotheses, which cover much of the frame, are then read
// at the cost of an object's.
constexpr int kMaxRoleSamples = 2048;

// The statistics of the cells under a structure's mask, read every 4 colour
// pixels, or sparser on a regular lattice for a box of more than
// kMaxRoleSamples such samples (shares and extents do not need the grid's
// full density).
CellStats MaskStats(const Grid& g, const Structure& s) {
  CellStats st;
  if (s.mask.empty() || s.box.empty() || s.mask.type() != CV_8UC1 ||
      s.mask.cols != s.box.width() || s.mask.rows != s.box.height() ||
      s.box.x_min < 0 || s.box.y_min < 0 || s.box.x_max >= g.width * g.cell ||
      s.box.y_max >= g.height * g.cell)
    return st;  // no mask of its box's size inside the image: no statistics
  const int c = g.cell;
  const int gx0 = s.box.x_min / c, gx1 = s.box.x_max / c;
  const int gy0 = s.box.y_min / c, gy1 = s.box.y_max / c;
  const double box_cells =
      static_cast<double>(gx1 - gx0 + 1) * static_cast<double>(gy1 - gy0 + 1);
  const int step = std::max(
      std::max(1, 4 / c),
      static_cast<int>(std::ceil(std::sqrt(box_cells / kMaxRoleSamples))));
  for (int gy = gy0; gy <= gy1; gy += step) {
    const int y = std::min(gy * c + c / 2, s.box.y_max) - s.box.y_min;
    if (y < 0) continue;
    const uint8_t* row = s.mask.ptr<uint8_t>(y);
    for (int gx = gx0; gx <= gx1; gx += step) {
      const int x = std::min(gx * c + c / 2, s.box.x_max) - s.box.x_min;
      if (x < 0 || row[x] == 0) continue;
      st.Add(g, g.Index(gx, gy));
    }
  }
  return st;
}

// The role features a structure gets (AssignRole); their room is made on the
// calling thread before the roles are assigned in parallel.
constexpr int kRoleFeatures = 8;

void SetFeature(Structure& s, const std::string& name, double value) {
  for (auto& [k, v] : s.features) {
    if (k == name) {
      v = value;
      return;
    }
  }
  s.features.emplace_back(name, value);
}

StructureRole DecideRole(const CellStats& st, double extent, bool support_found,
                         const ObjectOptions& o) {
  if (st.cells == 0 || st.depth < o.min_depth_share * st.cells)
    return StructureRole::kUnknown;
  const double d = st.depth;
  if (!support_found)
    return extent > o.background_min_extent_m ? StructureRole::kBackground
                                              : StructureRole::kUnknown;
  if (st.on >= o.support_min_share * d) return StructureRole::kSupport;
  if (st.above >= o.object_min_above * d && extent <= o.object_max_extent_m)
    return StructureRole::kObject;
  if (st.below + st.outside >= o.background_min_share * d ||
      extent > o.background_min_extent_m)
    return StructureRole::kBackground;
  return StructureRole::kUnknown;
}

void AssignRole(const Grid& g, bool support_found, const ObjectOptions& o,
                int image_w, int image_h, Structure& s) {
  const CellStats st = MaskStats(g, s);
  const double extent = st.Extent();
  const double d = std::max(1, st.depth);
  // OBJECT is the object segmentation's: a structure that looks like an
  // object but is not one of its objects (a part of one, an alternative
  // hypothesis) is UNKNOWN, its role_* features still telling why.
  if (s.role != StructureRole::kObject) {
    s.role = DecideRole(st, extent, support_found, o);
    if (s.role == StructureRole::kObject) s.role = StructureRole::kUnknown;
  }
  SetFeature(s, "role_on_support", st.on / d);
  SetFeature(s, "role_above", st.above / d);
  SetFeature(s, "role_below", st.below / d);
  SetFeature(s, "role_outside", st.outside / d);
  SetFeature(s, "role_extent_m", extent);
  SetFeature(s, "role_height_m", st.max_height);
  SetFeature(
      s, "role_no_depth",
      st.cells > 0 ? 1.0 - static_cast<double>(st.depth) / st.cells : 1.0);
  const bool border = !s.box.empty() && (s.box.x_min <= 0 || s.box.y_min <= 0 ||
                                         s.box.x_max >= image_w - 1 ||
                                         s.box.y_max >= image_h - 1);
  SetFeature(s, "role_border", border ? 1.0 : 0.0);
}

// ---------------------------------------------------------------------------
// Object instances.

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void Join(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (a > b) std::swap(a, b);
    parent[b] = a;  // the better-ranked (lower index) root stays
  }
};

struct Contact {
  int cells = 0;
  int probes = 0;
  double convexity = 0.0;
};

uint64_t PairKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b);
}

// The units the joining rules work on: a part's cells above the support, one
// unit per part, or (split_jump > 0) its pieces, connected by 4-neighbours of
// the same segment whose depths differ by at most split_jump of the depth.
// With color_split_k > 0 the pieces are cut again along colour regions.
// Units are ordered by segment, then by size (the largest first), so that a
// lower unit index is a better-ranked segment.
// Fills `unit` (per cell, -1 none) and returns each unit's segment.
absl::StatusOr<std::vector<int>> BuildUnits(const Grid& g,
                                            const std::vector<char>& part,
                                            const cv::Mat& color,
                                            const ObjectOptions& o,
                                            std::vector<int>& unit) {
  const size_t cells = g.point.size();
  unit.assign(cells, -1);
  auto in_part = [&](size_t i) {
    return g.cls[i] == kAbove && g.seg[i] >= 0 && part[g.seg[i]];
  };
  std::vector<int> seg_of;
  if (o.split_jump <= 0.0) {
    std::vector<int> unit_of_seg(part.size(), -1);
    for (size_t s = 0; s < part.size(); ++s) {
      if (!part[s]) continue;
      unit_of_seg[s] = static_cast<int>(seg_of.size());
      seg_of.push_back(static_cast<int>(s));
    }
    for (size_t i = 0; i < cells; ++i)
      if (in_part(i)) unit[i] = unit_of_seg[g.seg[i]];
    return seg_of;
  }
  const float cut = static_cast<float>(o.split_jump);
  auto connected = [&](int a, int b) {
    if (g.seg[a] != g.seg[b] || !in_part(b)) return false;
    const Eigen::Vector3f& pa = g.point[a];
    const Eigen::Vector3f& pb = g.point[b];
    return std::abs(pa.z() - pb.z()) <= cut * std::min(pa.z(), pb.z());
  };
  auto for_neighbors = [&](int a, auto&& fn) {
    const int ax = a % g.width, ay = a / g.width;
    if (ax > 0) fn(a - 1);
    if (ax + 1 < g.width) fn(a + 1);
    if (ay > 0) fn(a - g.width);
    if (ay + 1 < g.height) fn(a + g.width);
  };
  // Colour regions (color_split_k > 0): Felzenszwalb-Huttenlocher on the
  // part's continuous cells, edges weighted by the distance of the cells'
  // mean chromaticities; pieces do not cross a region's border.
  std::vector<int> region;
  // Only a colour image has chromaticities: a monochrome frame or a range-only
  // frame's placeholder has no regions.
  if (o.color_split_k > 0.0 && color.type() == CV_8UC3) {
    const int c = g.cell;
    std::vector<Eigen::Vector3f> mean(cells, Eigen::Vector3f::Zero());
    for (size_t i = 0; i < cells; ++i) {
      if (!in_part(i)) continue;
      const int x0 = static_cast<int>(i % g.width) * c;
      const int y0 = static_cast<int>(i / g.width) * c;
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int count = 0;
      for (int y = y0; y < std::min(y0 + c, color.rows); ++y) {
        const uint8_t* row = color.ptr<uint8_t>(y);
        for (int x = x0; x < std::min(x0 + c, color.cols); ++x) {
          sum += Eigen::Vector3f(row[3 * x], row[3 * x + 1], row[3 * x + 2]);
          ++count;
        }
      }
      // Chromaticity (each channel over their sum, in 0..255): a surface's
      // shading does not cut it. Each channel is lifted by kDark, so that a
      // black cell is grey rather than no colour at all (a lift of 10, to
      // quieten dark pixels' noise, scores lower on the learn scenes).
      constexpr float kDark = 1.0f;
      if (count > 0) {
        const Eigen::Vector3f m =
            sum / static_cast<float>(count) + Eigen::Vector3f::Constant(kDark);
        mean[i] = m * (255.0f / m.sum());
      }
    }
    // core/segmentation's FH on the cells of parts (weights quantised to
    // 1/8, no merge of small components: the fragment rule joins them).
    std::vector<segmentation::GraphEdge> edges;
    std::vector<uint8_t> active(cells, 0);
    constexpr float kQuantum = 0.125f;
    for (size_t a = 0; a < cells; ++a) {
      if (!in_part(a)) continue;
      active[a] = 1;
      const int ax = static_cast<int>(a) % g.width;
      const int ay = static_cast<int>(a) / g.width;
      for (const int b :
           {ax + 1 < g.width ? static_cast<int>(a) + 1 : -1,
            ay + 1 < g.height ? static_cast<int>(a) + g.width : -1}) {
        if (b < 0 || !connected(static_cast<int>(a), b)) continue;
        edges.push_back({static_cast<uint32_t>(a), static_cast<uint32_t>(b),
                         segmentation::QuantiseWeight(
                             (mean[a] - mean[b]).norm(), kQuantum)});
      }
    }
    const segmentation::SortedGraph graph = segmentation::SortEdges(
        static_cast<int>(cells), std::move(edges), kQuantum, std::move(active));
    DISCERN_ASSIGN_OR_RETURN(
        segmentation::Segmentation regions,
        segmentation::SegmentGraph(graph, o.color_split_k,
                                   {.min_segment_size = 1, .num_threads = 1}));
    region.assign(regions.labels.begin(), regions.labels.end());
  }
  // Labels `id` on the cells reachable from `start` through the neighbours
  // that `joins` accepts and `label` does not hold yet; returns how many.
  std::vector<int> stack;
  auto flood = [&](std::vector<int>& label, int start, int id, auto&& joins) {
    int count = 0;
    label[start] = id;
    stack.assign(1, start);
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      ++count;
      for_neighbors(a, [&](int b) {
        if (label[b] >= 0 || !joins(a, b)) return;
        label[b] = id;
        stack.push_back(b);
      });
    }
    return count;
  };
  std::vector<int> piece(cells, -1), piece_seg, piece_size;
  for (size_t start = 0; start < cells; ++start) {
    if (piece[start] >= 0 || !in_part(start)) continue;
    const int id = static_cast<int>(piece_seg.size());
    piece_seg.push_back(g.seg[start]);
    piece_size.push_back(flood(piece, static_cast<int>(start), id, connected));
  }
  // Pieces that no cut separates from another (islands of a segment, apart
  // only where it has no cells above the support) are its largest piece.
  const int pieces = static_cast<int>(piece_seg.size());
  std::vector<char> has_cut(pieces, 0);
  for (size_t a = 0; a < cells; ++a) {
    if (piece[a] < 0) continue;
    const int ax = static_cast<int>(a) % g.width;
    const int ay = static_cast<int>(a) / g.width;
    for (const int b :
         {ax + 1 < g.width ? static_cast<int>(a) + 1 : -1,
          ay + 1 < g.height ? static_cast<int>(a) + g.width : -1}) {
      if (b < 0 || piece[b] < 0 || piece[b] == piece[a] ||
          g.seg[b] != g.seg[static_cast<int>(a)])
        continue;
      has_cut[piece[a]] = has_cut[piece[b]] = 1;
    }
  }
  std::vector<int> largest(part.size(), -1);
  for (int id = 0; id < pieces; ++id) {
    int& l = largest[piece_seg[id]];
    if (l < 0 || piece_size[id] > piece_size[l]) l = id;
  }
  std::vector<int> merged(pieces);
  for (int id = 0; id < pieces; ++id) {
    merged[id] = has_cut[id] ? id : largest[piece_seg[id]];
    if (merged[id] != id) {
      piece_size[merged[id]] += piece_size[id];
      piece_size[id] = 0;
    }
  }
  if (!region.empty()) {
    // Each piece comes apart along its colour regions; the regions of its
    // islands (merged above) go to its largest region. (To the region of the
    // nearest chromaticity instead: the learn scenes lose 3 points of
    // boundary F.)
    std::vector<int> sub(cells, -1), sub_piece, sub_size, sub_island;
    for (size_t start = 0; start < cells; ++start) {
      if (piece[start] < 0 || sub[start] >= 0) continue;
      const int id = static_cast<int>(sub_piece.size());
      sub_piece.push_back(merged[piece[start]]);
      sub_island.push_back(merged[piece[start]] != piece[start]);
      sub_size.push_back(
          flood(sub, static_cast<int>(start), id, [&](int a, int b) {
            return piece[b] == piece[a] && region[a] == region[b] &&
                   connected(a, b);
          }));
    }
    const int subs = static_cast<int>(sub_piece.size());
    std::vector<int> main_sub(pieces, -1);
    for (int id = 0; id < subs; ++id) {
      if (sub_island[id]) continue;
      int& l = main_sub[sub_piece[id]];
      if (l < 0 || sub_size[id] > sub_size[l]) l = id;
    }
    std::vector<int> to(subs);
    for (int id = 0; id < subs; ++id) {
      to[id] = sub_island[id] ? main_sub[sub_piece[id]] : id;
      if (to[id] != id) {
        sub_size[to[id]] += sub_size[id];
        sub_size[id] = 0;
      }
    }
    std::vector<int> sub_seg(subs);
    for (int id = 0; id < subs; ++id) sub_seg[id] = piece_seg[sub_piece[id]];
    for (size_t i = 0; i < cells; ++i)
      if (sub[i] >= 0) piece[i] = to[sub[i]];
    piece_seg.swap(sub_seg);
    piece_size.swap(sub_size);
    merged.swap(to);
  } else {
    for (size_t i = 0; i < cells; ++i)
      if (piece[i] >= 0) piece[i] = merged[piece[i]];
  }
  const int final_pieces = static_cast<int>(piece_seg.size());
  std::vector<int> order;
  for (int id = 0; id < final_pieces; ++id)
    if (merged[id] == id) order.push_back(id);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if (piece_seg[a] != piece_seg[b]) return piece_seg[a] < piece_seg[b];
    return piece_size[a] > piece_size[b];
  });
  std::vector<int> unit_of_piece(final_pieces, -1);
  for (int u = 0; u < static_cast<int>(order.size()); ++u) {
    unit_of_piece[order[u]] = u;
    seg_of.push_back(piece_seg[order[u]]);
  }
  for (size_t i = 0; i < cells; ++i)
    if (piece[i] >= 0) unit[i] = unit_of_piece[piece[i]];
  return seg_of;
}

}  // namespace

absl::Status Validate(const ObjectOptions& options) {
  for (const Field& f : Fields())
    DISCERN_RETURN_IF_ERROR(Check(f, Get(f, options)));
  if (options.above_min_m >= options.max_height_m) {
    return absl::InvalidArgumentError(absl::StrCat(
        "objects.above_min_m: ", options.above_min_m,
        " must be below objects.max_height_m (", options.max_height_m, ")"));
  }
  return absl::OkStatus();
}

absl::Status SetObjectOption(ObjectOptions& options, std::string_view name,
                             double value) {
  for (const Field& f : Fields()) {
    if (name != f.name) continue;
    DISCERN_RETURN_IF_ERROR(Check(f, value));
    ObjectOptions next = options;
    if (f.real != nullptr) {
      next.*f.real = value;
    } else {
      next.*f.whole = static_cast<int>(value);
    }
    DISCERN_RETURN_IF_ERROR(Validate(next));
    options = next;
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("objects.", std::string(name), ": unknown option"));
}

std::vector<OptionInfo> ListObjectOptions() {
  const ObjectOptions defaults;
  std::vector<OptionInfo> out;
  for (const Field& f : Fields()) {
    out.push_back({.name = f.name,
                   .default_value = Get(f, defaults),
                   .min_value = f.min_value,
                   .max_value = f.max_value,
                   .integer = f.integer,
                   .doc = f.doc});
  }
  return out;
}

absl::StatusOr<ObjectSegmentation> SegmentObjects(
    const RgbdFrame& frame, std::vector<Structure> structures,
    const cv::Mat& labels, const ObjectOptions& options,
    std::optional<Eigen::Vector4f> support_hint) {
  const absl::Time start = absl::Now();
  DISCERN_RETURN_IF_ERROR(Validate(options));
  // The frame's own checks (Validate(RgbdFrame)) are the caller's; what this
  // step relies on is checked here.
  if (frame.color.empty() || frame.color.cols != frame.color_intrinsics.width ||
      frame.color.rows != frame.color_intrinsics.height) {
    return absl::InvalidArgumentError(
        "frame.color: empty or not of color_intrinsics' size");
  }
  const int w = frame.color.cols, h = frame.color.rows;
  if (!labels.empty() &&
      (labels.type() != CV_32SC1 || labels.cols != w || labels.rows != h)) {
    return absl::InvalidArgumentError(
        absl::StrCat("labels: must be CV_32SC1 of the colour image's size ", w,
                     "x", h, ", got ", labels.cols, "x", labels.rows));
  }
  const int n = static_cast<int>(structures.size());
  ObjectSegmentation out;
  if (frame.range_kind == RangeKind::kNone) {
    out.object_labels = cv::Mat(h, w, CV_32SC1, cv::Scalar(-1));
    for (Structure& s : structures) s.role = StructureRole::kUnknown;
    out.structures = std::move(structures);
    out.labels = labels.clone();
    out.timings.push_back(
        {"objects", absl::ToDoubleMilliseconds(absl::Now() - start)});
    return out;
  }

  DISCERN_ASSIGN_OR_RETURN(
      Grid g, BuildGrid(frame, options.cell_px, options.num_threads));
  const absl::Time t_grid = absl::Now();
  const SupportSearch support = FindSupport(g, options, support_hint);
  out.support = support.surface;
  Classify(g, support, options, options.num_threads);
  const absl::Time t_support = absl::Now();

  // Scene segment per cell, and the owned statistics of each segment.
  const int c = g.cell;
  g.seg.assign(g.point.size(), -1);
  std::vector<int> owned_depth(n, 0), owned_above(n, 0);
  if (!labels.empty()) {
    for (int gy = 0; gy < g.height; ++gy) {
      const int32_t* row = labels.ptr<int32_t>(std::min(gy * c + c / 2, h - 1));
      for (int gx = 0; gx < g.width; ++gx) {
        const int l = row[std::min(gx * c + c / 2, w - 1)];
        if (l < 0 || l >= n) continue;
        const int i = g.Index(gx, gy);
        g.seg[i] = l;
        if (g.cls[i] == kNoDepth) continue;
        ++owned_depth[l];
        owned_above[l] += g.cls[i] == kAbove;
      }
    }
  }
  std::vector<char> part(n, 0);
  for (int s = 0; s < n; ++s) {
    part[s] = owned_above[s] > 0 &&
              owned_above[s] >= options.segment_min_above * owned_depth[s];
  }
  // The units the joining rules work on (BuildUnits): each part, or its
  // pieces. main_unit is a segment's largest piece.
  std::vector<int> cell_unit;
  DISCERN_ASSIGN_OR_RETURN(
      const std::vector<int> seg_of,
      BuildUnits(g, part, frame.has_color ? frame.color : cv::Mat(), options,
                 cell_unit));
  const int units = static_cast<int>(seg_of.size());
  const bool split = units > 0 && options.split_jump > 0.0;
  std::vector<int> main_unit(n, -1);
  for (int u = units - 1; u >= 0; --u) main_unit[seg_of[u]] = u;

  const absl::Time t_parts = absl::Now();
  // Contacts between units: 4-neighbour cells above the support, in two
  // units, without a depth jump; convexity read probe_cells inside each.
  std::unordered_map<uint64_t, Contact> contacts;
  const float jump = static_cast<float>(options.max_relative_jump);
  const int k = options.probe_cells;
  auto probe = [&](int x, int y, int dx, int dy, int unit, Eigen::Vector3f& p,
                   Eigen::Vector3f& nrm) {
    const int px = x + dx * k, py = y + dy * k;
    if (px < 0 || py < 0 || px >= g.width || py >= g.height) return false;
    const int i = g.Index(px, py);
    if (cell_unit[i] != unit || g.cls[i] != kAbove) return false;
    p = g.point[i];
    return CellNormal(g, px, py, 2, jump, nrm);
  };
  for (int gy = 0; gy < g.height; ++gy) {
    for (int gx = 0; gx < g.width; ++gx) {
      const int a = g.Index(gx, gy);
      if (cell_unit[a] < 0) continue;
      for (int dir = 0; dir < 2; ++dir) {
        const int dx = dir == 0 ? 1 : 0, dy = dir == 0 ? 0 : 1;
        const int bx = gx + dx, by = gy + dy;
        if (bx >= g.width || by >= g.height) continue;
        const int b = g.Index(bx, by);
        const int sa = cell_unit[a], sb = cell_unit[b];
        if (sb < 0 || sb == sa) continue;
        const Eigen::Vector3f& pa = g.point[a];
        const Eigen::Vector3f& pb = g.point[b];
        if (std::abs(pa.z() - pb.z()) > jump * std::min(pa.z(), pb.z()))
          continue;
        Contact& ct = contacts[PairKey(sa, sb)];
        ++ct.cells;
        Eigen::Vector3f qa, qb, na, nb;
        if (probe(gx, gy, -dx, -dy, sa, qa, na) &&
            probe(bx, by, dx, dy, sb, qb, nb)) {
          const Eigen::Vector3f dvec = sa < sb ? qa - qb : qb - qa;
          const Eigen::Vector3f dn = sa < sb ? na - nb : nb - na;
          const float len = dvec.norm();
          if (len > 1e-6f) {
            ct.convexity += dn.dot(dvec) / len;
            ++ct.probes;
          }
        }
      }
    }
  }

  // Owned pixels per unit (from the grid's cells; a part's cells outside its
  // pieces count to its largest), for the fragment rule.
  std::vector<int> unit_pixels(units, 0);
  for (size_t i = 0; i < g.seg.size(); ++i) {
    if (g.seg[i] < 0 || !part[g.seg[i]]) continue;
    unit_pixels[cell_unit[i] >= 0 ? cell_unit[i] : main_unit[g.seg[i]]] +=
        c * c;
  }
  UnionFind uf(std::max(units, 1));
  std::vector<std::pair<uint64_t, Contact>> ordered(contacts.begin(),
                                                    contacts.end());
  std::sort(ordered.begin(), ordered.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  for (const auto& [key, ct] : ordered) {
    if (ct.cells < options.min_contact_cells ||
        ct.probes < options.min_contact_cells)
      continue;
    if (ct.convexity / ct.probes >= options.min_convexity)
      uf.Join(static_cast<int>(key >> 32), static_cast<int>(key & 0xffffffffu));
  }
  // Fragments join their best-connected neighbour, whatever the edge.
  std::vector<int> best_neighbor(units, -1), best_cells(units, 0);
  for (const auto& [key, ct] : ordered) {
    const int a = static_cast<int>(key >> 32);
    const int b = static_cast<int>(key & 0xffffffffu);
    if (ct.cells > best_cells[a]) {
      best_cells[a] = ct.cells;
      best_neighbor[a] = b;
    }
    if (ct.cells > best_cells[b]) {
      best_cells[b] = ct.cells;
      best_neighbor[b] = a;
    }
  }
  for (int u = 0; u < units; ++u) {
    if (unit_pixels[u] < options.fragment_max_pixels && best_neighbor[u] >= 0 &&
        best_cells[u] >= options.min_contact_cells)
      uf.Join(u, best_neighbor[u]);
  }
  // Pieces of a fragment's size that nothing joined stay with their
  // segment's largest.
  if (split) {
    std::vector<int> set_size(units, 0);
    for (int u = 0; u < units; ++u) ++set_size[uf.Find(u)];
    for (int u = 0; u < units; ++u) {
      const int main = main_unit[seg_of[u]];
      if (u != main && set_size[uf.Find(u)] == 1 &&
          unit_pixels[u] < options.fragment_max_pixels)
        uf.Join(u, main);
    }
  }

  // Cells not above the support that belong to their part's object anyway
  // (`kept`): the support band, and the cells without depth of keep_no_depth
  // (1: the holes inside it, at least 5 of the 8 neighbours, or of the cells
  // two away, above the support in the same part; 2: all).
  std::vector<uint8_t> kept(g.point.size(), 0);
  // Cells on the support next to a part's cells above it (support_band_cells
  // rings, within the same part) belong to its object too: an object's
  // lowest pixels are within support_distance_m of the plane.
  if (options.support_band_cells > 0) {
    std::vector<int> band;  // cells on the support in a part, not yet kept
    for (size_t i = 0; i < g.cls.size(); ++i)
      if (g.cls[i] == kOn && g.seg[i] >= 0 && part[g.seg[i]])
        band.push_back(static_cast<int>(i));
    std::vector<int> grown, rest;
    for (int ring = 0; ring < options.support_band_cells && !band.empty();
         ++ring) {
      grown.clear();
      rest.clear();
      for (int i : band) {
        const int gx = i % g.width, gy = i / g.width;
        bool next_to = false;
        for (int dy = -1; dy <= 1 && !next_to; ++dy)
          for (int dx = -1; dx <= 1 && !next_to; ++dx) {
            const int x = gx + dx, y = gy + dy;
            if (x < 0 || y < 0 || x >= g.width || y >= g.height) continue;
            const int j = g.Index(x, y);
            next_to = g.seg[j] == g.seg[i] && (g.cls[j] == kAbove || kept[j]);
          }
        (next_to ? grown : rest).push_back(i);
      }
      for (int i : grown) kept[i] = 1;
      band.swap(rest);
    }
  }
  if (options.keep_no_depth != 0) {
    for (int gy = 0; gy < g.height; ++gy) {
      for (int gx = 0; gx < g.width; ++gx) {
        const int i = g.Index(gx, gy);
        if (g.cls[i] != kNoDepth || g.seg[i] < 0 || !part[g.seg[i]]) continue;
        if (options.keep_no_depth == 2) {
          kept[i] = 1;
          continue;
        }
        for (int r = 1; r <= 2 && !kept[i]; ++r) {
          int above = 0;
          for (int dy = -r; dy <= r; dy += r)
            for (int dx = -r; dx <= r; dx += r) {
              const int x = gx + dx, y = gy + dy;
              if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= g.width ||
                  y >= g.height)
                continue;
              const int j = g.Index(x, y);
              above += g.cls[j] == kAbove && g.seg[j] == g.seg[i];
            }
          kept[i] = above >= 5;
        }
      }
    }
  }
  // Kept cells belong to the unit of the nearest cell above the support in
  // their segment.
  if (split) {
    std::vector<int> frontier, next;
    for (size_t i = 0; i < cell_unit.size(); ++i)
      if (cell_unit[i] >= 0) frontier.push_back(static_cast<int>(i));
    while (!frontier.empty()) {
      next.clear();
      for (int i : frontier) {
        const int gx = i % g.width, gy = i / g.width;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = gx + dx, y = gy + dy;
            if (x < 0 || y < 0 || x >= g.width || y >= g.height) continue;
            const int j = g.Index(x, y);
            if (!kept[j] || cell_unit[j] >= 0 || g.seg[j] != g.seg[i]) continue;
            cell_unit[j] = cell_unit[i];
            next.push_back(j);
          }
      }
      frontier.swap(next);
    }
  }
  // Instance pixels: a part's owned pixels whose cell is above the support
  // (or kept), in the unit of their cell (their segment's largest where the
  // cell's centre is in another segment).
  // In row bands on ParallelFor, each band counting into its own slot.
  constexpr int kBands = 8;
  std::vector<int> root_of(units);
  for (int u = 0; u < units; ++u) root_of[u] = uf.Find(u);
  // Each band's pixel count and box per root, kept run by run along a row.
  std::vector<std::vector<int>> band_pixels(kBands, std::vector<int>(units, 0));
  std::vector<std::vector<PixelBox>> band_boxes(
      kBands, std::vector<PixelBox>(units, PixelBox{w, h, -1, -1}));
  std::vector<int> col_cell(w);  // each pixel column's cell column
  for (int x = 0; x < w; ++x) col_cell[x] = x / c;
  // The root unit per pixel, -1 none (object indices replace them below).
  if (labels.empty()) {
    out.object_labels = cv::Mat(h, w, CV_32SC1, cv::Scalar(-1));
  } else {
    out.object_labels.create(h, w, CV_32SC1);
  }
  ParallelFor(labels.empty() ? 0 : kBands, options.num_threads, [&](int band) {
    std::vector<int>& count = band_pixels[band];
    std::vector<PixelBox>& box = band_boxes[band];
    for (int y = band * h / kBands; y < (band + 1) * h / kBands; ++y) {
      const int32_t* row = labels.ptr<int32_t>(y);
      int32_t* inst = out.object_labels.ptr<int32_t>(y);
      const int row_base = g.Index(0, y / c);
      int run = -1, run_start = 0;  // the root of the run of pixels so far
      auto close_run = [&](int end) {
        if (run < 0) return;
        PixelBox& b = box[run];
        b.x_min = std::min(b.x_min, run_start);
        b.x_max = std::max(b.x_max, end - 1);
        b.y_min = std::min(b.y_min, y);
        b.y_max = std::max(b.y_max, y);
        count[run] += end - run_start;
      };
      for (int x = 0; x < w; ++x) {
        int r = -1;
        const int l = row[x];
        if (l >= 0 && l < n && part[l]) {
          const int ci = row_base + col_cell[x];
          if (g.cls[ci] == kAbove || kept[ci]) {
            int u = cell_unit[ci];
            if (u < 0 || seg_of[u] != l) u = main_unit[l];
            r = root_of[u];
          }
        }
        inst[x] = r;
        if (r != run) {
          close_run(x);
          run = r;
          run_start = x;
        }
      }
      close_run(w);
    }
  });
  std::vector<int> root_pixels(units, 0);
  for (const std::vector<int>& count : band_pixels)
    for (int u = 0; u < units; ++u) root_pixels[u] += count[u];
  // Objects in the order of their best-ranked part (the root is the lowest
  // index of its set, and units are in segment order).
  std::vector<int> object_of_root(units, -1);
  std::vector<int> roots;
  for (int u = 0; u < units; ++u) {
    if (uf.Find(u) == u && root_pixels[u] >= options.min_object_pixels) {
      object_of_root[u] = static_cast<int>(roots.size());
      roots.push_back(u);
    }
  }
  std::vector<int> parts_of(roots.size(), 0);
  for (int u = 0; u < units; ++u) {
    const int r = uf.Find(u);
    if (object_of_root[r] >= 0) ++parts_of[object_of_root[r]];
  }

  // Each object as a Structure: its mask, box, points, centroid and 3D box.
  int m = static_cast<int>(roots.size());
  std::vector<PixelBox> boxes(m, PixelBox{w, h, -1, -1});
  std::vector<int> pixels(m, 0);
  for (int o = 0; o < m; ++o) {
    for (int band = 0; band < kBands; ++band) {
      const PixelBox& b = band_boxes[band][roots[o]];
      boxes[o].x_min = std::min(boxes[o].x_min, b.x_min);
      boxes[o].y_min = std::min(boxes[o].y_min, b.y_min);
      boxes[o].x_max = std::max(boxes[o].x_max, b.x_max);
      boxes[o].y_max = std::max(boxes[o].y_max, b.y_max);
    }
    pixels[o] = root_pixels[roots[o]];
  }
  ParallelFor(kBands, options.num_threads, [&](int band) {
    for (int y = band * h / kBands; y < (band + 1) * h / kBands; ++y) {
      int32_t* obj = out.object_labels.ptr<int32_t>(y);
      for (int x = 0; x < w; ++x)
        if (obj[x] >= 0) obj[x] = object_of_root[obj[x]];
    }
  });
  std::vector<std::vector<Eigen::Vector3f>> object_points(m);
  for (int gy = 0; gy < g.height; ++gy) {
    const int32_t* obj =
        out.object_labels.ptr<int32_t>(std::min(gy * c + c / 2, h - 1));
    for (int gx = 0; gx < g.width; ++gx) {
      const int i = g.Index(gx, gy);
      if (g.cls[i] != kAbove) continue;
      const int o = obj[std::min(gx * c + c / 2, w - 1)];
      if (o >= 0) object_points[o].push_back(g.point[i]);
    }
  }

  // Each task writes its own object. What outlives this call is allocated
  // here, on the calling thread (see kRoleFeatures below).
  std::vector<Structure> objects(m);
  for (int o = 0; o < m; ++o) {
    objects[o].mask = cv::Mat(boxes[o].height(), boxes[o].width(), CV_8UC1);
    objects[o].features.reserve(2 + kRoleFeatures);
  }
  ParallelFor(m, options.num_threads, [&](int o) {
    Structure& s = objects[o];
    const Structure& best = structures[seg_of[roots[o]]];
    s.score = best.score;
    s.modality = Modality::kObject;
    s.threshold_k = best.threshold_k;
    s.role = StructureRole::kObject;
    s.box = boxes[o];
    s.mask.setTo(0);
    for (int y = s.box.y_min; y <= s.box.y_max; ++y) {
      const int32_t* obj = out.object_labels.ptr<int32_t>(y);
      uint8_t* mrow = s.mask.ptr<uint8_t>(y - s.box.y_min);
      for (int x = s.box.x_min; x <= s.box.x_max; ++x)
        if (obj[x] == o) mrow[x - s.box.x_min] = 255;
    }
    s.pixel_count = pixels[o];
    const std::vector<Eigen::Vector3f>& pts = object_points[o];
    s.point_count = static_cast<int>(pts.size()) * c * c;
    if (!pts.empty()) {
      Eigen::Vector3d mean;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es =
          Scatter(pts, mean);
      Eigen::Matrix3d axes;
      axes.col(0) = es.eigenvectors().col(2);
      axes.col(1) = es.eigenvectors().col(1);
      axes.col(2) = axes.col(0).cross(axes.col(1));
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30),
                      hi = Eigen::Vector3d::Constant(-1e30);
      for (const Eigen::Vector3f& p : pts) {
        const Eigen::Vector3d q = axes.transpose() * (p.cast<double>() - mean);
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
      s.centroid = mean.cast<float>();
      s.box3d.axes = axes.cast<float>();
      s.box3d.extent = (hi - lo).cast<float>();
      s.box3d.center = (mean + axes * (0.5 * (lo + hi))).cast<float>();
    }
    s.features.emplace_back("object_parts", parts_of[o]);
    s.features.emplace_back("object_best_part_rank", seg_of[roots[o]]);
  });

  // Parts above the support that are too long for an object (a wall strip
  // over the table's edge, a shelf's back) are no object.
  {
    int kept = 0;
    for (int o = 0; o < m; ++o) {
      if (objects[o].box3d.extent.maxCoeff() > options.object_max_extent_m)
        continue;
      if (kept != o) {
        objects[kept] = std::move(objects[o]);
        roots[kept] = roots[o];
        parts_of[kept] = parts_of[o];
        pixels[kept] = pixels[o];
      }
      ++kept;
    }
    const bool dropped = kept < m;
    objects.resize(kept);
    roots.resize(kept);
    parts_of.resize(kept);
    pixels.resize(kept);
    if (dropped) out.object_labels.setTo(-1);
    for (int o = 0; dropped && o < kept; ++o) {
      const Structure& s = objects[o];
      for (int y = s.box.y_min; y <= s.box.y_max; ++y) {
        const uint8_t* mrow = s.mask.ptr<uint8_t>(y - s.box.y_min);
        int32_t* obj = out.object_labels.ptr<int32_t>(y);
        for (int x = s.box.x_min; x <= s.box.x_max; ++x)
          if (mrow[x - s.box.x_min] != 0) obj[x] = o;
      }
    }
  }
  const int m_kept = static_cast<int>(objects.size());

  // An object made of one structure that it covers almost wholly is that
  // structure (a tabletop cluster, a segment that is a whole object): it moves
  // to the front with the object's mask instead of being listed twice.
  std::vector<char> moved(n, 0);
  std::vector<int> new_index(n, -1);
  for (int o = 0; o < m_kept; ++o) {
    const int r = seg_of[roots[o]];
    if (moved[r] || parts_of[o] != 1 ||
        pixels[o] < 0.9 * structures[r].pixel_count)
      continue;
    Structure& s = structures[r];
    s.box = objects[o].box;
    s.mask = std::move(objects[o].mask);
    s.pixel_count = objects[o].pixel_count;
    s.features.insert(s.features.end(), objects[o].features.begin(),
                      objects[o].features.end());
    s.role = StructureRole::kObject;
    objects[o] = std::move(s);
    moved[r] = 1;
    new_index[r] = o;
  }

  const absl::Time t_objects = absl::Now();
  // Roles of every structure, objects first; each task writes its own
  // structure, so the result does not depend on the thread count.
  out.object_count = m_kept;
  out.structures = std::move(objects);
  out.structures.reserve(m_kept + n);
  for (int i = 0; i < n; ++i) {
    if (moved[i]) continue;
    structures[i].role = StructureRole::kUnknown;
    new_index[i] = static_cast<int>(out.structures.size());
    out.structures.push_back(std::move(structures[i]));
  }
  // The role features' room is made here, on the calling thread: a feature
  // vector (about 60 entries a structure) that a ParallelFor helper
  // reallocates moves between its thread's heap and the caller's, under the
  // heaps' locks (the roles took about 5 % longer so; objects_bench).
  for (Structure& s : out.structures)
    s.features.reserve(s.features.size() + kRoleFeatures);
  // One parallel pass: the scene segmentation's bands re-indexed (first, the
  // longer tasks), then a task per structure's role.
  out.labels = labels.empty() ? cv::Mat() : cv::Mat(h, w, CV_32SC1);
  const int label_bands = labels.empty() ? 0 : kBands;
  ParallelFor(
      label_bands + static_cast<int>(out.structures.size()),
      options.num_threads, [&](int task) {
        if (task < label_bands) {
          for (int y = task * h / kBands; y < (task + 1) * h / kBands; ++y) {
            const int32_t* in = labels.ptr<int32_t>(y);
            int32_t* o = out.labels.ptr<int32_t>(y);
            for (int x = 0; x < w; ++x)
              o[x] = in[x] >= 0 && in[x] < n ? new_index[in[x]] : -1;
          }
          return;
        }
        const int i = task - label_bands;
        AssignRole(g, support.surface.found, options, w, h, out.structures[i]);
        out.structures[i].rank = i;
      });
  const absl::Time end = absl::Now();
  out.timings.push_back({"objects", absl::ToDoubleMilliseconds(end - start)});
  out.timings.push_back(
      {"objects.grid", absl::ToDoubleMilliseconds(t_grid - start)});
  out.timings.push_back(
      {"objects.support", absl::ToDoubleMilliseconds(t_support - t_grid)});
  out.timings.push_back(
      {"objects.parts", absl::ToDoubleMilliseconds(t_parts - t_support)});
  out.timings.push_back(
      {"objects.instances", absl::ToDoubleMilliseconds(t_objects - t_parts)});
  out.timings.push_back(
      {"objects.roles", absl::ToDoubleMilliseconds(end - t_objects)});
  return out;
}

}  // namespace discern::objects
