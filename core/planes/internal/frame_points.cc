#include "core/planes/internal/frame_points.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "Eigen/Eigenvalues"
#include "core/geometry/range_projection.h"
#include "core/geometry/upsample.h"
#include "core/geometry/zbuffer.h"
#include "opencv2/imgproc.hpp"

namespace discern::planes_internal {

absl::StatusOr<ColorPoints> ColorAlignedPoints(const RgbdFrame& frame,
                                               bool upsample,
                                               float max_relative_jump) {
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  if (frame.range_kind == RangeKind::kNone) {
    return absl::FailedPreconditionError(
        "range: the plane pipelines need range data (a depth image or a point "
        "cloud); the frame has none");
  }
  absl::StatusOr<PointCloud> cloud = geometry::RangeInColorFrame(frame);
  if (!cloud.ok()) return cloud.status();
  const CameraIntrinsics& ci = frame.color_intrinsics;
  ColorPoints cp;
  cp.image_size = cv::Size(ci.width, ci.height);
  cp.points.reserve(cloud->size());
  cp.uv.reserve(cloud->size());
  cp.pixel.reserve(cloud->size());
  const std::vector<Eigen::Vector2f> uv = geometry::ProjectPoints(*cloud, ci);

  // A colour-resolution grid whose every point projects into its own pixel
  // needs no painting.
  bool grid = cloud->IsOrganized() && cloud->width == ci.width &&
              cloud->height == ci.height;
  for (size_t i = 0; grid && i < cloud->size(); ++i) {
    if (!IsValidPoint(cloud->points[i])) continue;
    if (!std::isfinite(uv[i].x())) {
      grid = false;
      break;
    }
    const int x = static_cast<int>(std::lround(uv[i].x())),
              y = static_cast<int>(std::lround(uv[i].y()));
    grid = static_cast<size_t>(y) * ci.width + x == i;
  }
  if (!grid && upsample && cloud->IsOrganized()) {
    absl::StatusOr<PointCloud> dense = geometry::UpsampleRangeToColor(
        frame, {.max_relative_jump = max_relative_jump});
    if (!dense.ok()) return dense.status();
    for (size_t i = 0; i < dense->size(); ++i) {
      const Eigen::Vector3f& p = dense->points[i];
      if (!IsValidPoint(p) || p.z() <= 0.0f) continue;
      cp.points.push_back(p);
      cp.uv.emplace_back(static_cast<float>(i % ci.width),
                         static_cast<float>(i / ci.width));
      cp.pixel.push_back(static_cast<int>(i));
    }
    cp.one_per_pixel = true;
    return cp;
  }
  std::vector<float> radii;
  if (!grid) radii = geometry::EstimatePaintRadii(*cloud, uv);
  cp.one_per_pixel = grid;
  for (size_t i = 0; i < cloud->size(); ++i) {
    const Eigen::Vector3f& p = cloud->points[i];
    if (!IsValidPoint(p) || p.z() <= 0.0f) continue;
    cp.points.push_back(p);
    cp.uv.push_back(uv[i]);
    int pixel = -1;
    if (ci.Contains(uv[i].cast<double>())) {
      const int x =
          std::clamp(static_cast<int>(std::lround(uv[i].x())), 0, ci.width - 1);
      const int y = std::clamp(static_cast<int>(std::lround(uv[i].y())), 0,
                               ci.height - 1);
      pixel = y * ci.width + x;
    }
    cp.pixel.push_back(pixel);
    if (!grid) cp.radius_px.push_back(radii[i]);
  }
  return cp;
}

cv::Mat PaintLabels(const ColorPoints& cp,
                    const std::vector<int>& point_labels) {
  cv::Mat labels(cp.image_size, CV_32SC1, cv::Scalar(-1));
  int* out = labels.ptr<int>(0);
  if (cp.one_per_pixel) {
    for (size_t i = 0; i < cp.points.size(); ++i) {
      if (point_labels[i] >= 0 && cp.pixel[i] >= 0)
        out[cp.pixel[i]] = point_labels[i];
    }
    return labels;
  }
  std::vector<int> members;
  for (size_t i = 0; i < cp.points.size(); ++i) {
    if (point_labels[i] >= 0) members.push_back(static_cast<int>(i));
  }
  if (members.empty()) return labels;
  std::vector<Eigen::Vector3f> pts;
  std::vector<Eigen::Vector2f> uv;
  std::vector<float> radii;
  for (int i : members) {
    pts.push_back(cp.points[i]);
    uv.push_back(cp.uv[i]);
    radii.push_back(cp.radius_px[i]);
  }
  const PointCloud subset = PointCloud::Unorganized(std::move(pts));
  const cv::Mat owner =
      geometry::PaintPointIndices(uv, subset, radii, cp.image_size);
  const int* own = owner.ptr<int>(0);
  for (int k = 0; k < cp.image_size.area(); ++k) {
    if (own[k] >= 0) out[k] = point_labels[members[own[k]]];
  }
  return labels;
}

bool FitPlane(const std::vector<Eigen::Vector3f>& points,
              const std::vector<int>& indices, Eigen::Vector4f& plane) {
  if (indices.size() < 3) return false;
  // A stride of at most ~20000 points is as good a fit and bounds the cost.
  const size_t step = std::max<size_t>(1, indices.size() / 20000);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  size_t used = 0;
  for (size_t k = 0; k < indices.size(); k += step, ++used) {
    mean += points[indices[k]].cast<double>();
  }
  mean /= static_cast<double>(used);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < indices.size(); k += step) {
    const Eigen::Vector3d d = points[indices[k]].cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues()[1] > 0.0))
    return false;
  Eigen::Vector3d n = eig.eigenvectors().col(0).normalized();
  double d = -n.dot(mean);
  if (d < 0.0) {
    n = -n;
    d = -d;
  }
  plane << n.cast<float>(), static_cast<float>(d);
  return plane.allFinite();
}

