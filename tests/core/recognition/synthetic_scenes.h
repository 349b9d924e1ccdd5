// File: tests/core/recognition/synthetic_scenes.h
//
// Seeded synthetic recognition scenes: a textured planar object (gradients,
// random shapes, printed text) warped by a known homography (rotation, scale,
// perspective) and pasted into a cluttered background made the same way.
//
// Every random draw is a statement of its own: the arguments of one call are
// evaluated in an order C++ leaves unspecified (g++ on x86-64 goes right to
// left, clang left to right), so draws inside one call's arguments built other
// scenes from the same seed under clang. The draws are made in the order g++
// evaluated the former one-call forms, so the scenes (and every figure
// measured on them with g++) are unchanged, and clang builds the same ones.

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
  // Three channels, the last drawn first.
  auto gradient_end = [&] {
    const int c2 = rng.uniform(0, 255);
    const int c1 = rng.uniform(0, 255);
    const int c0 = rng.uniform(0, 255);
    return cv::Vec3f(c0, c1, c2);
  };
  const cv::Vec3f a = gradient_end();
  const cv::Vec3f b = gradient_end();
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
  // A colour: the last channel drawn first.
  auto colour = [&] {
    const int c2 = rng.uniform(0, 256);
    const int c1 = rng.uniform(0, 256);
    const int c0 = rng.uniform(0, 256);
    return cv::Scalar(c0, c1, c2);
  };
  // A point: y drawn first.
  auto point = [&] {
    const int y = rng.uniform(0, size.height);
    const int x = rng.uniform(0, size.width);
    return cv::Point(x, y);
  };
  const int scale = std::max(size.width, size.height);
  for (int i = 0; i < shapes; ++i) {
    switch (rng.uniform(0, 5)) {
      case 0: {
        const cv::Scalar c = colour();
        const int radius = rng.uniform(scale / 60 + 2, scale / 10 + 3);
        const cv::Point centre = point();
        cv::circle(img, centre, radius, c, cv::FILLED, cv::LINE_AA);
        break;
      }
      case 1: {
        const int thickness = rng.uniform(0, 2) ? cv::FILLED : 2;
        const cv::Scalar c = colour();
        const cv::Point p2 = point();
        const cv::Point p1 = point();
        cv::rectangle(img, p1, p2, c, thickness, cv::LINE_AA);
        break;
      }
      case 2: {
        const cv::Scalar c = colour();
        const int angle = rng.uniform(0, 180);
        const int half_height = rng.uniform(3, scale / 12 + 4);
        const int half_width = rng.uniform(3, scale / 8 + 4);
        const cv::Point centre = point();
        cv::ellipse(img, centre, cv::Size(half_width, half_height), angle, 0,
                    360, c, cv::FILLED, cv::LINE_AA);
        break;
      }
      case 3: {
        // A braced list is evaluated left to right by every compiler.
        std::vector<cv::Point> tri = {point(), point(), point()};
        const cv::Scalar c = colour();
        cv::fillPoly(img, std::vector<std::vector<cv::Point>>{tri}, c,
                     cv::LINE_AA);
        break;
      }
      default: {
        const int thickness = rng.uniform(1, 4);
        const cv::Scalar c = colour();
        const cv::Point p2 = point();
        const cv::Point p1 = point();
        cv::line(img, p1, p2, c, thickness, cv::LINE_AA);
      }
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
    const int thickness = rng.uniform(1, 3);
    const cv::Scalar c = colour();
    const double font_scale = rng.uniform(0.4, 1.4);
    const int font = rng.uniform(0, 8);
    const cv::Point origin = point();
    cv::putText(img, word, origin, font, font_scale, c, thickness, cv::LINE_AA);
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
    const float dy = rng.uniform(-jitter, jitter);  // y first, as g++ drew
    const float dx = rng.uniform(-jitter, jitter);
    const cv::Point2f d(dx, dy);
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
