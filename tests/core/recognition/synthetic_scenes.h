// File: tests/core/recognition/synthetic_scenes.h
//
// Seeded synthetic recognition scenes: a textured planar object (gradients,
// random shapes, printed text) warped by a known homography (rotation, scale,
// perspective) and pasted into a cluttered background made the same way.

#ifndef DISCERN_TESTS_CORE_RECOGNITION_SYNTHETIC_SCENES_H_
#define DISCERN_TESTS_CORE_RECOGNITION_SYNTHETIC_SCENES_H_

#include <cmath>
#include <string>
#include <vector>

#include "opencv2/calib3d.hpp"
#include "opencv2/core.hpp"
#include "opencv2/imgproc.hpp"

namespace discern::recognition::testing {

// An RGB (CV_8UC3) image of random shapes and text over a gradient.
inline cv::Mat Texture(cv::Size size, uint64_t seed, int shapes) {
  cv::RNG rng(seed);
  cv::Mat img(size, CV_8UC3);
  const cv::Vec3f a(rng.uniform(0, 255), rng.uniform(0, 255),
                    rng.uniform(0, 255));
  const cv::Vec3f b(rng.uniform(0, 255), rng.uniform(0, 255),
                    rng.uniform(0, 255));
  const double dir = rng.uniform(0.0, 2 * CV_PI);
  const double span = std::abs(std::cos(dir)) * size.width +
                      std::abs(std::sin(dir)) * size.height;
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      double t = (std::cos(dir) * x + std::sin(dir) * y) / span;
      t = t - std::floor(t);
      const cv::Vec3f c = a * (1 - t) + b * t;
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(c[0]),
                                          cv::saturate_cast<uchar>(c[1]),
                                          cv::saturate_cast<uchar>(c[2]));
    }
  }
  auto colour = [&] {
    return cv::Scalar(rng.uniform(0, 256), rng.uniform(0, 256),
                      rng.uniform(0, 256));
  };
  auto point = [&] {
    return cv::Point(rng.uniform(0, size.width), rng.uniform(0, size.height));
  };
  const int scale = std::max(size.width, size.height);
  for (int i = 0; i < shapes; ++i) {
    switch (rng.uniform(0, 5)) {
      case 0:
        cv::circle(img, point(), rng.uniform(scale / 60 + 2, scale / 10 + 3),
                   colour(), cv::FILLED, cv::LINE_AA);
        break;
      case 1:
        cv::rectangle(img, point(), point(), colour(),
                      rng.uniform(0, 2) ? cv::FILLED : 2, cv::LINE_AA);
        break;
      case 2:
        cv::ellipse(img, point(),
                    cv::Size(rng.uniform(3, scale / 8 + 4),
                             rng.uniform(3, scale / 12 + 4)),
                    rng.uniform(0, 180), 0, 360, colour(), cv::FILLED,
                    cv::LINE_AA);
        break;
      case 3: {
        std::vector<cv::Point> tri = {point(), point(), point()};
        cv::fillPoly(img, std::vector<std::vector<cv::Point>>{tri}, colour(),
                     cv::LINE_AA);
        break;
      }
      default:
        cv::line(img, point(), point(), colour(), rng.uniform(1, 4),
                 cv::LINE_AA);
    }
  }
  // Random words (no fixed vocabulary, so that a background never prints the
  // object's own words).
  for (int i = 0; i < 3 + shapes / 10; ++i) {
    std::string word;
    const int len = rng.uniform(4, 9);
    for (int j = 0; j < len; ++j) {
      word += static_cast<char>(rng.uniform(0, 2) ? 'A' + rng.uniform(0, 26)
                                                  : 'a' + rng.uniform(0, 26));
    }
    cv::putText(img, word, point(), rng.uniform(0, 8), rng.uniform(0.4, 1.4),
                colour(), rng.uniform(1, 3), cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  return img;
}

struct SyntheticScene {
  cv::Mat frame_rgb;       // CV_8UC3 RGB
  cv::Matx33d homography;  // object image -> frame
  std::vector<cv::Point2f>
      true_corners;  // the object's image corners mapped into the frame
};

// The object image warped by `h` into `background` (alpha-blended edges) with
// Gaussian noise (sigma 3 grey levels, seeded).
inline SyntheticScene PasteWithHomography(const cv::Mat& object,
                                          const cv::Mat& background,
                                          const cv::Matx33d& h,
                                          uint64_t noise_seed) {
  SyntheticScene s;
  s.homography = h;
  const std::vector<cv::Point2f> corners = {
      {0, 0},
      {static_cast<float>(object.cols - 1), 0},
      {static_cast<float>(object.cols - 1),
       static_cast<float>(object.rows - 1)},
      {0, static_cast<float>(object.rows - 1)}};
  cv::perspectiveTransform(corners, s.true_corners, cv::Mat(h));
  cv::Mat warped, alpha;
  cv::warpPerspective(object, warped, cv::Mat(h), background.size(),
                      cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(object.size(), CV_32FC1, cv::Scalar(1.0f)), alpha,
                      cv::Mat(h), background.size(), cv::INTER_LINEAR);
  cv::Mat out(background.size(), CV_8UC3);
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      const float a = alpha.at<float>(y, x);
      const cv::Vec3b& o = warped.at<cv::Vec3b>(y, x);
      const cv::Vec3b& g = background.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) {
        out.at<cv::Vec3b>(y, x)[ch] =
            cv::saturate_cast<uchar>(a * o[ch] + (1 - a) * g[ch]);
      }
    }
  }
  cv::RNG rng(noise_seed);
  cv::Mat noise(out.size(), CV_16SC3);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat noisy;
  out.convertTo(noisy, CV_16SC3);
  noisy += noise;
  noisy.convertTo(s.frame_rgb, CV_8UC3);
  return s;
}

