#include "core/recognition/pose_estimation.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "Eigen/SVD"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "opencv2/calib3d.hpp"
#include "opencv2/core/eigen.hpp"

namespace discern::recognition {
namespace {

absl::Status OutOfRange(const char* name, double value, const char* range) {
  return absl::InvalidArgumentError(absl::StrCat(
      "pose options: ", name, " must be in ", range, ", got ", value));
}

cv::Matx33d CameraMatrix(const CameraIntrinsics& k) {
  return {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
}

double Median(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

}  // namespace

absl::Status Validate(const PoseOptions& o) {
  if (!(o.ransac_reprojection_px > 0.0 && o.ransac_reprojection_px <= 100.0))
    return OutOfRange("ransac_reprojection_px", o.ransac_reprojection_px,
                      "(0, 100]");
  if (o.ransac_iterations < 10 || o.ransac_iterations > 100000)
    return OutOfRange("ransac_iterations", o.ransac_iterations, "[10, 100000]");
  if (o.min_inliers < 6 || o.min_inliers > 10000)
    return OutOfRange("min_inliers", o.min_inliers, "[6, 10000]");
  if (o.depth_search_px < 0 || o.depth_search_px > 10)
    return OutOfRange("depth_search_px", o.depth_search_px, "[0, 10]");
  if (!(o.max_plane_rms_m > 0.0 && o.max_plane_rms_m <= 1.0))
    return OutOfRange("max_plane_rms_m", o.max_plane_rms_m, "(0, 1]");
  return absl::OkStatus();
}

absl::StatusOr<std::optional<ObjectPose>> EstimatePosePnP(
    const std::vector<Eigen::Vector3f>& object_points,
    const std::vector<Eigen::Vector2f>& image_points,
    const CameraIntrinsics& intrinsics, const PoseOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  DISCERN_RETURN_IF_ERROR(Validate(intrinsics));
  if (object_points.size() != image_points.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "EstimatePosePnP: ", object_points.size(), " object points for ",
        image_points.size(), " image points"));
  }
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (size_t i = 0; i < object_points.size(); ++i) {
    const Eigen::Vector3f& p = object_points[i];
    const Eigen::Vector2f& q = image_points[i];
    if (!p.allFinite() || !q.allFinite()) continue;
    obj.emplace_back(p.x(), p.y(), p.z());
    img.emplace_back(q.x(), q.y());
  }
  if (static_cast<int>(obj.size()) < options.min_inliers) return std::nullopt;
  const cv::Matx33d k = CameraMatrix(intrinsics);
  const cv::Mat dist(intrinsics.distortion.size(), 1, CV_64F,
                     const_cast<double*>(intrinsics.distortion.data()));
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  try {
    // OpenCV's PnP RANSAC seeds its own generator with a constant: the same
    // correspondences give the same pose.
    const bool ok = cv::solvePnPRansac(
        obj, img, k, dist, rvec, tvec, /*useExtrinsicGuess=*/false,
        options.ransac_iterations,
        static_cast<float>(options.ransac_reprojection_px), 0.999, inliers,
        cv::SOLVEPNP_ITERATIVE);
    if (!ok || static_cast<int>(inliers.size()) < options.min_inliers)
      return std::nullopt;
    std::vector<cv::Point3f> in_obj;
    std::vector<cv::Point2f> in_img;
    for (int i : inliers) {
      in_obj.push_back(obj[i]);
      in_img.push_back(img[i]);
    }
    cv::solvePnPRefineLM(in_obj, in_img, k, dist, rvec, tvec);
    std::vector<cv::Point2f> projected;
    cv::projectPoints(in_obj, rvec, tvec, k, dist, projected);
    double sum_sq = 0.0;
    for (size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2f d = projected[i] - in_img[i];
      sum_sq += static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y;
    }
    cv::Matx33d r_cv;
    cv::Rodrigues(rvec, r_cv);
    Eigen::Matrix3d r;
    cv::cv2eigen(cv::Mat(r_cv), r);
    const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1),
                            tvec.at<double>(2));
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const cv::Point3f& p : in_obj)
      centroid += Eigen::Vector3d(p.x, p.y, p.z);
    centroid /= static_cast<double>(in_obj.size());
    if (!t.allFinite() || !r.allFinite() || (r * centroid + t).z() <= 0.0)
      return std::nullopt;
    ObjectPose pose;
    pose.rotation =
        Eigen::Quaternionf(Eigen::Quaterniond(r).normalized().cast<float>());
    pose.translation_m = t.cast<float>();
    pose.reprojection_error_px =
        std::sqrt(sum_sq / static_cast<double>(projected.size()));
    pose.inlier_count = static_cast<int>(inliers.size());
    pose.source = PoseSource::kModelPoints;
    return pose;
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("PnP failed: ", e.what()));
  }
}

absl::StatusOr<std::optional<PlaneFit>> FitModelPlane(
    const std::vector<Eigen::Vector2f>& model_px,
    const std::vector<Eigen::Vector3f>& camera_points, int min_points) {
  if (model_px.size() != camera_points.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("FitModelPlane: ", model_px.size(), " model points for ",
                     camera_points.size(), " camera points"));
  }
  std::vector<int> kept;
  for (size_t i = 0; i < model_px.size(); ++i) {
    if (model_px[i].allFinite() && camera_points[i].allFinite())
      kept.push_back(static_cast<int>(i));
  }
  const int need = std::max(3, min_points);
  PlaneFit fit;
  for (int round = 0; round < 3; ++round) {
    if (static_cast<int>(kept.size()) < need) return std::nullopt;
    const int n = static_cast<int>(kept.size());
    Eigen::Matrix3Xd src(3, n), dst(3, n);
    for (int j = 0; j < n; ++j) {
      src.col(j) << model_px[kept[j]].cast<double>(), 0.0;
      dst.col(j) = camera_points[kept[j]].cast<double>();
    }
    // Nearly collinear model points leave the plane's rotation undetermined.
    const Eigen::Matrix2Xd centred =
        src.topRows<2>().colwise() - src.topRows<2>().rowwise().mean();
    const Eigen::Vector2d sv =
        Eigen::JacobiSVD<Eigen::Matrix2Xd>(centred).singularValues();
    if (!(sv(1) > 1e-3 * sv(0))) return std::nullopt;
    const Eigen::Matrix4d m = Eigen::umeyama(src, dst, /*with_scaling=*/true);
    const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
    fit.scale = std::cbrt(sr.determinant());
    if (!(fit.scale > 0.0) || !std::isfinite(fit.scale)) return std::nullopt;
    fit.rotation = sr / fit.scale;
    fit.translation = m.topRightCorner<3, 1>();
    std::vector<double> residual(n);
    double sum_sq = 0.0;
    for (int j = 0; j < n; ++j) {
      residual[j] = (sr * src.col(j) + fit.translation - dst.col(j)).norm();
      sum_sq += residual[j] * residual[j];
    }
    fit.rms_m = std::sqrt(sum_sq / n);
    fit.kept = kept;
    if (round == 2) break;
    const double limit = std::max(3.0 * Median(residual), 0.005);
    std::vector<int> next;
    for (int j = 0; j < n; ++j) {
      if (residual[j] <= limit) next.push_back(kept[j]);
    }
    if (next.size() == kept.size()) break;
    kept = std::move(next);
  }
  return fit;
}

}  // namespace discern::recognition