PlaneFootprint::PlaneFootprint(const Eigen::Vector4f& plane,
                               const std::vector<Eigen::Vector3f>& points,
                               const std::vector<int>& inliers)
    : plane_(plane) {
  const Eigen::Vector3f n = plane.head<3>();
  origin_ = -plane[3] * n;
  u_ = n.unitOrthogonal();
  v_ = n.cross(u_);
  std::vector<cv::Point2f> projected;
  const size_t step = std::max<size_t>(1, inliers.size() / 20000);
  for (size_t k = 0; k < inliers.size(); k += step) {
    const Eigen::Vector3f d = points[inliers[k]] - origin_;
    projected.emplace_back(d.dot(u_), d.dot(v_));
  }
  if (projected.size() >= 3) cv::convexHull(projected, hull_);
}

bool PlaneFootprint::Contains(const Eigen::Vector3f& p) const {
  if (hull_.size() < 3) return false;
  const Eigen::Vector3f d = p - origin_;
  return cv::pointPolygonTest(hull_, cv::Point2f(d.dot(u_), d.dot(v_)),
                              false) >= 0.0;
}

std::vector<Eigen::Vector2f> PixelOutline(const ColorPoints& cp,
                                          const std::vector<int>& indices) {
  std::vector<cv::Point2f> pixels;
  const size_t step = std::max<size_t>(1, indices.size() / 20000);
  for (size_t k = 0; k < indices.size(); k += step) {
    const Eigen::Vector2f& uv = cp.uv[indices[k]];
    if (!std::isfinite(uv.x()) || !std::isfinite(uv.y())) continue;
    pixels.emplace_back(
        std::clamp(uv.x(), 0.0f, static_cast<float>(cp.image_size.width - 1)),
        std::clamp(uv.y(), 0.0f, static_cast<float>(cp.image_size.height - 1)));
  }
  std::vector<Eigen::Vector2f> outline;
  if (pixels.size() < 3) return outline;
  std::vector<cv::Point2f> hull;
  cv::convexHull(pixels, hull);
  for (const cv::Point2f& q : hull) outline.emplace_back(q.x, q.y);
  return outline;
}

