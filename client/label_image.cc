#include "client/label_image.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace discern::client {

absl::StatusOr<cv::Mat> PaintLabelImage(
    const std::vector<Structure>& structures, int width, int height) {
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("image size: must be positive, got ", width, "x", height));
  }
  std::vector<const Structure*> order;
  for (size_t i = 0; i < structures.size(); ++i) {
    const Structure& s = structures[i];
    if (s.rank < 0 || s.rank > 65534) {
      return absl::InvalidArgumentError(absl::StrCat(
          "structures[", i, "].rank: ", s.rank, " outside [0, 65534]"));
    }
    if (!s.box.empty() &&
        (s.mask.type() != CV_8UC1 || s.mask.cols != s.box.width() ||
         s.mask.rows != s.box.height())) {
      return absl::InvalidArgumentError(absl::StrCat(
          "structures[", i, "].mask: must be CV_8UC1 of its box's size"));
    }
    order.push_back(&s);
  }
  std::stable_sort(
      order.begin(), order.end(),
      [](const Structure* a, const Structure* b) { return a->rank > b->rank; });
  cv::Mat labels(height, width, CV_16UC1, cv::Scalar(0));
  for (const Structure* s : order) {
    if (s->box.empty()) continue;
    const uint16_t value = static_cast<uint16_t>(s->rank + 1);
    const int y0 = std::max(0, s->box.y_min),
              y1 = std::min(height - 1, s->box.y_max);
    const int x0 = std::max(0, s->box.x_min),
              x1 = std::min(width - 1, s->box.x_max);
    for (int y = y0; y <= y1; ++y) {
      const uint8_t* m = s->mask.ptr<uint8_t>(y - s->box.y_min);
      uint16_t* out = labels.ptr<uint16_t>(y);
      for (int x = x0; x <= x1; ++x) {
        if (m[x - s->box.x_min] != 0) out[x] = value;
      }
    }
  }
  return labels;
}

absl::StatusOr<cv::Mat> SceneLabels(const FrameResult& result) {
  if (!result.label_image.empty()) {
    if (result.label_image.type() != CV_16UC1 ||
        result.label_image.cols != result.image_width ||
        result.label_image.rows != result.image_height) {
      return absl::InvalidArgumentError(absl::StrCat(
          "label_image: must be CV_16UC1 of the colour image's size ",
          result.image_width, "x", result.image_height, ", got ",
          result.label_image.cols, "x", result.label_image.rows));
    }
    return result.label_image;
  }
  return PaintLabelImage(result.structures, result.image_width,
                         result.image_height);
}

}  // namespace discern::client
