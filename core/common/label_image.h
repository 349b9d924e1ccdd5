// File: core/common/label_image.h
//
// Conventions for per-pixel labels shared by segmentation, ground truth and metrics: a LabelImage is a
// CV_32SC1 cv::Mat of the colour image's size; -1 means unassigned, labels are 0-based. Ground-truth instance
// images use the same type with 0 = background / no object and 1..N = object instances.

#ifndef DISCERN_CORE_COMMON_LABEL_IMAGE_H_
#define DISCERN_CORE_COMMON_LABEL_IMAGE_H_

#include "opencv2/core.hpp"

namespace discern {

using LabelImage = cv::Mat;  // CV_32SC1
inline constexpr int kUnassigned = -1;

// A 2D box in inclusive pixel coordinates of the colour image.
struct PixelBox {
  int x_min = 0;
  int y_min = 0;
  int x_max = -1;
  int y_max = -1;
  bool empty() const { return x_max < x_min || y_max < y_min; }
  int width() const { return empty() ? 0 : x_max - x_min + 1; }
  int height() const { return empty() ? 0 : y_max - y_min + 1; }
  long area() const { return static_cast<long>(width()) * height(); }
};

// Intersection over union of two inclusive boxes (0 when either is empty).
inline double BoxIoU(const PixelBox& a, const PixelBox& b) {
  if (a.empty() || b.empty()) return 0.0;
  const PixelBox i{std::max(a.x_min, b.x_min), std::max(a.y_min, b.y_min), std::min(a.x_max, b.x_max),
                   std::min(a.y_max, b.y_max)};
  const double inter = static_cast<double>(i.area());
  return inter / (static_cast<double>(a.area()) + static_cast<double>(b.area()) - inter);
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_LABEL_IMAGE_H_