OrientedBox OrientedBoxOf(const std::vector<Eigen::Vector3f>& points,
                          const std::vector<int>& indices) {
  OrientedBox box;
  if (indices.empty()) return box;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : indices) mean += points[i].cast<double>();
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d d = points[i].cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Matrix3f axes = eig.eigenvectors().cast<float>();
  Eigen::Vector3f lo =
      Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  const Eigen::Vector3f m = mean.cast<float>();
  for (int i : indices) {
    const Eigen::Vector3f q = axes.transpose() * (points[i] - m);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3f extent = hi - lo;
  std::array<int, 3> order = {0, 1, 2};
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return extent[a] > extent[b]; });
  for (int k = 0; k < 3; ++k) {
    box.axes.col(k) = axes.col(order[k]);
    box.extent[k] = extent[order[k]];
  }
  box.axes.col(2) = box.axes.col(0).cross(box.axes.col(1));
  box.center = m + axes * (0.5f * (lo + hi));
  return box;
}

std::vector<Structure> RankedStructures(
    const ColorPoints& cp, const std::vector<int>& point_labels, int count,
    int min_pixels, Modality modality,
    const std::vector<std::vector<std::pair<std::string, double>>>& features,
    cv::Mat& labels) {
  const cv::Mat painted = PaintLabels(cp, point_labels);
  std::vector<int> pixels(count, 0);
  const int* in = painted.ptr<int>(0);
  const int area = cp.image_size.area();
  for (int k = 0; k < area; ++k) {
    if (in[k] >= 0) ++pixels[in[k]];
  }
  std::vector<int> kept;
  for (int c = 0; c < count; ++c) {
    if (pixels[c] >= min_pixels && pixels[c] > 0) kept.push_back(c);
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [&](int a, int b) { return pixels[a] > pixels[b]; });
  std::vector<int> rank_of(count, -1);
  for (size_t r = 0; r < kept.size(); ++r)
    rank_of[kept[r]] = static_cast<int>(r);

  labels.create(cp.image_size, CV_32SC1);
  int* out = labels.ptr<int>(0);
  std::vector<PixelBox> boxes(
      kept.size(), PixelBox{cp.image_size.width, cp.image_size.height, -1, -1});
  for (int k = 0; k < area; ++k) {
    const int r = in[k] >= 0 ? rank_of[in[k]] : -1;
    out[k] = r;
    if (r < 0) continue;
    const int x = k % cp.image_size.width, y = k / cp.image_size.width;
    PixelBox& b = boxes[r];
    b.x_min = std::min(b.x_min, x);
    b.y_min = std::min(b.y_min, y);
    b.x_max = std::max(b.x_max, x);
    b.y_max = std::max(b.y_max, y);
  }
  std::vector<std::vector<int>> members(kept.size());
  for (size_t i = 0; i < cp.points.size(); ++i) {
    if (point_labels[i] >= 0 && rank_of[point_labels[i]] >= 0) {
      members[rank_of[point_labels[i]]].push_back(static_cast<int>(i));
    }
  }
  std::vector<Structure> out_structures(kept.size());
  for (size_t r = 0; r < kept.size(); ++r) {
    Structure& s = out_structures[r];
    s.rank = static_cast<int>(r);
    s.modality = modality;
    s.box = boxes[r];
    s.pixel_count = pixels[kept[r]];
    s.point_count = static_cast<int>(members[r].size());
    s.score = std::log(static_cast<double>(s.pixel_count));
    const cv::Rect roi(s.box.x_min, s.box.y_min, s.box.width(), s.box.height());
    cv::compare(labels(roi), cv::Scalar(static_cast<int>(r)), s.mask,
                cv::CMP_EQ);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i : members[r]) sum += cp.points[i].cast<double>();
    if (!members[r].empty())
      s.centroid = (sum / static_cast<double>(members[r].size())).cast<float>();
    s.box3d = OrientedBoxOf(cp.points, members[r]);
    s.features = {{"pixels", static_cast<double>(s.pixel_count)},
                  {"points", static_cast<double>(s.point_count)}};
    if (kept[r] < static_cast<int>(features.size())) {
      for (const auto& f : features[kept[r]]) s.features.push_back(f);
    }
  }
  return out_structures;
}

}  // namespace discern::planes_internal
