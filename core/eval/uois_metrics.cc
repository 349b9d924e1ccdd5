// The UOIS metrics follow chrisdxie/uois src/evaluation.py
// (`multilabel_metrics`, `boundary_overlap`) and src/util/utilities.py
// (`seg2bmap`) step by step:
// - objects are the distinct ground-truth labels >= 2 (rows, ascending) and
//   the distinct predicted labels > 0 (columns, ascending);
// - the F-measure of a pair is 2 p r / (p + r) with p = tp / |pred|,
//   r = tp / |gt| (0 when they do not overlap), computed in that order so that
//   ties in the assignment break as in the reference;
// - the assignment minimises max(F) - F with the reference's Munkres variant
//   (internal/munkres.h), one pair per object of the smaller side;
// - a boundary map is the external contours of a mask drawn one pixel wide
//   (cv::findContours RETR_EXTERNAL, CHAIN_APPROX_NONE; cv::drawContours), on
//   the mask itself; a predicted boundary pixel is matched when it lies in the
//   ground-truth boundary dilated by a disk of the tolerance radius
//   (skimage.morphology.disk: x^2 + y^2 <= r^2) and vice versa, for the
//   assigned pairs only; the denominators are the boundary pixels of all
//   predicted (precision) and all ground-truth (recall) objects.
// The reference evaluates every mask on the whole image; here each label's
// masks are cropped to its box grown by the tolerance, which gives the same
// contours and dilations (the crop holds all of the label's pixels and every
// pixel within the tolerance of them, clipped where the image ends, as in the
// reference).

#include "core/eval/uois_metrics.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/eval/internal/munkres.h"
#include "core/eval/metrics.h"
#include "opencv2/imgproc.hpp"

namespace discern::eval {
namespace {

// Pixel count and tight box of one label.
struct LabelExtent {
  int64_t pixels = 0;
  int x_min = INT_MAX;
  int y_min = INT_MAX;
  int x_max = -1;
  int y_max = -1;

