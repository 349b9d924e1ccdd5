#include "core/planes/internal/hough.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <thread>

#include "core/common/cancel.h"
#include "core/planes/internal/parallel.h"

namespace discern::planes_internal {

std::optional<HoughPeak> StrongestHoughPlane(
    const std::vector<Eigen::Vector3f>& points, const std::vector<int>& sample,
    double theta_step_rad, double phi_step_rad, double rho_step_m) {
  if (sample.empty() || !(theta_step_rad > 0) || !(phi_step_rad > 0) ||
      !(rho_step_m > 0))
    return std::nullopt;
  constexpr double kPi = std::numbers::pi;
  const int n_theta =
      std::max(1, static_cast<int>(std::lround(kPi / theta_step_rad)));
  const int n_phi =
      std::max(1, static_cast<int>(std::lround(kPi / phi_step_rad)));
  const double d_theta = kPi / n_theta, d_phi = kPi / n_phi;

  // Points as structure of arrays, and the largest |p| bounding rho.
  const size_t n = sample.size();
  std::vector<float> xs(n), ys(n), zs(n);
  float r_max = 0.0f;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3f& p = points[sample[k]];
    xs[k] = p.x();
    ys[k] = p.y();
    zs[k] = p.z();
    r_max = std::max(r_max, p.norm());
  }
  const float rho_step = static_cast<float>(rho_step_m);
  const int n_rho = static_cast<int>(std::ceil(2.0f * r_max / rho_step)) + 3;
  const float rho_origin = -r_max - rho_step;  // rho of bin 0's centre

  // Trigonometric tables: the unit normal of every (theta, phi) cell centre.
  std::vector<float> cos_t(n_theta), sin_t(n_theta), cos_p(n_phi), sin_p(n_phi);
  for (int i = 0; i < n_theta; ++i) {
    cos_t[i] = static_cast<float>(std::cos((i + 0.5) * d_theta));
    sin_t[i] = static_cast<float>(std::sin((i + 0.5) * d_theta));
  }
  for (int j = 0; j < n_phi; ++j) {
    cos_p[j] = static_cast<float>(std::cos(-kPi / 2 + (j + 0.5) * d_phi));
    sin_p[j] = static_cast<float>(std::sin(-kPi / 2 + (j + 0.5) * d_phi));
  }

  // Cell by cell (outer) so that one cell's rho row stays in cache while every
  // point votes into it; each vote is split linearly between the two nearest
  // rho bins, which keeps a plane on a bin border whole.
  // Theta rows are split between threads; each keeps its own best cell, and
  // the strongest wins (ties to the lower cell), whatever the thread count.
  const float inv_step = 1.0f / rho_step;
  const int threads = std::max(
      1,
      std::min(n_theta, static_cast<int>(std::thread::hardware_concurrency())));
  std::vector<HoughPeak> bests(threads);
  std::vector<int> best_cell(threads, -1);
  const int rows_per = (n_theta + threads - 1) / threads;
  ParallelFor(threads, threads, 1, [&](int t_begin, int t_end) {
    std::vector<float> row(n_rho);
    for (int t = t_begin; t < t_end; ++t) {
      HoughPeak& best = bests[t];
      best.votes = 0.0f;
      for (int i = t * rows_per; i < std::min(n_theta, (t + 1) * rows_per);
           ++i) {
        // A cancelled analysis stops voting; the caller's CheckCancel
        // reports it.
        if (CancelRequested()) break;
        for (int j = 0; j < n_phi; ++j) {
          const float nx = cos_t[i] * sin_p[j], ny = sin_t[i] * sin_p[j],
                      nz = cos_p[j];
          std::fill(row.begin(), row.end(), 0.0f);
          for (size_t k = 0; k < n; ++k) {
            const float f =
                (nx * xs[k] + ny * ys[k] + nz * zs[k] - rho_origin) * inv_step;
            const int b = static_cast<int>(f);
            const float w = f - static_cast<float>(b);
            row[b] += 1.0f - w;
            row[b + 1] += w;
          }
          const auto it = std::max_element(row.begin(), row.end());
          if (*it > best.votes) {
            best.votes = *it;
            best.theta_rad = (i + 0.5) * d_theta;
            best.phi_rad = -kPi / 2 + (j + 0.5) * d_phi;
            best.rho_m =
                rho_origin + static_cast<float>(it - row.begin()) * rho_step;
            best.plane << nx, ny, nz, static_cast<float>(-best.rho_m);
            best_cell[t] = i * n_phi + j;
          }
        }
      }
    }
  });
  HoughPeak best;
  best.votes = 0.0f;
  for (int t = 0; t < threads; ++t) {
    if (bests[t].votes > best.votes) best = bests[t];
  }
  if (!(best.votes > 0.0f)) return std::nullopt;
  if (best.plane[3] < 0.0f) best.plane = -best.plane;
  return best;
}

}  // namespace discern::planes_internal