// A similarity transform: the object scaled by `scale`, rotated by `angle_deg`
// about its centre, with the centre placed at `center`.
inline cv::Matx33d Similarity(const cv::Mat& object, cv::Point2f center,
                              double angle_deg, double scale) {
  const double a = angle_deg * CV_PI / 180.0, c = std::cos(a) * scale,
               s = std::sin(a) * scale;
  const double ox = (object.cols - 1) / 2.0, oy = (object.rows - 1) / 2.0;
  return cv::Matx33d(c, -s, center.x - (c * ox - s * oy), s, c,
                     center.y - (s * ox + c * oy), 0, 0, 1);
}

// The object image warped by a random homography (rotation in [0, 360), scale
// log-uniform in [0.5, 2], each corner moved by up to 10 % of the object's size
// for perspective) into `background`, with noise.
inline SyntheticScene PasteObject(const cv::Mat& object,
                                  const cv::Mat& background, uint64_t seed) {
  cv::RNG rng(seed);
  const double theta = rng.uniform(0.0, 2 * CV_PI);
  const double scale = std::exp2(rng.uniform(-1.0, 1.0));
  const cv::Point2f c((object.cols - 1) / 2.0f, (object.rows - 1) / 2.0f);
  const std::vector<cv::Point2f> corners = {
      {0, 0},
      {static_cast<float>(object.cols - 1), 0},
      {static_cast<float>(object.cols - 1),
       static_cast<float>(object.rows - 1)},
      {0, static_cast<float>(object.rows - 1)}};
  std::vector<cv::Point2f> moved;
  const float jitter = 0.10f * std::max(object.cols, object.rows);
  for (const cv::Point2f& p : corners) {
    const cv::Point2f d(rng.uniform(-jitter, jitter),
                        rng.uniform(-jitter, jitter));
    const cv::Point2f q = p - c + d;
    moved.emplace_back(static_cast<float>(scale * (std::cos(theta) * q.x -
                                                   std::sin(theta) * q.y)),
                       static_cast<float>(scale * (std::sin(theta) * q.x +
                                                   std::cos(theta) * q.y)));
  }
  cv::Rect2f bound = cv::boundingRect(moved);
  const float W = static_cast<float>(background.cols),
              H = static_cast<float>(background.rows);
  const float cx = bound.width < W
                       ? rng.uniform(-bound.x, W - bound.x - bound.width)
                       : W / 2 - bound.x - bound.width / 2;
  const float cy = bound.height < H
                       ? rng.uniform(-bound.y, H - bound.y - bound.height)
                       : H / 2 - bound.y - bound.height / 2;
  for (cv::Point2f& p : moved) p += cv::Point2f(cx, cy);
  return PasteWithHomography(
      object, background,
      cv::Matx33d(cv::getPerspectiveTransform(corners, moved)), rng.state);
}

}  // namespace discern::recognition::testing

#endif  // DISCERN_TESTS_CORE_RECOGNITION_SYNTHETIC_SCENES_H_