  void AddRun(int y, int x_first, int x_last) {
    pixels += x_last - x_first + 1;
    x_min = std::min(x_min, x_first);
    x_max = std::max(x_max, x_last);
    y_min = std::min(y_min, y);
    y_max = std::max(y_max, y);
  }
  cv::Rect rect() const {
    return {x_min, y_min, x_max - x_min + 1, y_max - y_min + 1};
  }
};

struct Tally {
  std::map<int, LabelExtent> gt;                         // labels >= 2
  std::map<int, LabelExtent> pred;                       // labels > 0
  std::map<std::pair<int, int>, int64_t> intersections;  // (gt, pred) -> px
};

// One pass over both images, by runs of a constant (gt object, predicted
// object) pair; 0 stands for "no object" on either side.
template <typename PredT>
Tally TallyLabels(const cv::Mat& gt, const cv::Mat& pred) {
  Tally t;
  auto flush = [&t](int y, int x_first, int x_last, int g, int p) {
    if (g != 0) t.gt[g].AddRun(y, x_first, x_last);
    if (p != 0) t.pred[p].AddRun(y, x_first, x_last);
    if (g != 0 && p != 0) t.intersections[{g, p}] += x_last - x_first + 1;
  };
  for (int y = 0; y < gt.rows; ++y) {
    const int* g_row = gt.ptr<int>(y);
    const PredT* p_row = pred.ptr<PredT>(y);
    int run_start = 0;
    int run_g = 0;
    int run_p = 0;
    for (int x = 0; x < gt.cols; ++x) {
      const int g = g_row[x] >= kFirstObjectLabel ? g_row[x] : 0;
      const int p = p_row[x] > 0 ? static_cast<int>(p_row[x]) : 0;
      if (x > 0 && (g != run_g || p != run_p)) {
        flush(y, run_start, x - 1, run_g, run_p);
        run_start = x;
      }
      run_g = g;
      run_p = p;
    }
    flush(y, run_start, gt.cols - 1, run_g, run_p);
  }
  return t;
}

// A label's one-pixel boundary map and its dilation by the tolerance disk,
// each stored on a crop of the image.
struct Boundary {
  cv::Rect map_rect;  // image coordinates of `map`
  cv::Mat map;        // CV_8UC1, 1 on the boundary
  cv::Rect dilated_rect;
  cv::Mat dilated;  // CV_8UC1, non-zero within the tolerance of the boundary
  int64_t pixels = 0;
};

cv::Rect Grow(const cv::Rect& r, int by, const cv::Rect& image) {
  return cv::Rect(r.x - by, r.y - by, r.width + 2 * by, r.height + 2 * by) &
         image;
}

// skimage.morphology.disk(radius): the (2r+1)^2 square's points with
// x^2 + y^2 <= r^2.
cv::Mat Disk(int radius) {
  cv::Mat disk(2 * radius + 1, 2 * radius + 1, CV_8UC1, cv::Scalar(0));
  for (int y = -radius; y <= radius; ++y) {
    for (int x = -radius; x <= radius; ++x) {
      if (x * x + y * y <= radius * radius)
        disk.at<uint8_t>(y + radius, x + radius) = 1;
    }
  }
  return disk;
}

Boundary LabelBoundary(const cv::Mat& labels, int label,
                       const LabelExtent& extent, const cv::Mat& disk,
                       int tolerance_px) {
  const cv::Rect image(0, 0, labels.cols, labels.rows);
  const cv::Rect box = extent.rect();
  // One pixel of margin keeps every contour of the mask inside the crop.
  const cv::Rect crop = Grow(box, 1, image);
  cv::Mat mask;
  cv::compare(labels(crop), cv::Scalar(label), mask, cv::CMP_EQ);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::Mat drawn(crop.size(), CV_8UC1, cv::Scalar(0));
  cv::drawContours(drawn, contours, -1, cv::Scalar(1), 1);

  Boundary b;
  b.map_rect = box;  // the boundary lies on the mask, hence inside its box
  b.map = drawn(box - crop.tl()).clone();
  b.pixels = cv::countNonZero(b.map);
  b.dilated_rect = Grow(box, tolerance_px, image);
  cv::Mat placed(b.dilated_rect.size(), CV_8UC1, cv::Scalar(0));
  b.map.copyTo(placed(box - b.dilated_rect.tl()));
  cv::dilate(placed, b.dilated, disk);
  return b;
}

// Pixels set in both crops (each given with its rectangle in the image).
int64_t CountBoth(const cv::Rect& ra, const cv::Mat& a, const cv::Rect& rb,
                  const cv::Mat& b) {
  const cv::Rect r = ra & rb;
  if (r.empty()) return 0;
  cv::Mat both;
  cv::bitwise_and(a(r - ra.tl()), b(r - rb.tl()), both);
  return cv::countNonZero(both);
}

// The reference's 2 P R / (P + R), 0 when P + R = 0.
double FMeasure(double precision, double recall) {
  return precision + recall > 0
             ? (2 * precision * recall) / (precision + recall)
             : 0.0;
}

UoisMetrics Degenerate(int gt_objects, int predicted_objects) {
  UoisMetrics m;
  m.gt_objects = gt_objects;
  m.predicted_objects = predicted_objects;
  if (gt_objects > 0) {  // all false negatives
    m.overlap_precision = m.boundary_precision = 1.0;
  } else if (predicted_objects > 0) {  // all false positives
    m.overlap_recall = m.boundary_recall = 1.0;
  } else {  // correctly predicted nothing
    m.overlap_precision = m.overlap_recall = m.overlap_f = 1.0;
    m.boundary_precision = m.boundary_recall = m.boundary_f = 1.0;
    m.objects_detected_075 = 1.0;
  }
  return m;
}

template <typename PredT>
absl::StatusOr<UoisMetrics> Evaluate(const cv::Mat& gt, const cv::Mat& pred,
                                     const UoisOptions& options) {
  const Tally t = TallyLabels<PredT>(gt, pred);
  const int n_gt = static_cast<int>(t.gt.size());
  const int n_pred = static_cast<int>(t.pred.size());
  if (n_gt > options.max_objects || n_pred > options.max_objects) {
    return absl::InvalidArgumentError(absl::StrCat(
        n_gt > options.max_objects ? "gt_labels" : "predicted_objects", ": ",
        std::max(n_gt, n_pred), " objects, more than max_objects (",
        options.max_objects, ")"));
  }
  if (n_gt == 0 || n_pred == 0) return Degenerate(n_gt, n_pred);

  std::vector<int> gt_labels;
  std::vector<const LabelExtent*> gt_extents;
  int64_t gt_pixels = 0;
  for (const auto& [label, extent] : t.gt) {
    gt_labels.push_back(label);
    gt_extents.push_back(&extent);
    gt_pixels += extent.pixels;
  }
  std::vector<int> pred_labels;
  std::vector<const LabelExtent*> pred_extents;
  int64_t pred_pixels = 0;
  for (const auto& [label, extent] : t.pred) {
    pred_labels.push_back(label);
    pred_extents.push_back(&extent);
    pred_pixels += extent.pixels;
  }

  // Intersections and F-measures of every pair.
  std::vector<std::vector<int64_t>> tp(n_gt, std::vector<int64_t>(n_pred, 0));
  std::vector<std::vector<double>> f(n_gt, std::vector<double>(n_pred, 0.0));
  double f_max = 0.0;
  for (int i = 0; i < n_gt; ++i) {
    for (int j = 0; j < n_pred; ++j) {
      const auto it = t.intersections.find({gt_labels[i], pred_labels[j]});
      if (it == t.intersections.end()) continue;
      tp[i][j] = it->second;
      const double precision = static_cast<double>(tp[i][j]) /
                               static_cast<double>(pred_extents[j]->pixels);
      const double recall = static_cast<double>(tp[i][j]) /
                            static_cast<double>(gt_extents[i]->pixels);
      f[i][j] = FMeasure(precision, recall);
      f_max = std::max(f_max, f[i][j]);
    }
  }
  std::vector<std::vector<double>> cost = f;
  for (std::vector<double>& row : cost) {
    for (double& v : row) v = f_max - v;
  }
  const std::vector<std::pair<int, int>> assignment =
      eval_internal::MinCostAssignment(cost);

  // Boundaries of every object (the denominators need all of them).
  const int tolerance = UoisBoundaryTolerancePx(gt.size(), options);
  const cv::Mat disk = Disk(tolerance);
  std::vector<Boundary> gt_b;
  int64_t gt_boundary_pixels = 0;
  for (int i = 0; i < n_gt; ++i) {
    gt_b.push_back(
        LabelBoundary(gt, gt_labels[i], *gt_extents[i], disk, tolerance));
    gt_boundary_pixels += gt_b.back().pixels;
  }
  std::vector<Boundary> pred_b;
  int64_t pred_boundary_pixels = 0;
  for (int j = 0; j < n_pred; ++j) {
    pred_b.push_back(
        LabelBoundary(pred, pred_labels[j], *pred_extents[j], disk, tolerance));
    pred_boundary_pixels += pred_b.back().pixels;
  }

  UoisMetrics m;
  m.gt_objects = n_gt;
  m.predicted_objects = n_pred;
  int64_t matched = 0;
  int64_t boundary_precision_tp = 0;
  int64_t boundary_recall_tp = 0;
  for (const auto& [i, j] : assignment) {
    if (f[i][j] > options.detected_f_threshold) ++m.objects_detected_075_count;
    matched += tp[i][j];
    boundary_precision_tp += CountBoth(pred_b[j].map_rect, pred_b[j].map,
                                       gt_b[i].dilated_rect, gt_b[i].dilated);
    boundary_recall_tp += CountBoth(gt_b[i].map_rect, gt_b[i].map,
                                    pred_b[j].dilated_rect, pred_b[j].dilated);
  }
  m.overlap_precision =
      static_cast<double>(matched) / static_cast<double>(pred_pixels);
  m.overlap_recall =
      static_cast<double>(matched) / static_cast<double>(gt_pixels);
  m.overlap_f = FMeasure(m.overlap_precision, m.overlap_recall);
  m.boundary_precision = static_cast<double>(boundary_precision_tp) /
                         static_cast<double>(pred_boundary_pixels);
  m.boundary_recall = static_cast<double>(boundary_recall_tp) /
                      static_cast<double>(gt_boundary_pixels);
  m.boundary_f = FMeasure(m.boundary_precision, m.boundary_recall);
  m.objects_detected_075 =
      static_cast<double>(m.objects_detected_075_count) / n_gt;
  return m;
}

}  // namespace

absl::Status Validate(const UoisOptions& o) {
  if (!(o.detected_f_threshold >= 0.0 && o.detected_f_threshold <= 1.0))
    return absl::InvalidArgumentError(
        "UoisOptions.detected_f_threshold: must be in [0, 1]");
  if (!(o.boundary_tolerance_fraction > 0.0 &&
        o.boundary_tolerance_fraction < 1.0))
    return absl::InvalidArgumentError(
        "UoisOptions.boundary_tolerance_fraction: must be in (0, 1)");
  if (o.boundary_tolerance_px < 0)
    return absl::InvalidArgumentError(
        "UoisOptions.boundary_tolerance_px: must be >= 0");
  if (o.max_objects < 1 || o.max_objects > 65536)
    return absl::InvalidArgumentError(
        "UoisOptions.max_objects: must be in [1, 65536]");
  return absl::OkStatus();
}

int UoisBoundaryTolerancePx(cv::Size size, const UoisOptions& options) {
  if (options.boundary_tolerance_px > 0) return options.boundary_tolerance_px;
  // np.ceil(bound_th * np.linalg.norm(shape)).
  const double h = size.height;
  const double w = size.width;
  return static_cast<int>(std::ceil(options.boundary_tolerance_fraction *
                                    std::sqrt(h * h + w * w)));
}

absl::StatusOr<UoisMetrics> EvaluateUois(const cv::Mat& gt_labels,
                                         const cv::Mat& predicted_objects,
                                         const UoisOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (gt_labels.empty()) return absl::InvalidArgumentError("gt_labels: empty");
  if (gt_labels.type() != CV_32SC1)
    return absl::InvalidArgumentError("gt_labels: must be CV_32SC1");
  if (predicted_objects.empty())
    return absl::InvalidArgumentError("predicted_objects: empty");
  if (predicted_objects.type() != CV_32SC1 &&
      predicted_objects.type() != CV_16UC1)
    return absl::InvalidArgumentError(
        "predicted_objects: must be CV_32SC1 or CV_16UC1");
  if (predicted_objects.size() != gt_labels.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("predicted_objects: ", predicted_objects.cols, "x",
                     predicted_objects.rows, " differs from gt_labels' ",
                     gt_labels.cols, "x", gt_labels.rows));
  }
  try {
    return predicted_objects.type() == CV_16UC1
               ? Evaluate<uint16_t>(gt_labels, predicted_objects, options)
               : Evaluate<int>(gt_labels, predicted_objects, options);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("EvaluateUois: ", e.what()));
  }
}

}  // namespace discern::eval
