#include "core/planes/hough_mean_shift.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/planes/internal/frame_points.h"
#include "core/planes/internal/hough.h"
#include "core/planes/internal/key_index.h"
#include "core/planes/internal/mean_shift.h"
#include "core/planes/internal/option_table.h"
#include "core/planes/internal/timer.h"
#include "opencv2/imgproc.hpp"

namespace discern::planes {
namespace {

using planes_internal::ColorPoints;
using planes_internal::Feature6;
using planes_internal::Field;
using planes_internal::OptionField;
using planes_internal::PlaneFootprint;
using O = HoughMeanShiftOptions;

constexpr double kDegToRad = std::numbers::pi / 180.0;
// Work budgets (Validate): about a second of one core each.
constexpr double kMaxHoughVotes = 2.5e8;     // per plane
constexpr double kMaxMeanShiftVisits = 2e8;  // samples^2 x iterations

const std::vector<OptionField<O>>& Table() {
  static const auto* table = new std::vector<OptionField<O>>{
      Field<O>("hough.theta_step_deg", 0.25, 30, "Hough bin in theta, degrees",
               [](O& o) -> double& { return o.hough.theta_step_deg; }),
      Field<O>("hough.phi_step_deg", 0.25, 30, "Hough bin in phi, degrees",
               [](O& o) -> double& { return o.hough.phi_step_deg; }),
      Field<O>("hough.rho_step_m", 0.001, 1, "Hough bin in rho, metres",
               [](O& o) -> double& { return o.hough.rho_step_m; }),
      Field<O>("hough.max_planes", 0, 10, "planes removed at most",
               [](O& o) -> int& { return o.hough.max_planes; }),
      Field<O>("hough.distance_threshold_m", 0.001, 0.5,
               "plane inlier distance, metres",
               [](O& o) -> double& { return o.hough.distance_threshold_m; }),
      Field<O>("hough.vote_points", 50, 1e6,
               "random subsample that votes, points",
               [](O& o) -> int& { return o.hough.vote_points; }),
      Field<O>("hough.refine_iterations", 0, 20,
               "least-squares refits of each plane",
               [](O& o) -> int& { return o.hough.refine_iterations; }),
      Field<O>("hough.min_plane_points", 3, 1e8,
               "least inliers of a plane, points",
               [](O& o) -> int& { return o.hough.min_plane_points; }),
      Field<O>("hough.min_plane_fraction", 0, 1,
               "least inliers of a plane, fraction of all points",
               [](O& o) -> double& { return o.hough.min_plane_fraction; }),
      Field<O>("hough.seed", 0, 9007199254740992.0,
               "seed of the vote subsample",
               [](O& o) -> uint64_t& { return o.hough.seed; }),
      Field<O>(
          "mean_shift.spatial_bandwidth_m", 0.001, 1,
          "kernel width in position, metres",
          [](O& o) -> double& { return o.mean_shift.spatial_bandwidth_m; }),
      Field<O>("mean_shift.color_bandwidth", 0.5, 1000,
               "kernel width in CIE L*a*b* (8-bit scale)",
               [](O& o) -> double& { return o.mean_shift.color_bandwidth; }),
      Field<O>("mean_shift.sample_points", 10, 1e6, "points mean shift runs on",
               [](O& o) -> int& { return o.mean_shift.sample_points; }),
      Field<O>("mean_shift.max_iterations", 1, 1000,
               "mean-shift iterations per sample",
               [](O& o) -> int& { return o.mean_shift.max_iterations; }),
      Field<O>("mean_shift.merge_bandwidths", 0.01, 5,
               "modes closer than this merge, bandwidths",
               [](O& o) -> double& { return o.mean_shift.merge_bandwidths; }),
      Field<O>("mean_shift.cutoff_bandwidths", 1, 10,
               "kernel support, bandwidths",
               [](O& o) -> double& { return o.mean_shift.cutoff_bandwidths; }),
      Field<O>("mean_shift.assign_bandwidths", 0.1, 10,
               "nearest-sample assignment radius, bandwidths",
               [](O& o) -> double& { return o.mean_shift.assign_bandwidths; }),
      Field<O>("upsample_to_color", 0, 1,
               "up-sample low-resolution organized range data (0 or 1)",
               [](O& o) -> bool& { return o.upsample_to_color; }),
      Field<O>("upsample_max_relative_jump", 1e-6, 1,
               "depth-edge test of the up-sampling, fraction of depth",
               [](O& o) -> double& { return o.upsample_max_relative_jump; }),
      Field<O>("support_max_tilt_deg", 0, 180,
               "support normal from the camera's up, degrees",
               [](O& o) -> double& { return o.support_max_tilt_deg; }),
      Field<O>("object_min_height_m", 0, 5,
               "least cluster height above the support, metres",
               [](O& o) -> double& { return o.object_min_height_m; }),
      Field<O>("object_max_height_m", 0, 10,
               "largest cluster height above the support, metres",
               [](O& o) -> double& { return o.object_max_height_m; }),
      Field<O>("max_object_face_area_m2", 0, 100,
               "a plane on an earlier one covering less is an object's face, "
               "square metres",
               [](O& o) -> double& { return o.max_object_face_area_m2; }),
      Field<O>("min_cluster_pixels", 1, 1e8,
               "smaller clusters are dropped, colour pixels",
               [](O& o) -> int& { return o.min_cluster_pixels; }),
  };
  return *table;
}

// The points of `candidates` within `tolerance` of `plane`.
std::vector<int> Inliers(const std::vector<Eigen::Vector3f>& pts,
                         const std::vector<int>& candidates,
                         const Eigen::Vector4f& plane, double tolerance) {
  std::vector<int> out;
  const Eigen::Vector3f n = plane.head<3>();
  const float d = plane[3], tol = static_cast<float>(tolerance);
  for (int i : candidates) {
    if (std::abs(n.dot(pts[i]) + d) <= tol) out.push_back(i);
  }
  return out;
}

// Up to `count` of `from`, drawn without replacement by a partial Fisher-Yates
// shuffle (order kept stable).
std::vector<int> Subsample(const std::vector<int>& from, int count,
                           std::mt19937_64& rng) {
  if (static_cast<int>(from.size()) <= count) return from;
  std::vector<int> pool = from;
  for (int k = 0; k < count; ++k) {
    std::uniform_int_distribution<size_t> pick(k, pool.size() - 1);
    std::swap(pool[k], pool[pick(rng)]);
  }
  pool.resize(count);
  std::sort(pool.begin(), pool.end());
  return pool;
}

// The fraction of `indices` (checked on a stride of at most ~4000) that lie on
// `footprint` at object height.
double FractionAbove(const std::vector<Eigen::Vector3f>& pts,
                     const std::vector<int>& indices,
                     const PlaneFootprint& footprint, double min_h,
                     double max_h) {
  if (indices.empty()) return 0.0;
  const size_t step = std::max<size_t>(1, indices.size() / 4000);
  int hit = 0, total = 0;
  for (size_t k = 0; k < indices.size(); k += step, ++total) {
    const Eigen::Vector3f& p = pts[indices[k]];
    const float h = footprint.Height(p);
    if (h >= min_h && h <= max_h && footprint.Contains(p)) ++hit;
  }
  return static_cast<double>(hit) / total;
}

// The area the points cover on `plane`: 2 cm cells of the plane holding at
// least one of them (checked on a stride of at most ~50000 points).
double CoveredAreaM2(const std::vector<Eigen::Vector3f>& pts,
                     const std::vector<int>& indices,
                     const Eigen::Vector4f& plane) {
  constexpr double kCellM = 0.02;
  const Eigen::Vector3f n = plane.head<3>();
  const Eigen::Vector3f u = n.unitOrthogonal(), v = n.cross(u);
  planes_internal::KeyIndex cells(4096);
  const size_t step = std::max<size_t>(1, indices.size() / 50000);
  for (size_t k = 0; k < indices.size(); k += step) {
    const Eigen::Vector3f& p = pts[indices[k]];
    cells.FindOrInsert(planes_internal::CellKey(
        static_cast<int64_t>(std::floor(p.dot(u) / kCellM)),
        static_cast<int64_t>(std::floor(p.dot(v) / kCellM)), 0));
  }
  return static_cast<double>(cells.size()) * kCellM * kCellM;
}

}  // namespace

absl::Status Validate(const HoughMeanShiftOptions& options) {
  if (absl::Status s = planes_internal::ValidateFields(
          Table(), options, "HoughMeanShiftOptions.");
      !s.ok()) {
    return s;
  }
  if (!(options.object_max_height_m > options.object_min_height_m)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "HoughMeanShiftOptions.object_max_height_m: ",
        options.object_max_height_m, " must exceed object_min_height_m (",
        options.object_min_height_m, ")"));
  }
  // Work budgets, known before any work: a plane's votes are its Hough cells
  // times the voting points; mean shift visits at most every sample's
  // neighbours (all samples, with wide kernels) on every iteration.
  const HoughPlaneOptions& ho = options.hough;
  const double cells = std::max(1.0, std::round(180.0 / ho.theta_step_deg)) *
                       std::max(1.0, std::round(180.0 / ho.phi_step_deg));
  const double votes = cells * ho.vote_points;
  if (votes > kMaxHoughVotes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "HoughMeanShiftOptions.hough.vote_points: ", ho.vote_points,
        " points voting into ", cells, " cells (theta_step_deg ",
        ho.theta_step_deg, ", phi_step_deg ", ho.phi_step_deg, ") are ", votes,
        " votes a plane, over the limit of ", kMaxHoughVotes,
        "; use fewer vote points or coarser bins"));
  }
  const MeanShiftOptions& mo = options.mean_shift;
  const double shifts = static_cast<double>(mo.sample_points) *
                        mo.sample_points * mo.max_iterations;
  if (shifts > kMaxMeanShiftVisits) {
    return absl::InvalidArgumentError(absl::StrCat(
        "HoughMeanShiftOptions.mean_shift.sample_points: ", mo.sample_points,
        " samples x ", mo.sample_points, " neighbours x ", mo.max_iterations,
        " iterations (max_iterations) are ", shifts,
        " kernel visits, over the limit of ", kMaxMeanShiftVisits,
        "; use fewer samples or iterations"));
  }
  return absl::OkStatus();
}

