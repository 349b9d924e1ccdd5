#include "core/recognition/recognizer.h"

// Implementation notes.
// - Index: a list of immutable segments, each a FLANN randomized kd-forest over
// the descriptors of some
//   models. AddModel appends a segment for the new model and merges the two
//   newest segments while the older one is at most twice the newer one's size
//   (the Bentley-Saxe logarithmic method): O(log n) segments and O(log n)
//   amortized rebuild work per descriptor. RemoveModel rebuilds only the
//   segment holding the model. The whole index is a copy-on-write snapshot
//   (shared_ptr<const State>): Recognize copies the pointer under a reader lock
//   and searches without holding it, so writers never block recognition for
//   long.
// - Pose clustering is Lowe's (2004, Section 7.3) Hough transform: each match
// predicts the model's reference
//   point (its outline's box centre), orientation and log2 scale in the frame
//   and votes for the two nearest bins in each of the four dimensions. Mean
//   shift (MOPED) would need a bandwidth per dimension as well and costs more
//   per frame; the Hough transform is the paper's own method and O(matches).
// - Verification: RANSAC homography (cv::findHomography, deterministic: OpenCV
// seeds its RNG with a constant)
//   on the cluster's matches, or an affine transform when the homography fails
//   its sanity checks or the cluster has 3 matches; then all matches of the
//   model view that agree with the transform are collected and the homography
//   is refitted by least squares on them (twice), as in Lowe's top-down
//   matching.
// - Pose: PnP RANSAC on each detection's inliers (core/recognition/
//   pose_estimation.h), against the view's 3D points or, for a view without
//   them, the view's image plane made metric by the frame's depth.

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/common/parallel.h"
#include "core/common/status_macros.h"
#include "core/geometry/range_projection.h"
#include "core/recognition/pose_estimation.h"
#include "opencv2/calib3d.hpp"
#include "opencv2/flann.hpp"
#include "opencv2/imgproc.hpp"

