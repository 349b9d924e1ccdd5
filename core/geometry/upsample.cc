#include "core/geometry/upsample.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/geometry/range_projection.h"

namespace discern::geometry {
namespace {

struct Corner {
  Eigen::Vector3f p;   // colour frame
  Eigen::Vector2f uv;  // colour pixel
};

void RasterizeTriangle(const Corner& a, const Corner& b, const Corner& c, PointCloud& out, cv::Mat& zbuf) {
  const float area = (b.uv - a.uv).x() * (c.uv - a.uv).y() - (b.uv - a.uv).y() * (c.uv - a.uv).x();
  if (std::abs(area) < 1e-9f) return;
  const float xmin = std::min({a.uv.x(), b.uv.x(), c.uv.x()}), xmax = std::max({a.uv.x(), b.uv.x(), c.uv.x()});
  const float ymin = std::min({a.uv.y(), b.uv.y(), c.uv.y()}), ymax = std::max({a.uv.y(), b.uv.y(), c.uv.y()});
  // A small margin so that pixel centres on a vertex (registered frames) are not lost to rounding.
  constexpr float kMargin = 1e-3f;
  const int x0 = std::max(0, static_cast<int>(std::ceil(xmin - kMargin)));
  const int x1 = std::min(out.width - 1, static_cast<int>(std::floor(xmax + kMargin)));
  const int y0 = std::max(0, static_cast<int>(std::ceil(ymin - kMargin)));
  const int y1 = std::min(out.height - 1, static_cast<int>(std::floor(ymax + kMargin)));
  const float inv_za = 1.0f / a.p.z(), inv_zb = 1.0f / b.p.z(), inv_zc = 1.0f / c.p.z();
  const float inv_area = 1.0f / area;
  constexpr float kEps = -1e-4f;  // closed edges, so that shared edges leave no cracks
  for (int y = y0; y <= y1; ++y) {
    float* zrow = zbuf.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2f q(x, y);
      const float la = ((b.uv - q).x() * (c.uv - q).y() - (b.uv - q).y() * (c.uv - q).x()) * inv_area;
      const float lb = ((c.uv - q).x() * (a.uv - q).y() - (c.uv - q).y() * (a.uv - q).x()) * inv_area;
      const float lc = 1.0f - la - lb;
      if (la < kEps || lb < kEps || lc < kEps) continue;
      // Perspective-correct: interpolate P / z and 1 / z linearly in the image.
      const float wa = la * inv_za, wb = lb * inv_zb, wc = lc * inv_zc;
      const float wsum = wa + wb + wc;
      const Eigen::Vector3f p = (wa * a.p + wb * b.p + wc * c.p) / wsum;
      if (p.z() < zrow[x]) {
        zrow[x] = p.z();
        out.at(x, y) = p;
      }
    }
  }
}

}  // namespace

absl::StatusOr<PointCloud> UpsampleRangeToColor(const RgbdFrame& frame, const UpsampleOptions& options) {
  if (!(options.max_relative_jump > 0.0f && options.max_relative_jump <= 1.0f)) {
    return absl::InvalidArgumentError("upsample: max_relative_jump must be in (0, 1]");
  }
  if (absl::Status s = Validate(frame); !s.ok()) return s;
  absl::StatusOr<PointCloud> range = RangeInColorFrame(frame);
  if (!range.ok()) return range.status();
  if (!range->IsOrganized()) {
    return absl::InvalidArgumentError("upsample: linear up-sampling needs organized range data (a depth image "
                                      "or an organized point set)");
  }
  const std::vector<Eigen::Vector2f> uv = ProjectPoints(*range, frame.color_intrinsics);
  PointCloud out = PointCloud::Organized(frame.color_intrinsics.width, frame.color_intrinsics.height);
  cv::Mat zbuf(out.height, out.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  const int w = range->width, h = range->height;
  auto corner = [&](int x, int y, Corner* c) {
    const size_t i = static_cast<size_t>(y) * w + x;
    if (!std::isfinite(uv[i].x())) return false;
    c->p = range->points[i];
    c->uv = uv[i];
    return true;
  };
  auto smooth = [&](const Corner& a, const Corner& b, const Corner& c) {
    const float zmin = std::min({a.p.z(), b.p.z(), c.p.z()}), zmax = std::max({a.p.z(), b.p.z(), c.p.z()});
    return zmax - zmin <= options.max_relative_jump * zmin;
  };
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      Corner c00, c10, c01, c11;
      const bool v00 = corner(x, y, &c00), v10 = corner(x + 1, y, &c10);
      const bool v01 = corner(x, y + 1, &c01), v11 = corner(x + 1, y + 1, &c11);
      if (v00 && v10 && v01 && smooth(c00, c10, c01)) RasterizeTriangle(c00, c10, c01, out, zbuf);
      if (v10 && v11 && v01 && smooth(c10, c11, c01)) RasterizeTriangle(c10, c11, c01, out, zbuf);
      // Where one corner is missing, the other diagonal may still make a triangle.
      if (!v01 && v00 && v10 && v11 && smooth(c00, c10, c11)) RasterizeTriangle(c00, c10, c11, out, zbuf);
      if (!v10 && v00 && v11 && v01 && smooth(c00, c11, c01)) RasterizeTriangle(c00, c11, c01, out, zbuf);
    }
  }
  if (range->HasColors()) out.colors.clear();  // colours belong to the colour image now
  return out;
}

cv::Mat DepthImageOf(const PointCloud& organized) {
  cv::Mat depth(organized.height, organized.width, CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < organized.height; ++y) {
    float* row = depth.ptr<float>(y);
    for (int x = 0; x < organized.width; ++x) {
      const Eigen::Vector3f& p = organized.at(x, y);
      if (IsValidPoint(p)) row[x] = p.z();
    }
  }
  return depth;
}

}  // namespace discern::geometry
