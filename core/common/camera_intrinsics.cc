#include "core/common/camera_intrinsics.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace discern {
namespace {

constexpr int kMaxSide = 16384;

bool AllFinite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

bool CameraIntrinsics::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

Eigen::Vector2d CameraIntrinsics::Project(const Eigen::Vector3d& point) const {
  double x = point.x() / point.z();
  double y = point.y() / point.z();
  if (HasDistortion()) {
    const auto [k1, k2, p1, p2, k3] = distortion;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    x = xd;
    y = yd;
  }
  return {fx * x + cx, fy * y + cy};
}

Eigen::Vector3d CameraIntrinsics::BackProject(const Eigen::Vector2d& pixel, double depth) const {
  const double xd = (pixel.x() - cx) / fx;
  const double yd = (pixel.y() - cy) / fy;
  double x = xd;
  double y = yd;
  if (HasDistortion()) {
    // Fixed-point inversion of the distortion model, as cv::undistortPoints does; converges in a few steps for
    // the moderate distortion of RGB-D and machine-vision lenses.
    const auto [k1, k2, p1, p2, k3] = distortion;
    for (int i = 0; i < 20; ++i) {
      const double r2 = x * x + y * y;
      const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
      const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
      x = (xd - dx) / radial;
      y = (yd - dy) / radial;
    }
  }
  return {x * depth, y * depth, depth};
}

bool CameraIntrinsics::Contains(const Eigen::Vector2d& pixel) const {
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 && pixel.y() < height - 0.5;
}

CameraIntrinsics CameraIntrinsics::Scaled(double scale) const {
  CameraIntrinsics out = *this;
  out.width = static_cast<int>(std::lround(width * scale));
  out.height = static_cast<int>(std::lround(height * scale));
  const double sx = static_cast<double>(out.width) / width;
  const double sy = static_cast<double>(out.height) / height;
  out.fx = fx * sx;
  out.fy = fy * sy;
  // Pixel centres: u' + 0.5 = s (u + 0.5).
  out.cx = (cx + 0.5) * sx - 0.5;
  out.cy = (cy + 0.5) * sy - 0.5;
  return out;
}

absl::Status Validate(const CameraIntrinsics& k) {
  if (k.width <= 0 || k.height <= 0 || k.width > kMaxSide || k.height > kMaxSide) {
    return absl::InvalidArgumentError(absl::StrCat("intrinsics: image size ", k.width, "x", k.height,
                                                   " must be in 1..", kMaxSide, " on each side"));
  }
  if (!AllFinite({k.fx, k.fy}) || k.fx <= 0.0 || k.fy <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("intrinsics: focal lengths fx=", k.fx, " fy=", k.fy, " must be finite and > 0"));
  }
  if (!AllFinite({k.cx, k.cy})) {
    return absl::InvalidArgumentError("intrinsics: principal point (cx, cy) must be finite");
  }
  for (double d : k.distortion) {
    if (!std::isfinite(d)) return absl::InvalidArgumentError("intrinsics: distortion coefficients must be finite");
  }
  return absl::OkStatus();
}

CameraIntrinsics KinectIntrinsics() {
  return {.width = 640, .height = 480, .fx = 525.0, .fy = 525.0, .cx = 319.5, .cy = 239.5};
}

namespace {
constexpr double kPi = 3.14159265358979323846;
double FocalFromFov(int pixels, double fov_deg) { return 0.5 * pixels / std::tan(0.5 * fov_deg * kPi / 180.0); }
}  // namespace

CameraIntrinsics Sr3000Intrinsics() {
  return {.width = 176, .height = 144, .fx = FocalFromFov(176, 47.5), .fy = FocalFromFov(144, 39.6),
          .cx = 87.5, .cy = 71.5};
}

CameraIntrinsics Gc1350Intrinsics() {
  const double f = FocalFromFov(1360, 28.0);
  return {.width = 1360, .height = 1024, .fx = f, .fy = f, .cx = 679.5, .cy = 511.5};
}

}  // namespace discern
