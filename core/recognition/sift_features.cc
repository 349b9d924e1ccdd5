#include "core/recognition/sift_features.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "absl/strings/str_cat.h"
#include "opencv2/features2d.hpp"
#include "opencv2/imgproc.hpp"

namespace discern::recognition {

absl::Status Validate(const SiftOptions& options) {
  if (options.max_features < 0 || options.max_features > 100000) {
    return absl::InvalidArgumentError(
        absl::StrCat("sift.max_features must be in [0, 100000], got ",
                     options.max_features));
  }
  if (options.octave_layers < 1 || options.octave_layers > 8) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sift.octave_layers must be in [1, 8], got ", options.octave_layers));
  }
  if (!(options.contrast_threshold > 0.0 &&
        options.contrast_threshold <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sift.contrast_threshold must be in (0, 1], got ",
                     options.contrast_threshold));
  }
  if (!(options.edge_threshold >= 1.0 && options.edge_threshold <= 100.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sift.edge_threshold must be in [1, 100], got ",
                     options.edge_threshold));
  }
  if (!(options.sigma >= 0.5 && options.sigma <= 5.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sift.sigma must be in [0.5, 5], got ", options.sigma));
  }
  if (options.max_pixels < (1 << 16) || options.max_pixels > (1 << 23)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sift.max_pixels must be in [65536, 8388608], got ",
                     options.max_pixels));
  }
  return absl::OkStatus();
}

double SiftBaseScale(const cv::Size& size, const SiftOptions& options) {
  const double doubling =
      options.double_image || size.width < 16 || size.height < 16 ? 2.0 : 1.0;
  const double pixels = static_cast<double>(size.width) * size.height;
  if (pixels <= 0.0) return doubling;
  return std::min(doubling, std::sqrt(options.max_pixels / pixels));
}

absl::StatusOr<cv::Mat> ToGray(const cv::Mat& image) {
  if (image.empty()) return absl::InvalidArgumentError("image is empty");
  cv::Mat gray;
  switch (image.type()) {
    case CV_8UC1:
      return image;
    case CV_8UC3:
      cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
      return gray;
    case CV_8UC4:
      cv::cvtColor(image, gray, cv::COLOR_RGBA2GRAY);
      return gray;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("image must be CV_8UC1, CV_8UC3 or CV_8UC4, got type ",
                       image.type()));
  }
}

absl::StatusOr<SiftFeatures> ExtractSift(const cv::Mat& gray,
                                         const cv::Mat& mask,
                                         const SiftOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (gray.empty()) return absl::InvalidArgumentError("image is empty");
  if (gray.type() != CV_8UC1) {
    return absl::InvalidArgumentError(
        absl::StrCat("image must be CV_8UC1, got type ", gray.type()));
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != gray.size())) {
    return absl::InvalidArgumentError(
        "mask must be empty or CV_8UC1 of the image's size");
  }
  SiftFeatures out;
  try {
    // max_features is applied below (not by OpenCV) so that ties are broken
    // the same way on every run.
    cv::Ptr<cv::SIFT> sift =
        cv::SIFT::create(0, options.octave_layers, options.contrast_threshold,
                         options.edge_threshold, options.sigma);
    cv::Mat descriptors;
    // OpenCV always doubles its input, so the image is resized by half the
    // first octave's scale: not at all for Lowe's doubling, by 0.5 to start
    // at the original resolution, by less for an image over max_pixels.
    const double resize = SiftBaseScale(gray.size(), options) / 2.0;
    if (resize >= 1.0) {
      sift->detectAndCompute(gray, mask, out.keypoints, descriptors);
    } else {
      cv::Mat small, small_mask;
      const cv::Size size(std::max(1, cvRound(gray.cols * resize)),
                          std::max(1, cvRound(gray.rows * resize)));
      cv::resize(gray, small, size, 0, 0, cv::INTER_AREA);
      if (!mask.empty()) {
        cv::resize(mask, small_mask, size, 0, 0, cv::INTER_NEAREST);
      }
      sift->detectAndCompute(small, small_mask, out.keypoints, descriptors);
      // Pixel centres map back as x = (x' + 0.5) / s - 0.5, per axis (the
      // rounded size makes the two factors differ slightly); sizes by the
      // mean factor, and the octave by the whole octaves the resize skipped.
      const float sx = static_cast<float>(gray.cols) / size.width;
      const float sy = static_cast<float>(gray.rows) / size.height;
      const int skipped =
          static_cast<int>(std::lround(std::log2(0.5 * (sx + sy))));
      for (cv::KeyPoint& k : out.keypoints) {
        k.pt = cv::Point2f((k.pt.x + 0.5f) * sx - 0.5f,
                           (k.pt.y + 0.5f) * sy - 0.5f);
        k.size *= 0.5f * (sx + sy);
        const int octave = static_cast<int8_t>(k.octave & 255) + skipped;
        k.octave = (k.octave & ~255) | (octave & 255);
      }
    }
    if (out.keypoints.empty()) {
      out.descriptors = cv::Mat(0, 128, CV_32F);
    } else {
      descriptors.convertTo(out.descriptors, CV_32F);
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("SIFT failed: ", e.what()));
  }
  KeepStrongest(out, options.max_features);
  return out;
}

void KeepStrongest(SiftFeatures& features, int max_features) {
  if (max_features <= 0 ||
      static_cast<int>(features.keypoints.size()) <= max_features) {
    return;
  }
  // A stable sort by response, then the kept ones in their original order, so
  // that ties are broken the same way on every run.
  std::vector<int> order(features.keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return features.keypoints[a].response > features.keypoints[b].response;
  });
  order.resize(max_features);
  std::sort(order.begin(), order.end());
  std::vector<cv::KeyPoint> kept;
  cv::Mat kept_desc(static_cast<int>(order.size()), features.descriptors.cols,
                    features.descriptors.type());
  for (size_t i = 0; i < order.size(); ++i) {
    kept.push_back(features.keypoints[order[i]]);
    features.descriptors.row(order[i]).copyTo(
        kept_desc.row(static_cast<int>(i)));
  }
  features.keypoints = std::move(kept);
  features.descriptors = kept_desc;
}

}  // namespace discern::recognition
