#include "core/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "absl/strings/str_cat.h"

namespace discern::eval {
namespace {

// Per-label tables are dense; instance ids stay far below this.
constexpr int kMaxLabel = 1 << 20;

// Grows a box to hold the pixels added.
struct BoxAccumulator {
  int x_min = std::numeric_limits<int>::max();
  int y_min = std::numeric_limits<int>::max();
  int x_max = -1;
  int y_max = -1;
  void Add(int x, int y) {
    x_min = std::min(x_min, x);
    y_min = std::min(y_min, y);
    x_max = std::max(x_max, x);
    y_max = std::max(y_max, y);
  }
  PixelBox Box() const {
    return x_max < 0 ? PixelBox{} : PixelBox{x_min, y_min, x_max, y_max};
  }
};

double Iou(long intersection, long a, long b) {
  const long uni = a + b - intersection;
  return uni > 0 ? static_cast<double>(intersection) / uni : 0.0;
}

absl::Status ValidateStructure(const Structure& s, int index, cv::Size size) {
  const std::string name = absl::StrCat("ranked_structures[", index, "]");
  if (s.box.empty()) {
    if (!s.mask.empty())
      return absl::InvalidArgumentError(
          absl::StrCat(name, ".mask: non-empty with an empty box"));
    return absl::OkStatus();
  }
  if (s.box.x_min < 0 || s.box.y_min < 0 || s.box.x_max >= size.width ||
      s.box.y_max >= size.height) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ".box: (", s.box.x_min, ",", s.box.y_min, ")-(", s.box.x_max, ",",
        s.box.y_max, ") leaves the ", size.width, "x", size.height, " image"));
  }
  if (s.mask.type() != CV_8UC1 || s.mask.cols != s.box.width() ||
      s.mask.rows != s.box.height()) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, ".mask: must be CV_8UC1 of the box's size ",
                     s.box.width(), "x", s.box.height(), ", is ", s.mask.cols,
                     "x", s.mask.rows, " of type ", s.mask.type()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Validate(const EvalOptions& o) {
  if (!(o.iou_threshold > 0.0 && o.iou_threshold <= 1.0)) {
    return absl::InvalidArgumentError(
        "EvalOptions.iou_threshold: must be in (0, 1]");
  }
  for (int k : o.recall_at_k) {
    if (k < 1)
      return absl::InvalidArgumentError(
          absl::StrCat("EvalOptions.recall_at_k: K=", k, " must be >= 1"));
  }
  if (o.precision_at_k < 1)
    return absl::InvalidArgumentError(
        "EvalOptions.precision_at_k: must be >= 1");
  if (o.min_object_pixels < 1)
    return absl::InvalidArgumentError(
        "EvalOptions.min_object_pixels: must be >= 1");
  if (o.min_segment_pixels < 1)
    return absl::InvalidArgumentError(
        "EvalOptions.min_segment_pixels: must be >= 1");
  if (!(o.over_coverage > 0.0 && o.over_coverage <= 1.0)) {
    return absl::InvalidArgumentError(
        "EvalOptions.over_coverage: must be in (0, 1]");
  }
  if (!(o.over_min_share > 0.0 && o.over_min_share <= 1.0)) {
    return absl::InvalidArgumentError(
        "EvalOptions.over_min_share: must be in (0, 1]");
  }
  if (!(o.under_min_share > 0.0 && o.under_min_share <= 1.0)) {
    return absl::InvalidArgumentError(
        "EvalOptions.under_min_share: must be in (0, 1]");
  }
  return absl::OkStatus();
}

PixelBox NonZeroBox(const cv::Mat& mask) {
  BoxAccumulator acc;
  if (mask.type() == CV_8UC1) {
    for (int y = 0; y < mask.rows; ++y) {
      const uint8_t* row = mask.ptr<uint8_t>(y);
      for (int x = 0; x < mask.cols; ++x) {
        if (row[x] != 0) acc.Add(x, y);
      }
    }
  } else if (mask.type() == CV_32SC1) {
    for (int y = 0; y < mask.rows; ++y) {
      const int* row = mask.ptr<int>(y);
      for (int x = 0; x < mask.cols; ++x) {
        if (row[x] != 0) acc.Add(x, y);
      }
    }
  }
  return acc.Box();
}