namespace discern::recognition {
namespace {

// One database descriptor's origin.
struct Ref {
  int64_t model_id = 0;
  int32_t view = 0;
  int32_t keypoint = 0;
};

struct Segment {
  cv::Mat descriptors;  // CV_32F rows, owned (FLANN keeps a reference)
  std::vector<Ref> refs;
  std::vector<int64_t> model_ids;
  mutable std::unique_ptr<cv::flann::Index>
      index;  // searches are read-only on the trees
};

struct ViewGeometry {
  cv::Point2f center;    // the outline's box centre, the Hough reference point
  float size_px = 0.0f;  // the outline box's larger side
  // The centroid of the view's finite points_3d, the origin of its pose frame
  // (PoseSource::kModelPoints); NaN without any.
  Eigen::Vector3f points_centroid =
      Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
};

struct ModelEntry {
  std::shared_ptr<const ObjectModel> model;
  std::string label;
  std::vector<ViewGeometry> geometry;
};

// FLANN's kd-tree construction draws from std::rand (and cv::theRNG): builds
// are serialized and reseeded with a constant so that the same models give the
// same trees in every process. This reseeds the process-wide std::rand;
// nothing else in discern uses it.
absl::Mutex flann_build_mu;

absl::StatusOr<std::shared_ptr<const Segment>> BuildSegment(
    std::vector<std::pair<std::shared_ptr<const ObjectModel>, int64_t>> models,
    int trees) {
  auto seg = std::make_shared<Segment>();
  int rows = 0;
  for (const auto& [m, id] : models) rows += m->KeypointCount();
  seg->descriptors.create(rows, 128, CV_32F);
  seg->refs.reserve(rows);
  int r = 0;
  for (const auto& [m, id] : models) {
    seg->model_ids.push_back(id);
    for (size_t v = 0; v < m->views.size(); ++v) {
      const TrainingView& view = m->views[v];
      view.descriptors.copyTo(
          seg->descriptors.rowRange(r, r + view.descriptors.rows));
      for (int k = 0; k < view.descriptors.rows; ++k) {
        seg->refs.push_back(
            {id, static_cast<int32_t>(v), static_cast<int32_t>(k)});
      }
      r += view.descriptors.rows;
    }
  }
  try {
    absl::MutexLock lock(&flann_build_mu);
    cvflann::seed_random(20040101u);
    cv::theRNG().state = 20040101u;
    seg->index = std::make_unique<cv::flann::Index>(
        seg->descriptors, cv::flann::KDTreeIndexParams(trees));
  } catch (const cv::Exception& e) {
    return absl::InternalError(
        absl::StrCat("FLANN index build failed: ", e.what()));
  }
  return std::shared_ptr<const Segment>(std::move(seg));
}

ViewGeometry GeometryOf(const TrainingView& v) {
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Eigen::Vector2f& p : v.outline) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  ViewGeometry g{cv::Point2f((x0 + x1) / 2, (y0 + y1) / 2),
                 std::max({x1 - x0, y1 - y0, 1.0f})};
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (const Eigen::Vector3f& p : v.points_3d) {
    if (!p.allFinite()) continue;
    sum += p.cast<double>();
    ++n;
  }
  if (n > 0) g.points_centroid = (sum / n).cast<float>();
  return g;
}

// ---- options table ----

enum class Kind { kInt, kDouble, kBool };

struct OptionEntry {
  const char* name;
  const char* doc;  // with the unit; the range is in min/max
  Kind kind;
  double min;
  double max;
  bool min_exclusive;
  std::function<void*(RecognizeOptions&)> field;
};

const std::vector<OptionEntry>& OptionTable() {
  static const auto* table = new std::vector<OptionEntry>{
      {"ratio_threshold",
       "Lowe's ratio test: keep a match when d1 < ratio * d2.", Kind::kDouble,
       0, 1, true,
       [](RecognizeOptions& o) -> void* { return &o.ratio_threshold; }},
      {"flann_checks", "leaves visited per kd-tree search.", Kind::kInt, 1,
       10000, false,
       [](RecognizeOptions& o) -> void* { return &o.flann_checks; }},
      {"knn", "neighbours retrieved per descriptor.", Kind::kInt, 2, 16, false,
       [](RecognizeOptions& o) -> void* { return &o.knn; }},
      {"region_dilation_px", "dilation of candidate-region masks, pixels.",
       Kind::kInt, 0, 200, false,
       [](RecognizeOptions& o) -> void* { return &o.region_dilation_px; }},
      {"use_candidate_regions",
       "restrict SIFT to the given structures (1) or use the whole image (0).",
       Kind::kBool, 0, 1, false,
       [](RecognizeOptions& o) -> void* { return &o.use_candidate_regions; }},
      {"orientation_bin_deg", "Hough orientation bin width, degrees.",
       Kind::kDouble, 1, 180, false,
       [](RecognizeOptions& o) -> void* { return &o.orientation_bin_deg; }},
      {"scale_bin_factor", "Hough scale bin width as a factor.", Kind::kDouble,
       1, 8, true,
       [](RecognizeOptions& o) -> void* { return &o.scale_bin_factor; }},
      {"position_bin_fraction",
       "Hough position bin width, fraction of the model size.", Kind::kDouble,
       0, 2, true,
       [](RecognizeOptions& o) -> void* { return &o.position_bin_fraction; }},
      {"min_cluster_votes", "matches a pose cluster needs.", Kind::kInt, 3,
       1000, false,
       [](RecognizeOptions& o) -> void* { return &o.min_cluster_votes; }},
      {"ransac_reprojection_px", "RANSAC inlier distance, pixels.",
       Kind::kDouble, 0, 100, true,
       [](RecognizeOptions& o) -> void* { return &o.ransac_reprojection_px; }},
      {"ransac_iterations", "RANSAC iterations.", Kind::kInt, 10, 100000, false,
       [](RecognizeOptions& o) -> void* { return &o.ransac_iterations; }},
      {"min_inliers", "inliers a detection needs.", Kind::kInt, 4, 10000, false,
       [](RecognizeOptions& o) -> void* { return &o.min_inliers; }},
      {"max_scale_change", "the model may appear 1/x to x times its size.",
       Kind::kDouble, 1, 100, false,
       [](RecognizeOptions& o) -> void* { return &o.max_scale_change; }},
      {"confidence_half_inliers", "inliers at which confidence = 0.5.",
       Kind::kDouble, 0, 10000, true,
       [](RecognizeOptions& o) -> void* { return &o.confidence_half_inliers; }},
      {"min_confidence", "detections below are dropped.", Kind::kDouble, 0, 1,
       false, [](RecognizeOptions& o) -> void* { return &o.min_confidence; }},
      {"max_detections", "detections returned at most.", Kind::kInt, 1, 1000,
       false, [](RecognizeOptions& o) -> void* { return &o.max_detections; }},
      {"max_instances_per_model", "instances of one model at most.", Kind::kInt,
       1, 100, false,
       [](RecognizeOptions& o) -> void* { return &o.max_instances_per_model; }},
      {"min_depth_points", "range points needed for the 3D centroid.",
       Kind::kInt, 1, 1e6, false,
       [](RecognizeOptions& o) -> void* { return &o.min_depth_points; }},
      {"double_max_region_px",
       "search areas (small regions' crops, or the whole image) with a larger "
       "side up to this are doubled before SIFT, pixels.",
       Kind::kInt, 0, 100000, false,
       [](RecognizeOptions& o) -> void* { return &o.double_max_region_px; }},
      {"max_doubled_area_fraction",
       "the doubled crops' pixels at most, as a fraction of the frame's "
       "(regions in their given order).",
       Kind::kDouble, 0, 16, false,
       [](RecognizeOptions& o) -> void* {
         return &o.max_doubled_area_fraction;
       }},
      {"parallel_areas",
       "run SIFT on several search areas in parallel (1) or in turn (0).",
       Kind::kBool, 0, 1, false,
       [](RecognizeOptions& o) -> void* { return &o.parallel_areas; }},
      {"estimate_pose",
       "6-DoF pose per detection from the model's or the frame's depth (1) "
       "or none (0).",
       Kind::kBool, 0, 1, false,
       [](RecognizeOptions& o) -> void* { return &o.estimate_pose; }},
      {"pose.ransac_reprojection_px", "PnP RANSAC inlier distance, pixels.",
       Kind::kDouble, 0, 100, true,
       [](RecognizeOptions& o) -> void* {
         return &o.pose.ransac_reprojection_px;
       }},
      {"pose.ransac_iterations", "PnP RANSAC iterations.", Kind::kInt, 10,
       100000, false,
       [](RecognizeOptions& o) -> void* { return &o.pose.ransac_iterations; }},
      {"pose.min_inliers",
       "2D-3D correspondences and PnP inliers a pose needs.", Kind::kInt, 6,
       10000, false,
       [](RecognizeOptions& o) -> void* { return &o.pose.min_inliers; }},
      {"pose.depth_search_px",
       "radius searched for a range reading around an inlier, pixels.",
       Kind::kInt, 0, 10, false,
       [](RecognizeOptions& o) -> void* { return &o.pose.depth_search_px; }},
      {"pose.max_plane_rms_m",
       "a planar model's fit to the frame's depth may leave this RMS residual "
       "at most, metres.",
       Kind::kDouble, 0, 1, true,
       [](RecognizeOptions& o) -> void* { return &o.pose.max_plane_rms_m; }},
      {"sift.max_features", "strongest SIFT features kept, 0 = all.",
       Kind::kInt, 0, 100000, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.max_features; }},
      {"sift.octave_layers", "SIFT scales per octave.", Kind::kInt, 1, 8, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.octave_layers; }},
      {"sift.contrast_threshold", "SIFT DoG contrast threshold.", Kind::kDouble,
       0, 1, true,
       [](RecognizeOptions& o) -> void* { return &o.sift.contrast_threshold; }},
      {"sift.edge_threshold", "SIFT edge (curvature ratio) threshold.",
       Kind::kDouble, 1, 100, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.edge_threshold; }},
      {"sift.double_image",
       "allow Lowe's doubling before SIFT's first octave where "
       "double_max_region_px says (1) or never double (0, the fast mode).",
       Kind::kBool, 0, 1, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.double_image; }},
      {"sift.sigma", "SIFT base blur, pixels.", Kind::kDouble, 0.5, 5, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.sigma; }},
      {"sift.max_pixels",
       "pixels of SIFT's first octave at most; a larger search area is "
       "scaled down first (bounds one uninterruptible SIFT call).",
       Kind::kInt, 65536, 8388608, false,
       [](RecognizeOptions& o) -> void* { return &o.sift.max_pixels; }},
  };
  return *table;
}

double ReadField(const OptionEntry& e, RecognizeOptions& o) {
  void* p = e.field(o);
  switch (e.kind) {
    case Kind::kInt:
      return *static_cast<int*>(p);
    case Kind::kDouble:
      return *static_cast<double*>(p);
    case Kind::kBool:
      return *static_cast<bool*>(p) ? 1.0 : 0.0;
  }
  return 0.0;
}

absl::Status CheckRange(const OptionEntry& e, double value) {
  const bool low_ok = e.min_exclusive ? value > e.min : value >= e.min;
  if (!std::isfinite(value) || !low_ok || value > e.max) {
    return absl::InvalidArgumentError(
        absl::StrCat(e.name, " must be in ", e.min_exclusive ? "(" : "[", e.min,
                     ", ", e.max, "], got ", value));
  }
  if (e.kind != Kind::kDouble && value != std::floor(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat(e.name, " must be a whole number, got ", value));
  }
  return absl::OkStatus();
}

