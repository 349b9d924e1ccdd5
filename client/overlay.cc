#include "client/overlay.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "opencv2/imgproc.hpp"

namespace discern::client {
namespace {

std::vector<cv::Point> ToPoints(const std::vector<Eigen::Vector2f>& polygon) {
  std::vector<cv::Point> out;
  for (const Eigen::Vector2f& p : polygon)
    out.emplace_back(static_cast<int>(std::lround(p.x())),
                     static_cast<int>(std::lround(p.y())));
  return out;
}

void Label(cv::Mat& image, const std::string& text, cv::Point at,
           const cv::Scalar& color) {
  int baseline = 0;
  const cv::Size size =
      cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline);
  at.x = std::clamp(at.x, 0, std::max(0, image.cols - size.width - 2));
  at.y = std::clamp(at.y, size.height + 2,
                    std::max(size.height + 2, image.rows - 2));
  cv::rectangle(image, cv::Point(at.x - 1, at.y - size.height - 2),
                cv::Point(at.x + size.width + 1, at.y + 2), cv::Scalar(0, 0, 0),
                cv::FILLED);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, color, 1,
              cv::LINE_AA);
}

// The pose frame's axes from its origin, `length` metres each: x red, y green,
// z blue (RGB image). An axis whose end is not in front of the camera is left
// out.
void DrawPoseAxes(cv::Mat& image, const ObjectPose& pose,
                  const CameraIntrinsics& k, double length) {
  const Eigen::Vector3d origin = pose.translation_m.cast<double>();
  if (!(origin.z() > 0.0) || !origin.allFinite()) return;
  const Eigen::Matrix3d r = pose.rotation.cast<double>().toRotationMatrix();
  const Eigen::Vector2d o = k.Project(origin);
  const cv::Scalar colours[3] = {cv::Scalar(255, 40, 40),
                                 cv::Scalar(40, 255, 40),
                                 cv::Scalar(60, 110, 255)};
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d end = origin + length * r.col(axis);
    if (!(end.z() > 0.0)) continue;
    const Eigen::Vector2d e = k.Project(end);
    if (!o.allFinite() || !e.allFinite() || o.cwiseAbs().maxCoeff() > 1e5 ||
        e.cwiseAbs().maxCoeff() > 1e5)
      continue;
    cv::line(image, cv::Point(std::lround(o.x()), std::lround(o.y())),
             cv::Point(std::lround(e.x()), std::lround(e.y())), colours[axis],
             2, cv::LINE_AA);
  }
}

}  // namespace

absl::Status Validate(const OverlayOptions& options) {
  if (options.max_structures < 0)
    return absl::InvalidArgumentError("max_structures: must be >= 0");
  if (!(options.fill_alpha >= 0.0 && options.fill_alpha <= 1.0)) {
    return absl::InvalidArgumentError("fill_alpha: must be in [0, 1]");
  }
  if (!(options.dim >= 0.0 && options.dim <= 1.0))
    return absl::InvalidArgumentError("dim: must be in [0, 1]");
  if (!(options.pose_axis_length_m > 0.0 && options.pose_axis_length_m <= 10.0))
    return absl::InvalidArgumentError(
        absl::StrCat("pose_axis_length_m: must be in (0, 10], got ",
                     options.pose_axis_length_m));
  return absl::OkStatus();
}

cv::Vec3b RankColor(int rank, int count) {
  const double hue_deg = std::fmod(rank * 137.508, 360.0);
  const double value =
      count <= 1 ? 255.0
                 : 255.0 - 145.0 * std::clamp(rank, 0, count - 1) / (count - 1);
  cv::Mat hsv(1, 1, CV_8UC3,
              cv::Scalar(hue_deg / 2.0, 210, value));  // OpenCV hue is 0..180
  cv::Mat rgb;
  cv::cvtColor(hsv, rgb, cv::COLOR_HSV2RGB);
  return rgb.at<cv::Vec3b>(0, 0);
}