cv::Mat StructureMaskFull(const Structure& structure, cv::Size size) {
  cv::Mat full(size, CV_8UC1, cv::Scalar(0));
  const PixelBox& b = structure.box;
  if (b.empty() || structure.mask.type() != CV_8UC1 ||
      structure.mask.cols != b.width() || structure.mask.rows != b.height()) {
    return full;
  }
  const cv::Rect box_rect(b.x_min, b.y_min, b.width(), b.height());
  const cv::Rect clipped = box_rect & cv::Rect(0, 0, size.width, size.height);
  if (clipped.area() == 0) return full;
  const cv::Mat src = structure.mask(clipped - box_rect.tl());
  cv::Mat dst = full(clipped);
  for (int y = 0; y < src.rows; ++y) {
    const uint8_t* s = src.ptr<uint8_t>(y);
    uint8_t* d = dst.ptr<uint8_t>(y);
    for (int x = 0; x < src.cols; ++x) d[x] = s[x] != 0 ? 255 : 0;
  }
  return full;
}

double MaskIoU(const Structure& a, const Structure& b) {
  auto valid = [](const Structure& s) {
    return !s.box.empty() && s.mask.type() == CV_8UC1 &&
           s.mask.cols == s.box.width() && s.mask.rows == s.box.height();
  };
  const long na = valid(a) ? cv::countNonZero(a.mask) : 0;
  const long nb = valid(b) ? cv::countNonZero(b.mask) : 0;
  if (na == 0 && nb == 0) return 0.0;
  long inter = 0;
  if (na > 0 && nb > 0) {
    const int x0 = std::max(a.box.x_min, b.box.x_min),
              x1 = std::min(a.box.x_max, b.box.x_max);
    const int y0 = std::max(a.box.y_min, b.box.y_min),
              y1 = std::min(a.box.y_max, b.box.y_max);
    for (int y = y0; y <= y1; ++y) {
      const uint8_t* ra = a.mask.ptr<uint8_t>(y - a.box.y_min) - a.box.x_min;
      const uint8_t* rb = b.mask.ptr<uint8_t>(y - b.box.y_min) - b.box.x_min;
      for (int x = x0; x <= x1; ++x) inter += (ra[x] != 0) & (rb[x] != 0);
    }
  }
  return Iou(inter, na, nb);
}