// ---- geometry helpers ----

cv::Point2f Apply(const cv::Matx33d& h, const cv::Point2f& p) {
  const double w = h(2, 0) * p.x + h(2, 1) * p.y + h(2, 2);
  return {static_cast<float>((h(0, 0) * p.x + h(0, 1) * p.y + h(0, 2)) / w),
          static_cast<float>((h(1, 0) * p.x + h(1, 1) * p.y + h(1, 2)) / w)};
}

double SignedArea(const std::vector<cv::Point2f>& poly) {
  double a = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const cv::Point2f& p = poly[i];
    const cv::Point2f& q = poly[(i + 1) % poly.size()];
    a += static_cast<double>(p.x) * q.y - static_cast<double>(q.x) * p.y;
  }
  return a / 2.0;
}

// A homography is plausible when it maps the model's box to a convex quad of
// the same orientation, in front of the camera (w > 0 at every corner), at a
// scale within the allowed change, and not too anisotropic.
bool PlausibleHomography(const cv::Matx33d& h, const ViewGeometry& g,
                         double max_scale_change) {
  const float hw = g.size_px / 2;
  const std::vector<cv::Point2f> box = {{g.center.x - hw, g.center.y - hw},
                                        {g.center.x + hw, g.center.y - hw},
                                        {g.center.x + hw, g.center.y + hw},
                                        {g.center.x - hw, g.center.y + hw}};
  std::vector<cv::Point2f> quad;
  for (const cv::Point2f& p : box) {
    const double w = h(2, 0) * p.x + h(2, 1) * p.y + h(2, 2);
    if (!(w > 0.0)) return false;
    quad.push_back(Apply(h, p));
  }
  for (const cv::Point2f& p : quad) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return false;
  }
  if (!cv::isContourConvex(quad)) return false;
  const double model_area = SignedArea(box);
  const double area = SignedArea(quad);
  if (area * model_area <= 0.0) return false;  // mirrored
  const double ratio = area / model_area;
  const double max_area = max_scale_change * max_scale_change;
  if (ratio > max_area || ratio < 1.0 / max_area) return false;
  // Side lengths may not differ by more than a factor 4 from each other (strong
  // perspective or shear).
  double lo = std::numeric_limits<double>::max(), hi = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    const double len = cv::norm(quad[(i + 1) % 4] - quad[i]);
    lo = std::min(lo, len);
    hi = std::max(hi, len);
  }
  return hi <= 4.0 * lo;
}

struct Match {
  int query = 0;  // scene keypoint index
  Ref ref;
  float distance = 0.0f;
};

// Rasterizes the quad into a mask over `roi` (frame pixels).
cv::Mat QuadMask(const std::vector<cv::Point2f>& quad, const cv::Rect& roi) {
  cv::Mat mask = cv::Mat::zeros(roi.size(), CV_8UC1);
  std::vector<cv::Point> pts;
  for (const cv::Point2f& p : quad) {
    pts.emplace_back(static_cast<int>(std::lround(p.x - roi.x)),
                     static_cast<int>(std::lround(p.y - roi.y)));
  }
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  return mask;
}

float Percentile(std::vector<float>& v, double q) {
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + i, v.end());
  return v[i];
}

// A depth image on the colour grid (CV_32FC1, 0 = no reading) inside `roi`
// (zero outside): per pixel the nearest of the range points that project into
// it.
cv::Mat DepthOnColorGrid(const std::vector<Eigen::Vector3f>& points,
                         const std::vector<Eigen::Vector2f>& pixels, int width,
                         int height, const cv::Rect& roi) {
  cv::Mat depth = cv::Mat::zeros(height, width, CV_32FC1);
  const float x0 = static_cast<float>(roi.x), x1 = x0 + roi.width;
  const float y0 = static_cast<float>(roi.y), y1 = y0 + roi.height;
  for (size_t i = 0; i < points.size(); ++i) {
    // Rounds to the nearest pixel: u = floor(x + 0.5); NaN fails the tests.
    const float x = pixels[i].x() + 0.5f, y = pixels[i].y() + 0.5f;
    if (!(x >= x0 && x < x1 && y >= y0 && y < y1)) continue;
    if (!(points[i].z() > 0.0f)) continue;
    float& z = depth.at<float>(static_cast<int>(y), static_cast<int>(x));
    if (z == 0.0f || points[i].z() < z) z = points[i].z();
  }
  return depth;
}

// The reading at the pixel holding `p`, or else the nearest one within
// `radius` pixels; 0 for none.
float DepthNear(const cv::Mat& depth, const cv::Point2f& p, int radius) {
  const int u = static_cast<int>(std::lround(p.x)),
            v = static_cast<int>(std::lround(p.y));
  float best = 0.0f;
  int best_d2 = std::numeric_limits<int>::max();
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const int x = u + dx, y = v + dy, d2 = dx * dx + dy * dy;
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      const float z = depth.at<float>(y, x);
      if (z > 0.0f && d2 < best_d2) {
        best = z;
        best_d2 = d2;
      }
    }
  }
  return best;
}

// One detection's inlier correspondences: model keypoint -> frame pixel.
struct InlierPairs {
  std::vector<int> model_keypoint;
  std::vector<cv::Point2f> frame_px;
};

// The detection's pose from the view's own 3D points (origin at their
// centroid), or else from the frame's depth with the view taken as a plane;
// nullopt when neither gives one. `frame_depth` returns the depth on the
// colour grid (empty without range data), built on first use.
absl::StatusOr<std::optional<ObjectPose>> DetectionPose(
    const TrainingView& view, const ViewGeometry& g, const InlierPairs& pairs,
    const std::function<const cv::Mat&()>& frame_depth,
    const CameraIntrinsics& intrinsics, const PoseOptions& options) {
  std::vector<Eigen::Vector2f> image_points;
  for (const cv::Point2f& p : pairs.frame_px)
    image_points.emplace_back(p.x, p.y);
  if (!view.points_3d.empty() && g.points_centroid.allFinite()) {
    std::vector<Eigen::Vector3f> object_points;
    for (int k : pairs.model_keypoint)
      object_points.push_back(view.points_3d[k] - g.points_centroid);
    DISCERN_ASSIGN_OR_RETURN(
        std::optional<ObjectPose> pose,
        EstimatePosePnP(object_points, image_points, intrinsics, options));
    if (pose.has_value()) return pose;
  }
  const cv::Mat& depth = frame_depth();
  if (depth.empty()) return std::nullopt;
  std::vector<Eigen::Vector2f> model_px;
  std::vector<Eigen::Vector3f> camera_points;
  for (size_t i = 0; i < pairs.frame_px.size(); ++i) {
    const cv::Point2f& m = view.keypoints[pairs.model_keypoint[i]].pt;
    model_px.emplace_back(m.x - g.center.x, m.y - g.center.y);
    const float z =
        DepthNear(depth, pairs.frame_px[i], options.depth_search_px);
    Eigen::Vector3f point =
        Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    if (z > 0.0f) {
      point =
          intrinsics.BackProject({pairs.frame_px[i].x, pairs.frame_px[i].y}, z)
              .cast<float>();
    }
    camera_points.push_back(point);
  }
  DISCERN_ASSIGN_OR_RETURN(
      std::optional<PlaneFit> plane,
      FitModelPlane(model_px, camera_points, options.min_inliers));
  if (!plane.has_value() || plane->rms_m > options.max_plane_rms_m)
    return std::nullopt;
  std::vector<Eigen::Vector3f> object_points;
  for (const Eigen::Vector2f& m : model_px)
    object_points.emplace_back(static_cast<float>(plane->scale) * m.x(),
                               static_cast<float>(plane->scale) * m.y(), 0.0f);
  DISCERN_ASSIGN_OR_RETURN(
      std::optional<ObjectPose> pose,
      EstimatePosePnP(object_points, image_points, intrinsics, options));
  if (!pose.has_value()) return std::nullopt;
  pose->source = PoseSource::kFramePlane;
  pose->model_scale_m_per_px = plane->scale;
  return pose;
}

