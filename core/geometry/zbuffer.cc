#include "core/geometry/zbuffer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "core/common/cancel.h"

namespace discern::geometry {
namespace {

bool Usable(const Eigen::Vector2f& uv, const Eigen::Vector3f& p) {
  return std::isfinite(uv.x()) && std::isfinite(uv.y()) && IsValidPoint(p) &&
         p.z() > 0.0f;
}

}  // namespace

cv::Mat PaintPointIndices(const std::vector<Eigen::Vector2f>& pixels,
                          const PointCloud& cloud,
                          const std::vector<float>& radii_px, cv::Size size) {
  cv::Mat owner(size, CV_32SC1, cv::Scalar(-1));
  // A per-pixel depth test is the same as painting far to near (nearer discs
  // overwrite farther ones) without the sort; ties go to the lower index.
  cv::Mat zbuf(size, CV_32FC1,
               cv::Scalar(std::numeric_limits<float>::infinity()));
  const size_t n = std::min(pixels.size(), cloud.size());
  for (size_t i = 0; i < n; ++i) {
    // A cancelled analysis stops painting; its caller's CheckCancel reports it.
    if (i % 4096 == 0 && CancelRequested()) break;
    const Eigen::Vector2f& uv = pixels[i];
    const Eigen::Vector3f& p = cloud.points[i];
    if (!Usable(uv, p)) continue;
    const float r = radii_px.empty() ? 0.0f : std::max(0.0f, radii_px[i]);
    const int cx = static_cast<int>(std::lround(uv.x()));
    const int cy = static_cast<int>(std::lround(uv.y()));
    const int ir = static_cast<int>(std::floor(r));
    const int x0 = std::max(0, cx - ir - 1),
              x1 = std::min(size.width - 1, cx + ir + 1);
    const int y0 = std::max(0, cy - ir - 1),
              y1 = std::min(size.height - 1, cy + ir + 1);
    const float r2 = r * r;
    const int index = static_cast<int>(i);
    for (int y = y0; y <= y1; ++y) {
      float* zrow = zbuf.ptr<float>(y);
      int* orow = owner.ptr<int>(y);
      const float dy = y - uv.y();
      for (int x = x0; x <= x1; ++x) {
        const float dx = x - uv.x();
        const bool centre = (x == cx && y == cy);
        if (!centre && dx * dx + dy * dy > r2) continue;
        if (p.z() < zrow[x]) {
          zrow[x] = p.z();
          orow[x] = index;
        }
      }
    }
  }
  return owner;
}

std::vector<float> EstimatePaintRadii(
    const PointCloud& cloud, const std::vector<Eigen::Vector2f>& pixels,
    const PaintRadiusOptions& options) {
  std::vector<float> radii(cloud.size(), 0.0f);
  auto finish = [&](size_t i, float spacing) {
    radii[i] = std::clamp(options.spacing_factor * spacing,
                          options.min_radius_px, options.max_radius_px);
  };
  auto usable_pair = [&](size_t i, size_t j) {
    if (!Usable(pixels[j], cloud.points[j])) return false;
    const float zi = cloud.points[i].z(), zj = cloud.points[j].z();
    return std::abs(zi - zj) <= options.max_relative_jump * zi;
  };

  if (cloud.IsOrganized()) {
    const int w = cloud.width, h = cloud.height;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        if (!Usable(pixels[i], cloud.points[i])) continue;
        float spacing = 0.0f;
        int count = 0;
        const int dxs[4] = {1, -1, 0, 0}, dys[4] = {0, 0, 1, -1};
        for (int k = 0; k < 4; ++k) {
          const int nx = x + dxs[k], ny = y + dys[k];
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const size_t j = static_cast<size_t>(ny) * w + nx;
          if (!usable_pair(i, j)) continue;
          spacing = std::max(spacing, (pixels[j] - pixels[i]).norm());
          ++count;
        }
        finish(i, count > 0 ? spacing
                            : options.max_radius_px / options.spacing_factor);
      }
    }
    return radii;
  }

  // Unorganized: hash the projections into square cells and take the nearest
  // projection among the 3x3 cells around each point. A cell keeps at most
  // kCandidates points as candidates: a cell holding more (one point a pixel or
  // denser) has a spacing of at most a pixel or so either way, and a degenerate
  // cloud (N points projected to one pixel) then costs O(N), not O(N^2).
  constexpr float kCell = 8.0f;
  constexpr size_t kCandidates = 64;
  auto key = [](int cx, int cy) {
    return (static_cast<int64_t>(cx) << 32) ^ static_cast<uint32_t>(cy);
  };
  std::unordered_map<int64_t, std::vector<uint32_t>> cells;
  cells.reserve(cloud.size() / 4 + 1);
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!Usable(pixels[i], cloud.points[i])) continue;
    std::vector<uint32_t>& cell =
        cells[key(static_cast<int>(std::floor(pixels[i].x() / kCell)),
                  static_cast<int>(std::floor(pixels[i].y() / kCell)))];
    if (cell.size() < kCandidates) cell.push_back(static_cast<uint32_t>(i));
  }
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!Usable(pixels[i], cloud.points[i])) continue;
    const int cx = static_cast<int>(std::floor(pixels[i].x() / kCell));
    const int cy = static_cast<int>(std::floor(pixels[i].y() / kCell));
    float best = std::numeric_limits<float>::infinity();
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        auto it = cells.find(key(cx + dx, cy + dy));
        if (it == cells.end()) continue;
        for (uint32_t j : it->second) {
          if (j == i || !usable_pair(i, j)) continue;
          const float d = (pixels[j] - pixels[i]).norm();
          if (d > 1e-3f) best = std::min(best, d);
        }
      }
    }
    finish(i, std::isfinite(best)
                  ? best
                  : options.max_radius_px / options.spacing_factor);
  }
  return radii;
}

}  // namespace discern::geometry