absl::StatusOr<FrameEvaluation> EvaluateFrame(
    const GroundTruth& gt, const std::vector<Structure>& structures,
    const cv::Mat& segmentation, const EvalOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  const cv::Mat& labels = gt.object_labels;
  if (labels.empty() || labels.type() != CV_32SC1) {
    return absl::InvalidArgumentError(
        "ground_truth.object_labels: must be a non-empty CV_32SC1 image");
  }
  for (int id : gt.object_ids) {
    if (id < kFirstObjectLabel) {
      return absl::InvalidArgumentError(absl::StrCat(
          "ground_truth.object_ids: id ", id, " is not an object (>= 2)"));
    }
  }
  const cv::Size size = labels.size();
  const bool has_segmentation = !segmentation.empty();
  if (has_segmentation &&
      (segmentation.type() != CV_32SC1 || segmentation.size() != size)) {
    return absl::InvalidArgumentError(
        absl::StrCat("scene_segmentation: must be CV_32SC1 of ", size.width,
                     "x", size.height, " (or empty), is ", segmentation.cols,
                     "x", segmentation.rows, " of type ", segmentation.type()));
  }
  for (size_t i = 0; i < structures.size(); ++i) {
    if (absl::Status s =
            ValidateStructure(structures[i], static_cast<int>(i), size);
        !s.ok())
      return s;
  }

  // Ground-truth statistics per label.
  int max_label = 0;
  for (int y = 0; y < size.height; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < size.width; ++x)
      max_label = std::max(max_label, row[x]);
  }
  if (max_label > kMaxLabel) {
    return absl::InvalidArgumentError(
        absl::StrCat("ground_truth.object_labels: label ", max_label,
                     " is above the largest supported label ", kMaxLabel));
  }
  std::vector<long> label_pixels(max_label + 1, 0);
  std::vector<BoxAccumulator> label_boxes(max_label + 1);
  for (int y = 0; y < size.height; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < size.width; ++x) {
      if (row[x] <= 0) continue;
      ++label_pixels[row[x]];
      label_boxes[row[x]].Add(x, y);
    }
  }
  // Targets: index 0 is the table (for precision only), then the evaluated
  // objects.
  FrameEvaluation out;
  out.category = gt.category;
  out.recall_k = options.recall_at_k;
  std::vector<int> target_of_label(max_label + 1, -1);
  std::vector<int> target_label = {kTableLabel};
  if (max_label >= kTableLabel) target_of_label[kTableLabel] = 0;
  std::vector<char> listed(max_label + 1, gt.object_ids.empty() ? 1 : 0);
  for (int id : gt.object_ids) {
    if (id <= max_label) listed[id] = 1;
  }
  for (int l = kFirstObjectLabel; l <= max_label; ++l) {
    if (label_pixels[l] == 0) continue;
    if (!listed[l] || label_pixels[l] < options.min_object_pixels) {
      ++out.ignored_objects;
      continue;
    }
    target_of_label[l] = static_cast<int>(target_label.size());
    target_label.push_back(l);
  }
  const int n_targets = static_cast<int>(target_label.size());
  for (int t = 1; t < n_targets; ++t) {
    ObjectEvaluation o;
    o.id = target_label[t];
    o.pixel_count = static_cast<int>(label_pixels[o.id]);
    o.box = label_boxes[o.id].Box();
    out.objects.push_back(o);
  }
  auto target_pixels = [&](int t) {
    return target_label[t] <= max_label ? label_pixels[target_label[t]] : 0L;
  };

  // (a) Scene segmentation: one pass builds the segment x target contingency
  // table.
  if (has_segmentation) {
    std::unordered_map<int, int> segment_index;
    std::vector<int> segment_value;
    std::vector<long> segment_pixels;
    std::vector<BoxAccumulator> segment_boxes;
    std::vector<std::vector<long>> inter;  // [segment][target]
    for (int y = 0; y < size.height; ++y) {
      const int* srow = segmentation.ptr<int>(y);
      const int* lrow = labels.ptr<int>(y);
      int last_value = std::numeric_limits<int>::min(), last_index = -1;
      for (int x = 0; x < size.width; ++x) {
        const int v = srow[x];
        if (v < 0) continue;
        if (v != last_value) {
          auto [it, inserted] = segment_index.try_emplace(
              v, static_cast<int>(segment_value.size()));
          if (inserted) {
            segment_value.push_back(v);
            segment_pixels.push_back(0);
            segment_boxes.emplace_back();
            inter.emplace_back(n_targets, 0);
          }
          last_value = v;
          last_index = it->second;
        }
        ++segment_pixels[last_index];
        segment_boxes[last_index].Add(x, y);
        const int l = lrow[x];
        if (l > 0 && target_of_label[l] >= 0)
          ++inter[last_index][target_of_label[l]];
      }
    }
    const int n_segments = static_cast<int>(segment_value.size());
    out.segments = n_segments;
    std::vector<PixelBox> seg_box(n_segments);
    for (int s = 0; s < n_segments; ++s) seg_box[s] = segment_boxes[s].Box();
    for (int t = 1; t < n_targets; ++t) {
      ObjectEvaluation& o = out.objects[t - 1];
      double covered = 0.0;
      int pieces = 0;
      for (int s = 0; s < n_segments; ++s) {
        const double box_iou = BoxIoU(seg_box[s], o.box);
        o.segmentation_box_iou = std::max(o.segmentation_box_iou, box_iou);
        if (inter[s][t] == 0) continue;
        const double iou = Iou(inter[s][t], segment_pixels[s], o.pixel_count);
        if (iou > o.segmentation_mask_iou) {
          o.segmentation_mask_iou = iou;
          o.segmentation_best_segment = segment_value[s];
        }
        const double share = static_cast<double>(inter[s][t]) / o.pixel_count;
        if (share >= options.over_min_share) {
          covered += share;
          ++pieces;
        }
      }
      o.found_mask = o.segmentation_mask_iou >= options.iou_threshold;
      o.found_box = o.segmentation_box_iou >= options.iou_threshold;
      o.over_segmented =
          !o.found_mask && pieces >= 2 && covered >= options.over_coverage;
    }
    for (int s = 0; s < n_segments; ++s) {
      int held = 0;
      for (int t = 1; t < n_targets; ++t) {
        if (static_cast<double>(inter[s][t]) >=
            options.under_min_share * out.objects[t - 1].pixel_count)
          ++held;
      }
      if (held >= 2) {
        ++out.under_segmented_segments;
        for (int t = 1; t < n_targets; ++t) {
          ObjectEvaluation& o = out.objects[t - 1];
          if (!o.found_mask && static_cast<double>(inter[s][t]) >=
                                   options.under_min_share * o.pixel_count) {
            o.under_segmented = true;
          }
        }
      }
      if (segment_pixels[s] >= options.min_segment_pixels) {
        ++out.segments_considered;
        bool matched = false;
        for (int t = 0; t < n_targets && !matched; ++t) {
          matched = Iou(inter[s][t], segment_pixels[s], target_pixels(t)) >=
                    options.iou_threshold;
        }
        out.segments_matched += matched;
      }
    }
  }

  // (b) Ranked structures: intersections from each structure's box only.
  std::vector<long> inter(n_targets);
  for (size_t i = 0; i < structures.size(); ++i) {
    const Structure& s = structures[i];
    std::fill(inter.begin(), inter.end(), 0L);
    long pixels = 0;
    if (!s.box.empty()) {
      for (int y = s.box.y_min; y <= s.box.y_max; ++y) {
        const uint8_t* m = s.mask.ptr<uint8_t>(y - s.box.y_min);
        const int* l = labels.ptr<int>(y);
        for (int x = s.box.x_min; x <= s.box.x_max; ++x) {
          if (m[x - s.box.x_min] == 0) continue;
          ++pixels;
          if (l[x] > 0 && target_of_label[l[x]] >= 0)
            ++inter[target_of_label[l[x]]];
        }
      }
    }
    bool matched = false;
    for (int t = 0; t < n_targets; ++t) {
      const double mask_iou = Iou(inter[t], pixels, target_pixels(t));
      matched = matched || (pixels > 0 && mask_iou >= options.iou_threshold);
      if (t == 0) continue;
      ObjectEvaluation& o = out.objects[t - 1];
      const double box_iou = pixels > 0 ? BoxIoU(s.box, o.box) : 0.0;
      o.structures_mask_iou = std::max(o.structures_mask_iou, mask_iou);
      o.structures_box_iou = std::max(o.structures_box_iou, box_iou);
      if (o.first_mask_match < 0 && mask_iou >= options.iou_threshold)
        o.first_mask_match = static_cast<int>(i);
      if (o.first_box_match < 0 && box_iou >= options.iou_threshold)
        o.first_box_match = static_cast<int>(i);
    }
    if (static_cast<int>(i) < options.precision_at_k) {
      ++out.structures_considered;
      out.structures_matched += matched;
    }
  }

  // Counts.
  out.recall_hits_mask.assign(options.recall_at_k.size(), 0);
  out.recall_hits_box.assign(options.recall_at_k.size(), 0);
  for (const ObjectEvaluation& o : out.objects) {
    out.found_mask += o.found_mask;
    out.found_box += o.found_box;
    out.over_segmented_objects += o.over_segmented;
    out.under_segmented_objects += o.under_segmented;
    for (size_t k = 0; k < options.recall_at_k.size(); ++k) {
      const int kk = options.recall_at_k[k];
      out.recall_hits_mask[k] +=
          o.first_mask_match >= 0 && o.first_mask_match < kk;
      out.recall_hits_box[k] +=
          o.first_box_match >= 0 && o.first_box_match < kk;
    }
  }
  return out;
}

}  // namespace discern::eval