absl::Status ValidateRegion(const Structure& s, size_t i, int w, int h) {
  const PixelBox& b = s.box;
  if (b.empty() || b.x_min < 0 || b.y_min < 0 || b.x_max >= w || b.y_max >= h) {
    return absl::InvalidArgumentError(
        absl::StrCat("candidate_regions[", i, "].box is empty or leaves the ",
                     w, "x", h, " image"));
  }
  if (!s.mask.empty() &&
      (s.mask.type() != CV_8UC1 || s.mask.cols != b.width() ||
       s.mask.rows != b.height())) {
    return absl::InvalidArgumentError(
        absl::StrCat("candidate_regions[", i,
                     "].mask must be empty or CV_8UC1 of the box's size"));
  }
  return absl::OkStatus();
}

// One part of the frame that SIFT runs on: a crop, the mask of the pixels
// whose keypoints are kept (crop-sized, empty = all) and whether the crop is
// doubled before the first octave.
struct SearchArea {
  cv::Rect crop;
  cv::Mat mask;
  bool doubled = false;
};

// Lowe's doubling for an area whose larger side is `size` (after dilation).
bool DoubleArea(const cv::Size& size, const RecognizeOptions& options) {
  return options.sift.double_image &&
         std::max(size.width, size.height) <= options.double_max_region_px;
}

// Margin around a crop's mask so that descriptors near the mask's border see
// the same pixels as on the whole image.
constexpr int kCropMarginPx = 16;

cv::Rect WithMargin(const cv::Rect& r, int width, int height) {
  return cv::Rect(r.x - kCropMarginPx, r.y - kCropMarginPx,
                  r.width + 2 * kCropMarginPx, r.height + 2 * kCropMarginPx) &
         cv::Rect(0, 0, width, height);
}

// The search areas of candidate regions. Each region's mask (or box) is
// dilated by region_dilation_px. Small regions (DoubleArea) become one doubled
// area each, on their own crop, owning their pixels in region order (a pixel is
// searched once), while their crops fit in max_doubled_area_fraction of the
// frame; the rest of the regions' pixels form one undoubled area on the crop
// that holds them.
std::vector<SearchArea> RegionAreas(const std::vector<Structure>& regions,
                                    int width, int height,
                                    const RecognizeOptions& options) {
  const int d = options.region_dilation_px;
  const cv::Rect image(0, 0, width, height);
  const cv::Mat kernel =
      d > 0 ? cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                        cv::Size(2 * d + 1, 2 * d + 1))
            : cv::Mat();
  cv::Mat claimed = cv::Mat::zeros(height, width, CV_8UC1);  // doubled areas
  cv::Mat rest = cv::Mat::zeros(height, width, CV_8UC1);     // the others
  std::vector<SearchArea> areas;
  // The doubled crops' pixels so far, against the budget.
  const double budget_px =
      options.max_doubled_area_fraction * static_cast<double>(width) * height;
  double doubled_px = 0.0;
  for (const Structure& s : regions) {
    const cv::Rect box(s.box.x_min, s.box.y_min, s.box.width(), s.box.height());
    const cv::Rect grown =
        cv::Rect(box.x - d, box.y - d, box.width + 2 * d, box.height + 2 * d) &
        image;
    cv::Mat local = cv::Mat::zeros(grown.size(), CV_8UC1);
    const cv::Rect inner = box - grown.tl();
    if (s.mask.empty()) {
      local(inner).setTo(255);
    } else {
      s.mask.copyTo(local(inner));
    }
    if (d > 0) cv::dilate(local, local, kernel);
    const cv::Rect bound = cv::boundingRect(local);
    if (bound.area() == 0) continue;
    const cv::Rect bound_crop = WithMargin(bound + grown.tl(), width, height);
    if (!DoubleArea(bound.size(), options) ||
        doubled_px + bound_crop.area() > budget_px) {
      cv::Mat dst = rest(grown);
      cv::bitwise_or(dst, local, dst);
      continue;
    }
    // Pixels an earlier doubled area searched are not searched again.
    cv::Mat taken = claimed(grown);
    local.setTo(0, taken);
    const cv::Rect own = cv::boundingRect(local);
    if (own.area() == 0) continue;
    cv::bitwise_or(taken, local, taken);
    SearchArea a;
    a.crop = WithMargin(own + grown.tl(), width, height);
    a.mask = cv::Mat::zeros(a.crop.size(), CV_8UC1);
    const cv::Rect dst = grown & a.crop;
    local(dst - grown.tl()).copyTo(a.mask(dst - a.crop.tl()));
    a.doubled = true;
    doubled_px += a.crop.area();
    areas.push_back(std::move(a));
  }
  rest.setTo(0, claimed);
  const cv::Rect bound = cv::boundingRect(rest);
  if (bound.area() > 0) {
    SearchArea a;
    a.crop = WithMargin(bound, width, height);
    a.mask = rest(a.crop).clone();
    a.doubled = false;
    areas.push_back(std::move(a));
  }
  return areas;
}

