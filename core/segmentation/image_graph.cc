#include "core/segmentation/image_graph.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "opencv2/imgproc.hpp"

namespace discern::segmentation {

absl::Status Validate(const ImageGraphOptions& options) {
  if (!(options.smoothing_sigma_px >= 0.0 &&
        options.smoothing_sigma_px <= 10.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("smoothing_sigma_px: must be in [0, 10], got ",
                     options.smoothing_sigma_px));
  }
  if (!(options.weight_quantum > 0.0f && options.weight_quantum <= 16.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "weight_quantum: must be in (0, 16], got ", options.weight_quantum));
  }
  return absl::OkStatus();
}

absl::StatusOr<SortedGraph> BuildImageGraph(const cv::Mat& image,
                                            const ImageGraphOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (image.empty()) return absl::InvalidArgumentError("image: is empty");
  if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
    return absl::InvalidArgumentError("image: must be CV_8UC3 or CV_8UC1");
  }
  cv::Mat f;
  image.convertTo(f, CV_MAKETYPE(CV_32F, image.channels()));
  if (options.smoothing_sigma_px > 0.0) {
    // FH's reference code uses a kernel of half-width ceil(4 sigma).
    const int half =
        static_cast<int>(std::ceil(4.0 * options.smoothing_sigma_px));
    cv::GaussianBlur(f, f, cv::Size(2 * half + 1, 2 * half + 1),
                     options.smoothing_sigma_px, options.smoothing_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  const int w = image.cols, h = image.rows, ch = image.channels();
  std::vector<GraphEdge> edges;
  edges.reserve(static_cast<size_t>(w) * h * 4);
  const float inv_q = 1.0f / options.weight_quantum;
  auto dist = [&](const float* p, const float* q) {
    float s = 0.0f;
    for (int c = 0; c < ch; ++c) {
      const float d = p[c] - q[c];
      s += d * d;
    }
    return std::sqrt(s);
  };
  auto add = [&](int a, int b, float weight) {
    edges.push_back({static_cast<uint32_t>(a), static_cast<uint32_t>(b),
                     static_cast<uint32_t>(std::lround(weight * inv_q))});
  };
  for (int y = 0; y < h; ++y) {
    const float* row = f.ptr<float>(y);
    const float* next = y + 1 < h ? f.ptr<float>(y + 1) : nullptr;
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      const float* p = row + x * ch;
      if (x + 1 < w) add(i, i + 1, dist(p, p + ch));
      if (next != nullptr) {
        add(i, i + w, dist(p, next + x * ch));
        if (x + 1 < w) add(i, i + w + 1, dist(p, next + (x + 1) * ch));
        if (x > 0) add(i, i + w - 1, dist(p, next + (x - 1) * ch));
      }
    }
  }
  return SortEdges(w * h, std::move(edges), options.weight_quantum);
}

}  // namespace discern::segmentation