absl::Status SetHoughMeanShiftOption(HoughMeanShiftOptions& options,
                                     std::string_view name, double value) {
  return planes_internal::SetField(Table(), options, name, value,
                                   "HoughMeanShiftOptions.");
}

std::vector<OptionInfo> ListHoughMeanShiftOptions() {
  return planes_internal::ListFields(Table());
}

absl::StatusOr<PlaneSegmentation> SegmentHoughMeanShift(
    const RgbdFrame& frame, const HoughMeanShiftOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  PlaneSegmentation result;
  planes_internal::StageTimer timer(result.timings);
  absl::StatusOr<ColorPoints> aligned = planes_internal::ColorAlignedPoints(
      frame, options.upsample_to_color,
      static_cast<float>(options.upsample_max_relative_jump));
  if (!aligned.ok()) return aligned.status();
  const ColorPoints& cp = *aligned;
  const std::vector<Eigen::Vector3f>& pts = cp.points;
  const int n = static_cast<int>(pts.size());
  timer.Lap("range_to_color");

  // (1) Sequential 3D Hough planes.
  const HoughPlaneOptions& ho = options.hough;
  std::mt19937_64 rng(ho.seed);
  std::vector<char> active(n, 1);
  std::vector<std::vector<int>> plane_inliers;
  std::vector<PlaneFootprint> footprints;
  const size_t min_inliers =
      std::max<size_t>(static_cast<size_t>(ho.min_plane_points),
                       static_cast<size_t>(ho.min_plane_fraction * n));
  std::vector<int> candidates;
  for (int k = 0; k < ho.max_planes; ++k) {
    if (absl::Status s = CheckCancel("hough_planes"); !s.ok()) return s;
    candidates.clear();
    for (int i = 0; i < n; ++i) {
      if (active[i]) candidates.push_back(i);
    }
    if (candidates.size() < min_inliers) break;
    const std::vector<int> sample = Subsample(candidates, ho.vote_points, rng);
    const std::optional<planes_internal::HoughPeak> peak =
        planes_internal::StrongestHoughPlane(
            pts, sample, ho.theta_step_deg * kDegToRad,
            ho.phi_step_deg * kDegToRad, ho.rho_step_m);
    if (!peak) break;
    Eigen::Vector4f plane = peak->plane;
    // The cell's plane is as coarse as its bins: refit by least squares on its
    // inliers (first with the bin's slack added), then collect the inliers at
    // the distance threshold.
    for (int it = 0; it < ho.refine_iterations; ++it) {
      const double tol =
          ho.distance_threshold_m + (it == 0 ? 0.5 * ho.rho_step_m : 0.0);
      Eigen::Vector4f refit;
      if (!planes_internal::FitPlane(pts, Inliers(pts, candidates, plane, tol),
                                     refit))
        break;
      plane = refit;
    }
    std::vector<int> inliers =
        Inliers(pts, candidates, plane, ho.distance_threshold_m);
    if (inliers.size() < min_inliers) break;
    // A small plane standing on an earlier one is an object's face.
    bool object_face = false;
    for (const PlaneFootprint& f : footprints) {
      if (FractionAbove(pts, inliers, f, options.object_min_height_m,
                        options.object_max_height_m) >= 0.5 &&
          CoveredAreaM2(pts, inliers, plane) <
              options.max_object_face_area_m2) {
        object_face = true;
      }
    }
    if (object_face) break;
    for (int i : inliers) active[i] = 0;
    Plane out;
    out.coefficients = plane;
    out.inlier_count = static_cast<int>(inliers.size());
    out.role = PlaneRole::kBackground;
    out.outline = planes_internal::PixelOutline(cp, inliers);
    result.planes.push_back(std::move(out));
    footprints.emplace_back(plane, pts, inliers);
    plane_inliers.push_back(std::move(inliers));
  }
  if (absl::Status s = CheckCancel("hough_planes"); !s.ok()) return s;
  timer.Lap("hough_planes");

  // (2) The supporting surface: roughly horizontal, with the most remaining
  // points above it.
  std::vector<int> remaining;
  for (int i = 0; i < n; ++i) {
    if (active[i] && cp.pixel[i] >= 0) remaining.push_back(i);
  }
  int support = -1;
  {
    const double cos_tilt = std::cos(options.support_max_tilt_deg * kDegToRad);
    double best_tilted = -1.0, best_any = -1.0;
    int any = -1, first_flat = -1;
    for (size_t p = 0; p < footprints.size(); ++p) {
      const double above = FractionAbove(pts, remaining, footprints[p],
                                         options.object_min_height_m,
                                         options.object_max_height_m);
      const bool flat = -result.planes[p].coefficients.y() >= cos_tilt;
      if (flat && first_flat < 0) first_flat = static_cast<int>(p);
      if (flat && above > best_tilted) {
        best_tilted = above;
        if (above > 0.0) support = static_cast<int>(p);
      }
      if (above > best_any) {
        best_any = above;
        if (above > 0.0) any = static_cast<int>(p);
      }
    }
    if (support < 0) support = any >= 0 ? any : first_flat;
    if (support >= 0) result.planes[support].role = PlaneRole::kSupport;
  }
  std::vector<int> objects;
  std::vector<float> heights;
  for (int i : remaining) {
    if (support >= 0) {
      const float h = footprints[support].Height(pts[i]);
      if (h < options.object_min_height_m || h > options.object_max_height_m ||
          !footprints[support].Contains(pts[i])) {
        continue;
      }
      heights.push_back(h);
    } else {
      heights.push_back(0.0f);
    }
    objects.push_back(i);
  }
  timer.Lap("support");

  // (3) Mean shift in (position / spatial bandwidth, L*a*b* / colour
  // bandwidth).
  const MeanShiftOptions& mo = options.mean_shift;
  std::vector<Feature6> features(objects.size());
  if (!objects.empty()) {
    const cv::Mat rgb = ColorAsRgb(frame);
    cv::Mat gathered(1, static_cast<int>(objects.size()), CV_8UC3);
    for (size_t k = 0; k < objects.size(); ++k) {
      const int pix = cp.pixel[objects[k]];
      gathered.at<cv::Vec3b>(0, static_cast<int>(k)) =
          rgb.at<cv::Vec3b>(pix / rgb.cols, pix % rgb.cols);
    }
    cv::Mat lab;
    cv::cvtColor(gathered, lab, cv::COLOR_RGB2Lab);
    const float inv_s = static_cast<float>(1.0 / mo.spatial_bandwidth_m);
    const float inv_c = static_cast<float>(1.0 / mo.color_bandwidth);
    for (size_t k = 0; k < objects.size(); ++k) {
      const cv::Vec3b c = lab.at<cv::Vec3b>(0, static_cast<int>(k));
      features[k] << pts[objects[k]] * inv_s,
          Eigen::Vector3f(c[0], c[1], c[2]) * inv_c;
    }
  }
  std::vector<int> order(objects.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  const std::vector<int> sample_idx = Subsample(order, mo.sample_points, rng);
  std::vector<Feature6> samples;
  samples.reserve(sample_idx.size());
  for (int k : sample_idx) samples.push_back(features[k]);
  const planes_internal::MeanShiftResult ms = planes_internal::MeanShift(
      samples, {.cutoff = static_cast<float>(mo.cutoff_bandwidths),
                .max_iterations = mo.max_iterations,
                .merge_distance = static_cast<float>(mo.merge_bandwidths)});
  const std::vector<int> assigned = planes_internal::AssignToNearestSample(
      samples, ms.cluster, features, static_cast<float>(mo.assign_bandwidths));
  if (absl::Status s = CheckCancel("mean_shift"); !s.ok()) return s;
  timer.Lap("mean_shift");

  std::vector<int> point_labels(n, -1);
  std::vector<double> height_sum(ms.count, 0.0);
  std::vector<int> height_n(ms.count, 0);
  for (size_t k = 0; k < objects.size(); ++k) {
    point_labels[objects[k]] = assigned[k];
    if (assigned[k] >= 0) {
      height_sum[assigned[k]] += heights[k];
      ++height_n[assigned[k]];
    }
  }
  std::vector<std::vector<std::pair<std::string, double>>> extra(ms.count);
  for (int c = 0; c < ms.count; ++c) {
    extra[c] = {
        {"mean_height_m", height_n[c] > 0 ? height_sum[c] / height_n[c] : 0.0},
        {"mode_l", ms.modes[c][3] * mo.color_bandwidth},
        {"mode_a", ms.modes[c][4] * mo.color_bandwidth},
        {"mode_b", ms.modes[c][5] * mo.color_bandwidth}};
  }
  result.clusters = planes_internal::RankedStructures(
      cp, point_labels, ms.count, options.min_cluster_pixels,
      Modality::kHoughMeanShift, extra, result.labels);
  timer.Lap("clusters");
  return result;
}

}  // namespace discern::planes