// SIFT on every area (in parallel when parallel_areas), keypoints in frame
// pixels, concatenated in area order; sift.max_features then keeps the
// strongest over all areas.
absl::StatusOr<SiftFeatures> ExtractAreas(const cv::Mat& gray,
                                          const std::vector<SearchArea>& areas,
                                          const RecognizeOptions& options) {
  std::vector<absl::StatusOr<SiftFeatures>> found(
      areas.size(), absl::InternalError("not run"));
  auto run = [&](size_t i) {
    // A cancelled analysis extracts no more areas.
    if (absl::Status s = CheckCancel("recognition"); !s.ok()) {
      found[i] = s;
      return;
    }
    SiftOptions o = options.sift;
    o.double_image = areas[i].doubled;
    o.max_features = 0;
    found[i] = ExtractSift(gray(areas[i].crop), areas[i].mask, o);
  };
  if (options.parallel_areas && areas.size() > 1) {
    // On std::thread (core/common/parallel.h), not cv::parallel_for_: the
    // hand-over of `areas` and `found` is then visible to ThreadSanitizer
    // (OpenCV's pool is an uninstrumented library). As many threads as
    // OpenCV's parallel_for_ would use (cv::getNumThreads()).
    ParallelFor(static_cast<int>(areas.size()), cv::getNumThreads(),
                [&](int i) { run(static_cast<size_t>(i)); });
  } else {
    for (size_t i = 0; i < areas.size(); ++i) run(i);
  }
  SiftFeatures out;
  std::vector<cv::Mat> descriptors;
  for (size_t i = 0; i < areas.size(); ++i) {
    if (!found[i].ok()) return found[i].status();
    const cv::Point2f offset(static_cast<float>(areas[i].crop.x),
                             static_cast<float>(areas[i].crop.y));
    for (cv::KeyPoint k : found[i]->keypoints) {
      k.pt += offset;
      out.keypoints.push_back(k);
    }
    if (!found[i]->keypoints.empty())
      descriptors.push_back(found[i]->descriptors);
  }
  if (descriptors.empty()) {
    out.descriptors = cv::Mat(0, 128, CV_32F);
  } else {
    cv::vconcat(descriptors, out.descriptors);
  }
  KeepStrongest(out, options.sift.max_features);
  return out;
}

}  // namespace

struct Recognizer::State {
  std::map<int64_t, ModelEntry> models;
  std::vector<std::shared_ptr<const Segment>> segments;
  int descriptor_count = 0;
};

absl::Status Validate(const RecognizeOptions& options) {
  RecognizeOptions copy = options;
  for (const OptionEntry& e : OptionTable())
    DISCERN_RETURN_IF_ERROR(CheckRange(e, ReadField(e, copy)));
  return absl::OkStatus();
}

absl::Status SetRecognizeOption(RecognizeOptions& options,
                                std::string_view name, double value) {
  for (const OptionEntry& e : OptionTable()) {
    if (name != e.name) continue;
    DISCERN_RETURN_IF_ERROR(CheckRange(e, value));
    void* p = e.field(options);
    switch (e.kind) {
      case Kind::kInt:
        *static_cast<int*>(p) = static_cast<int>(value);
        break;
      case Kind::kDouble:
        *static_cast<double*>(p) = value;
        break;
      case Kind::kBool:
        *static_cast<bool*>(p) = value != 0.0;
        break;
    }
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown recognition option \"", std::string(name),
                   "\" (see ListRecognizeOptions())"));
}

std::vector<OptionInfo> ListRecognizeOptions() {
  RecognizeOptions defaults;
  std::vector<OptionInfo> out;
  for (const OptionEntry& e : OptionTable()) {
    out.push_back({e.name, ReadField(e, defaults), e.min, e.max,
                   e.kind != Kind::kDouble, e.doc, e.min_exclusive});
  }
  return out;
}

absl::Status Validate(const RecognizerOptions& options) {
  if (options.kdtree_count < 1 || options.kdtree_count > 16) {
    return absl::InvalidArgumentError(absl::StrCat(
        "kdtree_count must be in [1, 16], got ", options.kdtree_count));
  }
  return absl::OkStatus();
}

Recognizer::Recognizer(const RecognizerOptions& options)
    : options_(options), state_(std::make_shared<const State>()) {}

Recognizer::~Recognizer() = default;

absl::StatusOr<std::unique_ptr<Recognizer>> Recognizer::Create(
    const RecognizerOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  return std::unique_ptr<Recognizer>(new Recognizer(options));
}

absl::Status Recognizer::AddModel(const ObjectModel& model) {
  return AddModels({model});
}

absl::Status Recognizer::AddModels(const std::vector<ObjectModel>& models) {
  for (size_t i = 0; i < models.size(); ++i) {
    if (absl::Status s = Validate(models[i]); !s.ok()) {
      return models.size() == 1 ? s
                                : absl::InvalidArgumentError(absl::StrCat(
                                      "models[", i, "]: ", s.message()));
    }
    if (models[i].id == 0) {
      return absl::InvalidArgumentError(
          "model.id must be non-zero (store the model first)");
    }
  }
  if (models.empty()) return absl::OkStatus();
  absl::MutexLock write_lock(&write_mu_);
  std::shared_ptr<const State> old;
  {
    absl::ReaderMutexLock lock(&mu_);
    old = state_;
  }
  auto next = std::make_shared<State>(*old);
  std::vector<std::pair<std::shared_ptr<const ObjectModel>, int64_t>> added;
  for (const ObjectModel& model : models) {
    if (next->models.count(model.id) != 0) {
      return absl::AlreadyExistsError(
          absl::StrCat("model id ", model.id, " is already in the recognizer"));
    }
    ModelEntry entry;
    entry.model = std::make_shared<const ObjectModel>(model);
    entry.label = model.label;
    for (const TrainingView& v : model.views) {
      entry.geometry.push_back(GeometryOf(v));
    }
    added.emplace_back(entry.model, model.id);
    next->models.emplace(model.id, std::move(entry));
    next->descriptor_count += model.KeypointCount();
  }
  DISCERN_ASSIGN_OR_RETURN(
      std::shared_ptr<const Segment> seg,
      BuildSegment(std::move(added), options_.kdtree_count));
  next->segments.push_back(std::move(seg));
  // Bentley-Saxe: merge while the previous segment is not much larger than the
  // newest.
  while (next->segments.size() >= 2) {
    const auto& a = next->segments[next->segments.size() - 2];
    const auto& b = next->segments.back();
    if (a->descriptors.rows > 2 * b->descriptors.rows) break;
    std::vector<std::pair<std::shared_ptr<const ObjectModel>, int64_t>> members;
    for (const auto& s : {a, b}) {
      for (int64_t id : s->model_ids) {
        members.emplace_back(next->models.at(id).model, id);
      }
    }
    DISCERN_ASSIGN_OR_RETURN(
        std::shared_ptr<const Segment> merged,
        BuildSegment(std::move(members), options_.kdtree_count));
    next->segments.pop_back();
    next->segments.back() = std::move(merged);
  }
  absl::MutexLock lock(&mu_);
  state_ = std::move(next);
  return absl::OkStatus();
}

