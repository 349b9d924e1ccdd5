// File: tests/core/recognition/plane_renders.h
//
// A textured planar model rendered into a camera at a known pose, with the
// depth image of the plane and Kinect-like depth noise: the ground truth for
// the pose tests. The model image of W x H pixels is a plane of
// scale_m_per_px metres per pixel; the plane frame has its origin at the
// image centre ((W-1)/2, (H-1)/2), x along the columns, y along the rows and
// z = x cross y, so model pixel (u, v) is the plane point
// scale * (u - (W-1)/2, v - (H-1)/2, 0) and p_camera = rotation * p + t.

#ifndef DISCERN_TESTS_CORE_RECOGNITION_PLANE_RENDERS_H_
#define DISCERN_TESTS_CORE_RECOGNITION_PLANE_RENDERS_H_

#include <cmath>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "core/common/camera_intrinsics.h"
#include "opencv2/core.hpp"
#include "opencv2/imgproc.hpp"

namespace discern::recognition::testing {

struct PlanePose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // plane -> camera
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // metres
};

struct PlaneRender {
  cv::Mat rgb;      // CV_8UC3, the camera's size
  cv::Mat depth_m;  // CV_32FC1, 0 = no reading
  cv::Mat mask;     // CV_8UC1, 255 where the plane is seen
};

struct RenderOptions {
  double scale_m_per_px = 0.001;
  double wall_depth_m = 1.8;  // the background: a wall facing the camera
  // Kinect-like depth noise: Gaussian sigma = depth_sigma_at_1m * z^2, then
  // disparity quantised to 1/8 pixel for a 7.5 cm baseline and the depth
  // rounded to millimetres (a 16-bit depth image). 0 = exact depth.
  double depth_sigma_at_1m = 0.0015;
  double image_noise_sigma = 2.0;  // grey levels
};

// Renders `model` (CV_8UC3) over `background` (CV_8UC3 of the camera's size)
// at `pose`: supersampled twice and averaged down (the sensor integrates over
// its pixels), plus image noise; the depth by intersecting each pixel's ray
// with the plane.
inline PlaneRender RenderPlane(const cv::Mat& model, const cv::Mat& background,
                               const PlanePose& pose, const CameraIntrinsics& k,
                               uint64_t seed, const RenderOptions& o = {}) {
  const double s = o.scale_m_per_px;
  const double cu = (model.cols - 1) / 2.0, cv_ = (model.rows - 1) / 2.0;
  Eigen::Matrix3d kk;
  kk << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  Eigen::Matrix3d rt;
  rt << pose.rotation.col(0), pose.rotation.col(1), pose.translation;
  Eigen::Matrix3d a;
  a << s, 0, -s * cu, 0, s, -s * cv_, 0, 0, 1;
  Eigen::Matrix3d up;  // low-res pixel centres to the 2x image's
  up << 2, 0, 0.5, 0, 2, 0.5, 0, 0, 1;
  const Eigen::Matrix3d h = up * kk * rt * a;
  cv::Matx33d hcv;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hcv(r, c) = h(r, c);
  cv::Mat big;
  cv::resize(background, big, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
  cv::warpPerspective(model, big, hcv, big.size(), cv::INTER_LINEAR,
                      cv::BORDER_TRANSPARENT);
  PlaneRender out;
  cv::resize(big, out.rgb, background.size(), 0, 0, cv::INTER_AREA);
  cv::RNG rng(seed);
  cv::Mat noise(out.rgb.size(), CV_32FC3);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, o.image_noise_sigma);
  cv::Mat f;
  out.rgb.convertTo(f, CV_32FC3);
  f += noise;
  f.convertTo(out.rgb, CV_8UC3);

  out.depth_m = cv::Mat::zeros(background.size(), CV_32FC1);
  out.mask = cv::Mat::zeros(background.size(), CV_8UC1);
  const Eigen::Vector3d n = pose.rotation.col(2);
  const double fb = 525.0 * 0.075;  // Kinect focal length x baseline, px m
  for (int y = 0; y < out.depth_m.rows; ++y) {
    for (int x = 0; x < out.depth_m.cols; ++x) {
      const Eigen::Vector3d ray((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
      double z = o.wall_depth_m;
      const double denom = n.dot(ray);
      if (std::abs(denom) > 1e-9) {
        const double lambda = n.dot(pose.translation) / denom;
        const Eigen::Vector3d p =
            pose.rotation.transpose() * (lambda * ray - pose.translation);
        const double u = p.x() / s + cu, v = p.y() / s + cv_;
        if (lambda > 0 && lambda < z && u >= -0.5 && v >= -0.5 &&
            u <= model.cols - 0.5 && v <= model.rows - 0.5) {
          z = lambda;
          out.mask.at<uint8_t>(y, x) = 255;
        }
      }
      if (o.depth_sigma_at_1m > 0) {
        z += rng.gaussian(o.depth_sigma_at_1m * z * z);
        const double disparity = std::round(8.0 * fb / z) / 8.0;
        z = std::round(1000.0 * fb / disparity) / 1000.0;
      }
      out.depth_m.at<float>(y, x) = static_cast<float>(z);
    }
  }
  return out;
}

// Tilt `tilt_deg` about the in-plane axis at `axis_deg` from x, after an
// in-plane turn of `turn_deg`, at `translation`.
inline PlanePose MakePose(double tilt_deg, double axis_deg, double turn_deg,
                          const Eigen::Vector3d& translation) {
  const double d = M_PI / 180.0;
  const Eigen::Vector3d axis(std::cos(axis_deg * d), std::sin(axis_deg * d),
                             0.0);
  PlanePose p;
  p.rotation = (Eigen::AngleAxisd(tilt_deg * d, axis) *
                Eigen::AngleAxisd(turn_deg * d, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  p.translation = translation;
  return p;
}

}  // namespace discern::recognition::testing

#endif  // DISCERN_TESTS_CORE_RECOGNITION_PLANE_RENDERS_H_