cv::Mat OverlayBackground(const RgbdFrame& frame) {
  if (frame.has_color) return ColorAsRgb(frame);
  if (frame.range_kind != RangeKind::kDepthImage ||
      frame.depth.size() != frame.color.size())
    return frame.color;
  double lo = 0.0, hi = 0.0;
  cv::Mat valid = frame.depth > 0.0f;  // NaN compares false
  cv::minMaxLoc(frame.depth, &lo, &hi, nullptr, nullptr, valid);
  cv::Mat grey(frame.depth.size(), CV_8UC1, cv::Scalar(0));
  const double span = std::max(hi - lo, 1e-6);
  for (int y = 0; y < grey.rows; ++y) {
    const float* d = frame.depth.ptr<float>(y);
    uint8_t* g = grey.ptr<uint8_t>(y);
    for (int x = 0; x < grey.cols; ++x)
      if (d[x] > 0.0f)
        g[x] = static_cast<uint8_t>(235.0 - 180.0 * (d[x] - lo) / span);
  }
  cv::Mat rgb;
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

absl::StatusOr<cv::Mat> DrawOverlay(const cv::Mat& rgb,
                                    const FrameResult& result,
                                    const OverlayOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if ((rgb.type() != CV_8UC3 && rgb.type() != CV_8UC1) ||
      rgb.cols != result.image_width || rgb.rows != result.image_height) {
    return absl::InvalidArgumentError(
        absl::StrCat("rgb: must be CV_8UC3 or CV_8UC1 of ", result.image_width,
                     "x", result.image_height, ", got ", rgb.cols, "x",
                     rgb.rows, " type ", rgb.type()));
  }
  cv::Mat base;
  if (rgb.channels() == 1) {
    cv::cvtColor(rgb, base, cv::COLOR_GRAY2RGB);
  } else {
    base = rgb.clone();
  }
  base.convertTo(base, CV_8UC3, options.dim);

  std::vector<const Structure*> ranked;
  for (const Structure& s : result.structures) ranked.push_back(&s);
  std::stable_sort(
      ranked.begin(), ranked.end(),
      [](const Structure* a, const Structure* b) { return a->rank < b->rank; });
  if (static_cast<int>(ranked.size()) > options.max_structures)
    ranked.resize(options.max_structures);
  const int count = static_cast<int>(ranked.size());

  // Worst first, so that the best structures end up on top.
  for (int i = count - 1; i >= 0; --i) {
    const Structure& s = *ranked[i];
    if (s.box.empty()) continue;
    if (s.mask.type() != CV_8UC1 || s.mask.cols != s.box.width() ||
        s.mask.rows != s.box.height()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "structure of rank ", s.rank, ": mask not of its box's size"));
    }
    const cv::Rect image_rect(0, 0, base.cols, base.rows);
    const cv::Rect box_rect(s.box.x_min, s.box.y_min, s.box.width(),
                            s.box.height());
    const cv::Rect clipped = box_rect & image_rect;
    if (clipped.empty()) continue;
    const cv::Mat mask =
        s.mask(cv::Rect(clipped.x - box_rect.x, clipped.y - box_rect.y,
                        clipped.width, clipped.height));
    const cv::Vec3b c = RankColor(i, count);
    cv::Mat roi = base(clipped);
    // Objects (and structures whose role is not known, e.g. without range
    // data) are filled; support and background surfaces only outlined.
    const bool fill =
        s.role == StructureRole::kObject || s.role == StructureRole::kUnknown;
    for (int y = 0; fill && y < roi.rows; ++y) {
      const uint8_t* m = mask.ptr<uint8_t>(y);
      cv::Vec3b* px = roi.ptr<cv::Vec3b>(y);
      for (int x = 0; x < roi.cols; ++x) {
        if (m[x] == 0) continue;
        for (int ch = 0; ch < 3; ++ch) {
          px[x][ch] = cv::saturate_cast<uint8_t>((1.0 - options.fill_alpha) *
                                                     px[x][ch] +
                                                 options.fill_alpha * c[ch]);
        }
      }
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL,
                     cv::CHAIN_APPROX_SIMPLE, clipped.tl());
    cv::drawContours(base, contours, -1, cv::Scalar(c[0], c[1], c[2]), 1,
                     cv::LINE_AA);
  }
  if (options.draw_ranks) {
    for (int i = 0; i < count; ++i) {
      const Structure& s = *ranked[i];
      if (s.box.empty()) continue;
      const cv::Vec3b c = RankColor(i, count);
      Label(base, absl::StrCat("#", s.rank),
            cv::Point(s.box.x_min + 2, s.box.y_min + 14),
            cv::Scalar(c[0], c[1], c[2]));
    }
  }
  for (const Plane& p : result.planes) {
    const std::vector<cv::Point> outline = ToPoints(p.outline);
    if (outline.size() < 2) continue;
    const cv::Scalar color = p.role == PlaneRole::kSupport
                                 ? cv::Scalar(80, 220, 255)
                                 : cv::Scalar(200, 200, 200);
    cv::polylines(base, outline, /*isClosed=*/true, color, 2, cv::LINE_AA);
  }
  for (const Detection& d : result.detections) {
    const std::vector<cv::Point> quad = ToPoints(d.quad);
    if (quad.size() >= 2)
      cv::polylines(base, quad, /*isClosed=*/true, cv::Scalar(255, 230, 0), 2,
                    cv::LINE_AA);
    cv::Point at = quad.empty() ? cv::Point(d.box.x_min, d.box.y_min) : quad[0];
    for (const cv::Point& q : quad) {
      if (q.y < at.y) at = q;
    }
    Label(base, absl::StrFormat("%s %.2f", d.label, d.confidence),
          cv::Point(at.x, at.y - 4), cv::Scalar(255, 230, 0));
    if (d.pose.has_value() && result.color_intrinsics.width > 0)
      DrawPoseAxes(base, *d.pose, result.color_intrinsics,
                   options.pose_axis_length_m);
  }
  return base;
}

}  // namespace discern::client