absl::Status Recognizer::RemoveModel(int64_t model_id) {
  absl::MutexLock write_lock(&write_mu_);
  std::shared_ptr<const State> old;
  {
    absl::ReaderMutexLock lock(&mu_);
    old = state_;
  }
  auto it = old->models.find(model_id);
  if (it == old->models.end()) {
    return absl::NotFoundError(
        absl::StrCat("model id ", model_id, " is not in the recognizer"));
  }
  auto next = std::make_shared<State>(*old);
  next->descriptor_count -= it->second.model->KeypointCount();
  next->models.erase(model_id);
  for (size_t s = 0; s < next->segments.size(); ++s) {
    const auto& ids = next->segments[s]->model_ids;
    if (std::find(ids.begin(), ids.end(), model_id) == ids.end()) continue;
    std::vector<std::pair<std::shared_ptr<const ObjectModel>, int64_t>> members;
    for (int64_t id : ids) {
      if (id != model_id) members.emplace_back(next->models.at(id).model, id);
    }
    if (members.empty()) {
      next->segments.erase(next->segments.begin() + static_cast<long>(s));
    } else {
      DISCERN_ASSIGN_OR_RETURN(
          next->segments[s],
          BuildSegment(std::move(members), options_.kdtree_count));
    }
    break;
  }
  absl::MutexLock lock(&mu_);
  state_ = std::move(next);
  return absl::OkStatus();
}

absl::Status Recognizer::RenameModel(int64_t model_id,
                                     const std::string& label) {
  if (label.empty() || label.size() > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("label: must have 1 to 256 bytes, got ", label.size()));
  }
  absl::MutexLock write_lock(&write_mu_);
  std::shared_ptr<const State> old;
  {
    absl::ReaderMutexLock lock(&mu_);
    old = state_;
  }
  if (old->models.count(model_id) == 0) {
    return absl::NotFoundError(
        absl::StrCat("model id ", model_id, " is not in the recognizer"));
  }
  auto next = std::make_shared<State>(*old);
  next->models.at(model_id).label = label;
  absl::MutexLock lock(&mu_);
  state_ = std::move(next);
  return absl::OkStatus();
}

std::vector<int64_t> Recognizer::ModelIds() const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<int64_t> ids;
  for (const auto& [id, e] : state_->models) ids.push_back(id);
  return ids;
}

int Recognizer::ModelCount() const {
  absl::ReaderMutexLock lock(&mu_);
  return static_cast<int>(state_->models.size());
}

int Recognizer::DescriptorCount() const {
  absl::ReaderMutexLock lock(&mu_);
  return state_->descriptor_count;
}

int Recognizer::SegmentCount() const {
  absl::ReaderMutexLock lock(&mu_);
  return static_cast<int>(state_->segments.size());
}

absl::StatusOr<std::vector<Detection>> Recognizer::Recognize(
    const RgbdFrame& frame, const RecognizeOptions& options,
    const std::vector<Structure>* candidate_regions) const {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  DISCERN_RETURN_IF_ERROR(Validate(frame));
  const int width = frame.color_intrinsics.width,
            height = frame.color_intrinsics.height;
  const bool use_regions = candidate_regions != nullptr &&
                           !candidate_regions->empty() &&
                           options.use_candidate_regions;
  if (candidate_regions != nullptr) {
    for (size_t i = 0; i < candidate_regions->size(); ++i) {
      DISCERN_RETURN_IF_ERROR(
          ValidateRegion((*candidate_regions)[i], i, width, height));
    }
  }
  std::shared_ptr<const State> state;
  {
    absl::ReaderMutexLock lock(&mu_);
    state = state_;
  }
  std::vector<Detection> detections;
  if (state->models.empty()) return detections;

  // 1. SIFT on the search areas (the whole image, or the candidate regions),
  // each doubled when it is small enough.
  const cv::Mat gray = ColorAsGray(frame);
  const std::vector<SearchArea> areas =
      use_regions ? RegionAreas(*candidate_regions, width, height, options)
                  : std::vector<SearchArea>{
                        {cv::Rect(0, 0, width, height), cv::Mat(),
                         DoubleArea(cv::Size(width, height), options)}};
  if (areas.empty()) return detections;
  DISCERN_ASSIGN_OR_RETURN(SiftFeatures scene,
                           ExtractAreas(gray, areas, options));
  const int n_query = static_cast<int>(scene.keypoints.size());
  if (n_query == 0) return detections;

  DISCERN_RETURN_IF_ERROR(CheckCancel("recognition"));
  // 2. k-NN over every segment, merged into the global k nearest; ratio test
  // against the nearest neighbour from another model.
  const int k = options.knn;
  std::vector<std::vector<std::pair<float, Ref>>> neighbours(n_query);
  try {
    for (const auto& seg : state->segments) {
      const int kk = std::min(k, seg->descriptors.rows);
      cv::Mat indices, dists;
      seg->index->knnSearch(scene.descriptors, indices, dists, kk,
                            cv::flann::SearchParams(options.flann_checks));
      for (int q = 0; q < n_query; ++q) {
        for (int j = 0; j < kk; ++j) {
          const int idx = indices.at<int>(q, j);
          if (idx < 0 || idx >= seg->descriptors.rows) continue;
          neighbours[q].emplace_back(
              std::sqrt(std::max(0.0f, dists.at<float>(q, j))), seg->refs[idx]);
        }
      }
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("FLANN search failed: ", e.what()));
  }
  std::vector<Match> matches;
  for (int q = 0; q < n_query; ++q) {
    auto& nb = neighbours[q];
    if (nb.empty()) continue;
    std::sort(nb.begin(), nb.end(), [](const auto& a, const auto& b) {
      return std::tie(a.first, a.second.model_id, a.second.view,
                      a.second.keypoint) < std::tie(b.first, b.second.model_id,
                                                    b.second.view,
                                                    b.second.keypoint);
    });
    if (static_cast<int>(nb.size()) > k) nb.resize(k);
    const float d1 = nb[0].first;
    float d2 = std::numeric_limits<float>::infinity();
    if (nb.size() > 1) d2 = nb.back().first;
    for (size_t j = 1; j < nb.size(); ++j) {
      if (nb[j].second.model_id != nb[0].second.model_id) {
        d2 = nb[j].first;
        break;
      }
    }
    if (d1 < options.ratio_threshold * d2)
      matches.push_back({q, nb[0].second, d1});
  }

  // 3. Hough voting over (model view, orientation, log2 scale, x, y) of the
  // model's reference point.
  const double ori_w = options.orientation_bin_deg;
  const int ori_bins =
      std::max(1, static_cast<int>(std::lround(360.0 / ori_w)));
  const double log_scale_w = std::log2(options.scale_bin_factor);
  const double log_max_scale = std::log2(options.max_scale_change);
  using Key = std::tuple<int64_t, int, int, int, int, int>;
  std::map<Key, std::vector<int>> bins;
  for (int mi = 0; mi < static_cast<int>(matches.size()); ++mi) {
    const Match& m = matches[mi];
    const ModelEntry& entry = state->models.at(m.ref.model_id);
    const TrainingView& view = entry.model->views[m.ref.view];
    const ViewGeometry& g = entry.geometry[m.ref.view];
    const cv::KeyPoint& km = view.keypoints[m.ref.keypoint];
    const cv::KeyPoint& ks = scene.keypoints[m.query];
    const double log_scale = std::log2(static_cast<double>(ks.size) / km.size);
    if (std::abs(log_scale) > log_max_scale) continue;
    const double scale = std::exp2(log_scale);
    double dtheta =
        std::fmod(static_cast<double>(ks.angle) - km.angle + 720.0, 360.0);
    const double rad = dtheta * CV_PI / 180.0;
    const double c = std::cos(rad), s = std::sin(rad);
    const double dx = g.center.x - km.pt.x, dy = g.center.y - km.pt.y;
    const double px = ks.pt.x + scale * (c * dx - s * dy);
    const double py = ks.pt.y + scale * (s * dx + c * dy);
    const double vo = dtheta / ori_w, vs = log_scale / log_scale_w;
    const int o0 = static_cast<int>(std::floor(vo - 0.5)),
              s0 = static_cast<int>(std::floor(vs - 0.5));
    for (int so = 0; so < 2; ++so) {
      const int sb = s0 + so;
      const double pos_w = options.position_bin_fraction * g.size_px *
                           std::exp2((sb + 0.5) * log_scale_w);
      const double vx = px / pos_w, vy = py / pos_w;
      const int x0 = static_cast<int>(std::floor(vx - 0.5)),
                y0 = static_cast<int>(std::floor(vy - 0.5));
      for (int oo = 0; oo < 2; ++oo) {
        const int ob = ((o0 + oo) % ori_bins + ori_bins) % ori_bins;
        for (int xo = 0; xo < 2; ++xo) {
          for (int yo = 0; yo < 2; ++yo) {
            bins[Key{m.ref.model_id, m.ref.view, ob, sb, x0 + xo, y0 + yo}]
                .push_back(mi);
          }
        }
      }
    }
  }
  std::vector<const std::pair<const Key, std::vector<int>>*> clusters;
  for (const auto& b : bins) {
    if (static_cast<int>(b.second.size()) >= options.min_cluster_votes)
      clusters.push_back(&b);
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const auto* a, const auto* b) {
                     return a->second.size() > b->second.size();
                   });

  // Matches per model view, for the top-down collection of inliers.
  std::map<std::pair<int64_t, int>, std::vector<int>> by_view;
  for (int mi = 0; mi < static_cast<int>(matches.size()); ++mi) {
    by_view[{matches[mi].ref.model_id, matches[mi].ref.view}].push_back(mi);
  }

  // 4. Verification, greedily from the largest cluster; a found instance's
  // scene keypoints are consumed.
  std::vector<bool> consumed(n_query, false);
  std::map<int64_t, int> instances;
  std::vector<std::vector<cv::Point2f>> accepted_quads;
  std::vector<InlierPairs> accepted_inliers;
  std::vector<int> accepted_views;
  const double thr = options.ransac_reprojection_px;
  for (const auto* cluster : clusters) {
    DISCERN_RETURN_IF_ERROR(CheckCancel("recognition"));
    if (static_cast<int>(detections.size()) >= options.max_detections) break;
    const int64_t model_id = std::get<0>(cluster->first);
    const int view_index = std::get<1>(cluster->first);
    if (instances[model_id] >= options.max_instances_per_model) continue;
    const ModelEntry& entry = state->models.at(model_id);
    const TrainingView& view = entry.model->views[view_index];
    const ViewGeometry& g = entry.geometry[view_index];
    std::vector<cv::Point2f> src, dst;
    for (int mi : cluster->second) {
      if (consumed[matches[mi].query]) continue;
      src.push_back(view.keypoints[matches[mi].ref.keypoint].pt);
      dst.push_back(scene.keypoints[matches[mi].query].pt);
    }
    if (static_cast<int>(src.size()) < options.min_cluster_votes) continue;
    cv::Matx33d h;
    bool have = false;
    try {
      if (src.size() >= 4) {
        cv::Mat hm =
            cv::findHomography(src, dst, cv::RANSAC, thr, cv::noArray(),
                               options.ransac_iterations, 0.995);
        if (!hm.empty()) {
          h = cv::Matx33d(hm);
          have = PlausibleHomography(h, g, options.max_scale_change);
        }
      }
      if (!have) {
        cv::Mat am = cv::estimateAffine2D(
            src, dst, cv::noArray(), cv::RANSAC, thr,
            static_cast<size_t>(options.ransac_iterations), 0.995);
        if (!am.empty()) {
          h = cv::Matx33d(am.at<double>(0, 0), am.at<double>(0, 1),
                          am.at<double>(0, 2), am.at<double>(1, 0),
                          am.at<double>(1, 1), am.at<double>(1, 2), 0, 0, 1);
          have = PlausibleHomography(h, g, options.max_scale_change);
        }
      }
      if (!have) continue;
      // Top-down: every unconsumed match of this view that agrees with h, then
      // least-squares refits.
      std::vector<int> inliers;
      for (int round = 0; round < 3; ++round) {
        inliers.clear();
        std::vector<cv::Point2f> in_src, in_dst;
        for (int mi : by_view[{model_id, view_index}]) {
          if (consumed[matches[mi].query]) continue;
          const cv::Point2f& pm = view.keypoints[matches[mi].ref.keypoint].pt;
          const cv::Point2f& ps = scene.keypoints[matches[mi].query].pt;
          const cv::Point2f pred = Apply(h, pm);
          if (cv::norm(pred - ps) <= thr) {
            inliers.push_back(mi);
            in_src.push_back(pm);
            in_dst.push_back(ps);
          }
        }
        if (round == 2 || in_src.size() < 8) break;
        cv::Mat refit = cv::findHomography(in_src, in_dst, 0);
        if (refit.empty()) break;
        const cv::Matx33d hr(refit);
        if (!PlausibleHomography(hr, g, options.max_scale_change)) break;
        h = hr;
      }
      // Count distinct model keypoints: SIFT's duplicate keypoints (one per
      // orientation peak) count once.
      std::vector<int> distinct;
      for (int mi : inliers) distinct.push_back(matches[mi].ref.keypoint);
      std::sort(distinct.begin(), distinct.end());
      const int n_inliers = static_cast<int>(
          std::unique(distinct.begin(), distinct.end()) - distinct.begin());
      if (n_inliers < options.min_inliers) continue;
      for (int mi : inliers) consumed[matches[mi].query] = true;

      Detection d;
      d.label = entry.label;
      d.model_id = model_id;
      d.inlier_count = n_inliers;
      d.confidence = n_inliers / (n_inliers + options.confidence_half_inliers);
      std::vector<cv::Point2f> quad;
      for (const Eigen::Vector2f& p : view.outline)
        quad.push_back(Apply(h, {p.x(), p.y()}));
      // The same instance found again through another view or a second cluster:
      // keep the first.
      bool duplicate = false;
      float qx0 = std::numeric_limits<float>::max(), qy0 = qx0, qx1 = -qx0,
            qy1 = -qx0;
      for (const cv::Point2f& p : quad) {
        qx0 = std::min(qx0, p.x);
        qy0 = std::min(qy0, p.y);
        qx1 = std::max(qx1, p.x);
        qy1 = std::max(qy1, p.y);
      }
      d.box = {std::clamp(static_cast<int>(std::floor(qx0)), 0, width - 1),
               std::clamp(static_cast<int>(std::floor(qy0)), 0, height - 1),
               std::clamp(static_cast<int>(std::ceil(qx1)), 0, width - 1),
               std::clamp(static_cast<int>(std::ceil(qy1)), 0, height - 1)};
      for (size_t j = 0; j < detections.size(); ++j) {
        if (detections[j].model_id == model_id &&
            BoxIoU(detections[j].box, d.box) > 0.5)
          duplicate = true;
      }
      if (duplicate) continue;
      for (const cv::Point2f& p : quad) d.quad.emplace_back(p.x, p.y);
      ++instances[model_id];
      detections.push_back(std::move(d));
      accepted_quads.push_back(std::move(quad));
      InlierPairs pairs;
      for (int mi : inliers) {
        pairs.model_keypoint.push_back(matches[mi].ref.keypoint);
        pairs.frame_px.push_back(scene.keypoints[matches[mi].query].pt);
      }
      accepted_inliers.push_back(std::move(pairs));
      accepted_views.push_back(view_index);
    } catch (const cv::Exception& e) {
      return absl::InternalError(
          absl::StrCat("pose verification failed: ", e.what()));
    }
  }

  // 5. Structures and 3D extent.
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector2f> pixels;
  if (frame.range_kind != RangeKind::kNone && !detections.empty()) {
    DISCERN_ASSIGN_OR_RETURN(PointCloud cloud,
                             geometry::RangeInColorFrame(frame));
    pixels = geometry::ProjectPoints(cloud, frame.color_intrinsics);
    points = std::move(cloud.points);
  }
  const cv::Rect image_rect(0, 0, width, height);
  for (size_t j = 0; j < detections.size(); ++j) {
    Detection& d = detections[j];
    if (d.box.empty()) continue;
    const cv::Rect roi(d.box.x_min, d.box.y_min, d.box.width(), d.box.height());
    const cv::Mat qmask = QuadMask(accepted_quads[j], roi);
    if (candidate_regions != nullptr) {
      int best = 0;
      for (size_t r = 0; r < candidate_regions->size(); ++r) {
        const Structure& s = (*candidate_regions)[r];
        const cv::Rect sr(s.box.x_min, s.box.y_min, s.box.width(),
                          s.box.height());
        const cv::Rect inter = sr & roi;
        if (inter.area() == 0) continue;
        cv::Mat q = qmask(inter - roi.tl());
        int overlap = 0;
        if (s.mask.empty()) {
          overlap = cv::countNonZero(q);
        } else {
          cv::Mat both;
          cv::bitwise_and(q, s.mask(inter - sr.tl()), both);
          overlap = cv::countNonZero(both);
        }
        if (overlap > best) {
          best = overlap;
          d.structure = static_cast<int>(r);
        }
      }
    }
    if (points.empty()) continue;
    std::vector<float> xs, ys, zs;
    for (size_t i = 0; i < points.size(); ++i) {
      if (!std::isfinite(pixels[i].x())) continue;
      const int u = static_cast<int>(std::lround(pixels[i].x())),
                v = static_cast<int>(std::lround(pixels[i].y()));
      if (!roi.contains(cv::Point(u, v)) ||
          !image_rect.contains(cv::Point(u, v)))
        continue;
      if (qmask.at<uint8_t>(v - roi.y, u - roi.x) == 0) continue;
      xs.push_back(points[i].x());
      ys.push_back(points[i].y());
      zs.push_back(points[i].z());
    }
    if (static_cast<int>(xs.size()) < options.min_depth_points) continue;
    d.has_3d = true;
    d.centroid = {Percentile(xs, 0.5), Percentile(ys, 0.5),
                  Percentile(zs, 0.5)};
    d.extent = {Percentile(xs, 0.95) - Percentile(xs, 0.05),
                Percentile(ys, 0.95) - Percentile(ys, 0.05),
                Percentile(zs, 0.95) - Percentile(zs, 0.05)};
  }

  // 6. Poses.
  if (options.estimate_pose) {
    cv::Mat depth;
    bool depth_made = false;
    const std::function<const cv::Mat&()> frame_depth =
        [&]() -> const cv::Mat& {
      if (!depth_made && !points.empty()) {
        // Only where inliers can be: the detections' boxes, widened by the
        // RANSAC distance (an inlier may lie that far off its model point's
        // image), the outline's simplification and the search radius.
        cv::Rect roi;
        for (const Detection& d : detections) {
          roi |=
              cv::Rect(d.box.x_min, d.box.y_min, d.box.width(), d.box.height());
        }
        const int r =
            options.pose.depth_search_px +
            static_cast<int>(std::ceil(options.ransac_reprojection_px)) + 4;
        roi = cv::Rect(roi.x - r, roi.y - r, roi.width + 2 * r,
                       roi.height + 2 * r) &
              cv::Rect(0, 0, width, height);
        depth = DepthOnColorGrid(points, pixels, width, height, roi);
      }
      depth_made = true;
      return depth;
    };
    for (size_t j = 0; j < detections.size(); ++j) {
      DISCERN_RETURN_IF_ERROR(CheckCancel("recognition"));
      Detection& d = detections[j];
      const ModelEntry& entry = state->models.at(d.model_id);
      DISCERN_ASSIGN_OR_RETURN(
          d.pose,
          DetectionPose(entry.model->views[accepted_views[j]],
                        entry.geometry[accepted_views[j]], accepted_inliers[j],
                        frame_depth, frame.color_intrinsics, options.pose));
    }
  }

  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) {
                     return a.confidence > b.confidence;
                   });
  detections.erase(std::remove_if(detections.begin(), detections.end(),
                                  [&](const Detection& d) {
                                    return d.confidence <
                                           options.min_confidence;
                                  }),
                   detections.end());
  return detections;
}

}  // namespace discern::recognition
