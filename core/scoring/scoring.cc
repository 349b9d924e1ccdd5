#include "core/scoring/scoring.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <initializer_list>
#include <string_view>
#include <thread>
#include <tuple>

#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/common/exact_quotient.h"
#include "core/common/status_macros.h"
#include "core/segmentation/parallel.h"

namespace discern::scoring {
namespace {

using regionlets::FrameData;
using regionlets::Regionlet;
using regionlets::SubRegionlet;

constexpr int kHistBins = 512;  // 8 x 8 x 8 RGB bins

struct Moments {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
  int n = 0;
  // Accumulated relative to an origin for numerical stability.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  bool has_origin = false;
  void SetOrigin(const Eigen::Vector3f& p) {
    origin = p.cast<double>();
    has_origin = true;
  }
  // Adds the sums of `m`, which must share this origin.
  void Merge(const Moments& m) {
    sum += m.sum;
    sq += m.sq;
    n += m.n;
  }
  void Add(const Eigen::Vector3f& p) {
    if (!has_origin) SetOrigin(p);
    const Eigen::Vector3d d = p.cast<double>() - origin;
    sum += d;
    // Upper triangle only; Full() mirrors it.
    sq(0, 0) += d.x() * d.x(), sq(0, 1) += d.x() * d.y();
    sq(0, 2) += d.x() * d.z(), sq(1, 1) += d.y() * d.y();
    sq(1, 2) += d.y() * d.z(), sq(2, 2) += d.z() * d.z();
    ++n;
  }
};

struct Pca {
  bool ok = false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  Eigen::Vector3d eig = Eigen::Vector3d::Zero();       // descending
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns match eig
  Eigen::Vector3d normal =
      Eigen::Vector3d::UnitZ();  // smallest axis, towards the camera
  Eigen::Vector3d lps =
      Eigen::Vector3d(0, 0, 1);  // linear-, planar-, scatter-ness
};

Pca PcaOf(const Moments& m) {
  Pca p;
  if (m.n < 3) {
    if (m.n > 0) p.mean = m.origin + m.sum / m.n;
    return p;
  }
  const Eigen::Vector3d mu = m.sum / m.n;
  p.mean = m.origin + mu;
  Eigen::Matrix3d sq = m.sq;
  sq(1, 0) = sq(0, 1), sq(2, 0) = sq(0, 2), sq(2, 1) = sq(1, 2);
  p.cov = sq / m.n - mu * mu.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(p.cov);
  for (int i = 0; i < 3; ++i) {
    p.eig(i) = std::max(0.0, solver.eigenvalues()(2 - i));
    p.axes.col(i) = solver.eigenvectors().col(2 - i);
  }
  p.normal = p.axes.col(2);
  if (p.normal.dot(-p.mean) < 0.0) p.normal = -p.normal;
  if (p.eig(0) > 0.0) {
    p.lps = {(p.eig(0) - p.eig(1)) / p.eig(0), (p.eig(1) - p.eig(2)) / p.eig(0),
             p.eig(2) / p.eig(0)};
  }
  p.ok = true;
  return p;
}

struct PixelMoments {
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int n = 0;
  void Add(double x, double y) {
    sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
    ++n;
  }
  void Merge(const PixelMoments& m) {
    sx += m.sx, sy += m.sy, sxx += m.sxx, syy += m.syy, sxy += m.sxy;
    n += m.n;
  }
  // Product of the two standard deviations of the pixel positions (area of the
  // 1-sigma PCA box / 4).
  double SigmaProduct() const {
    if (n < 2) return 0.0;
    const double mx = sx / n, my = sy / n;
    const double a = sxx / n - mx * mx, b = sxy / n - mx * my,
                 c = syy / n - my * my;
    return std::sqrt(
        std::max(0.0, a * c - b * b));  // sqrt(det) = sqrt(mu1 mu2)
  }
};

struct CellStats {
  Moments moments;
  Pca pca;
  PixelMoments pix;
  double mean_z = 0.0;
  // Cloud index per control bin (G x G, row-major), -1 none: G * G entries
  // of Scorer::ctrl_ from ctrl.
  int ctrl = 0;
  int centre_point = -1;  // the point nearest the cell's centre pixel
  // The non-empty colour bins, ascending, and their pixel counts (exact in
  // float): Scorer::hist_bins_ / hist_counts_ [hist_begin, hist_end).
  int hist_begin = 0, hist_end = 0;
  int area = 0;
  int perimeter = 0;
  double self_continuity = 1.0, verticality = 1.0, compactness = 1.0,
         log_phi = 0.0;
};

class Scorer {
 public:
  Scorer(const FrameData& data, const ScoringOptions& o,
         const std::vector<uint16_t>& bins)
      : data_(data),
        o_(o),
        bins_(bins),
        width_(data.image_size.width),
        height_(data.image_size.height) {
    // Without range data only the 2D cues count (appearance, compactness,
    // colour histogram): the 3D features, read on no points, weigh 0 and are
    // left out of the features list.
    const double range_w = data.has_range ? 1.0 : 0.0;
    // Without a colour image (a range-only frame) the colour cue weighs 0 and
    // is left out likewise.
    const double color_w = data.has_color ? 1.0 : 0.0;
    regionlet_w_ = {o.w_appearance,
                    o.shape_model == kShapeNone ? 0.0 : range_w * o.w_shape,
                    range_w * o.w_self_continuity, range_w * o.w_verticality,
                    o.w_compactness};
    cell_w_ = {range_w * o.w_self_continuity, range_w * o.w_verticality,
               o.w_compactness};
    pair_w_ = {range_w * o.w_pair_continuity, range_w * o.w_concavity,
               range_w * o.w_projection,      range_w * o.w_alignment,
               color_w * o.w_color,           range_w * o.w_surface};
    // One padding row (plus a pixel) on each side: the 4-neighbours of any
    // pixel are addressable, and read 0 outside the image rows.
    mask_.assign(static_cast<size_t>(width_) * height_ + 2 * (width_ + 1), 0);
    even_.fill(0);
    odd_.fill(0);
    dense_.fill(0.0f);
  }

  RegionletScore Score(const Regionlet& r);

 private:
  double Normalise(double error_m, double depth_m) const {
    const double scale =
        o_.noise.noise_at_1m_m *
        std::pow(std::max(depth_m, 1e-3), o_.noise.noise_depth_exponent);
    return std::exp2(-std::max(0.0, error_m) / scale);
  }
  double Clamp(double f) const { return std::clamp(f, o_.min_feature, 1.0); }
  // log of the weighted mean of Eq. 4 / Eq. 6: arithmetic (the paper's) or
  // geometric (feature_mean = 1, the mean of the logs).
  double LogMean(const double* values, const double* weights, int n) const {
    double wsum = 0.0, acc = 0.0;
    for (int i = 0; i < n; ++i) {
      wsum += weights[i];
      acc += weights[i] * (o_.feature_mean == 1 ? std::log(Clamp(values[i]))
                                                : Clamp(values[i]));
    }
    if (wsum <= 0.0) return 0.0;
    return o_.feature_mean == 1 ? acc / wsum : std::log(Clamp(acc / wsum));
  }
  double Compactness(int area, int perimeter) const {
    if (perimeter <= 0) return 1.0;
    return std::min(1.0,
                    16.0 * area / (static_cast<double>(perimeter) * perimeter));
  }
  // Verticality: image-projected area (pixel spread at the mean depth) over the
  // 3D area spanned along the two directions of largest variation.
  double Verticality(const Pca& pca, const PixelMoments& pix,
                     double mean_z) const {
    if (!pca.ok || pix.n < 3) return 1.0;
    const double area3 = std::sqrt(pca.eig(0) * pca.eig(1));
    if (!(area3 > 1e-12)) return 1.0;
    const double m_per_px = mean_z / data_.focal_px;
    return std::min(1.0, pix.SigmaProduct() * m_per_px * m_per_px / area3);
  }
  // Excess of the 3D distance between two control points over the distance
  // their pixel offset spans at their depth: the depth gap, which a
  // discontinuity makes large.
  double Gap(int a, int b) const {
    const Eigen::Vector3f& pa = data_.cloud.points[a];
    const Eigen::Vector3f& pb = data_.cloud.points[b];
    const double d = (pa - pb).norm();
    const double s = (data_.pixels[a] - data_.pixels[b]).norm() * 0.5 *
                     (pa.z() + pb.z()) / data_.focal_px;
    return std::max(0.0, d - s);
  }
  void ControlPoints(const Regionlet& r, const SubRegionlet& s, CellStats& c);
  // Moves the counts of even_ and odd_ (then cleared) into c's histogram.
  void TakeHistogram(CellStats& c);
  // The colour-histogram intersection of two cells: the sum over the bins, in
  // bin order, of min(count_a / area_a, count_b / area_b) in float. Bins empty
  // in b add exactly 0, so only b's bins are visited; a's counts are read
  // from dense_ (ScatterHistogram(a)).
  float HistogramIntersection(const CellStats& a, const CellStats& b) const;
  // Writes c's counts into dense_ (all zero before) or clears them again.
  void ScatterHistogram(const CellStats& c, bool clear) {
    for (int t = c.hist_begin; t < c.hist_end; ++t)
      dense_[hist_bins_[t]] = clear ? 0.0f : hist_counts_[t];
  }
  double PairContinuity(const SubRegionlet& a, const CellStats& ca,
                        const SubRegionlet& b, const CellStats& cb) const;

  const FrameData& data_;
  const ScoringOptions& o_;
  const std::vector<uint16_t>& bins_;
  const int width_, height_;
  // The weights of Eq. 4 (regionlet and sub-regionlet) and Eq. 6, in the
  // order of the feature arrays; the 3D ones 0 without range data.
  std::array<double, 5> regionlet_w_;
  std::array<double, 3> cell_w_;
  std::array<double, 6> pair_w_;
  std::vector<uint8_t>
      mask_;  // the regionlet's pixels, at mask_[width_ + 1 + p]
  // Per-regionlet scratch, reused (no allocation once grown).
  std::vector<CellStats> cells_;
  std::vector<int> ctrl_;
  std::vector<float> best_;
  std::vector<uint16_t> hist_bins_;
  std::vector<float> hist_counts_;
  std::vector<double> pair_log_sum_;
  std::vector<int> pair_count_;
  // Colour bin counts of the cell being scored, in two interleaved halves
  // (runs of equal bins would otherwise chain every increment on the previous
  // store); all zero between cells.
  std::array<int32_t, kHistBins> even_, odd_;
  std::array<float, kHistBins> dense_;  // one cell's counts, else all zero
};

void Scorer::TakeHistogram(CellStats& c) {
  c.hist_begin = static_cast<int>(hist_bins_.size());
  for (int k0 = 0; k0 < kHistBins; k0 += 16) {
    int32_t any = 0;
    for (int k = k0; k < k0 + 16; ++k) any |= even_[k] | odd_[k];
    if (any == 0) continue;
    for (int k = k0; k < k0 + 16; ++k) {
      const int32_t n = even_[k] + odd_[k];
      if (n == 0) continue;
      hist_bins_.push_back(static_cast<uint16_t>(k));
      hist_counts_.push_back(static_cast<float>(n));
      even_[k] = odd_[k] = 0;
    }
  }
  c.hist_end = static_cast<int>(hist_bins_.size());
}

float Scorer::HistogramIntersection(const CellStats& a,
                                    const CellStats& b) const {
  const float ia = 1.0f / a.area, ib = 1.0f / b.area;
  const uint16_t* bins = hist_bins_.data();
  const float* counts = hist_counts_.data();
  const float* dense_a = dense_.data();
  float acc = 0.0f;
  for (int t = b.hist_begin; t < b.hist_end; ++t)
    acc += std::min(dense_a[bins[t]] * ia, counts[t] * ib);
  return acc;
}

void Scorer::ControlPoints(const Regionlet& r, const SubRegionlet& s,
                           CellStats& c) {
  const int g = o_.control_grid;
  const double side = r.cell_size_px;
  c.ctrl = static_cast<int>(ctrl_.size());
  ctrl_.resize(ctrl_.size() + g * g, -1);
  int* ctrl = ctrl_.data() + c.ctrl;
  best_.assign(g * g, std::numeric_limits<float>::infinity());
  float* best = best_.data();
  float best_centre = std::numeric_limits<float>::infinity();
  const float x0 = static_cast<float>(s.cell.x_min) - 0.5f,
              y0 = static_cast<float>(s.cell.y_min) - 0.5f;
  const float bin = static_cast<float>(side / g);
  const Eigen::Vector2f centre(x0 + 0.5f * static_cast<float>(side),
                               y0 + 0.5f * static_cast<float>(side));
  for (int t = s.point_begin; t < s.point_end; ++t) {
    const int p = r.points[t];
    const Eigen::Vector2f& uv = data_.pixels[p];
    const int bx = std::clamp(static_cast<int>((uv.x() - x0) / bin), 0, g - 1);
    const int by = std::clamp(static_cast<int>((uv.y() - y0) / bin), 0, g - 1);
    const Eigen::Vector2f cp(x0 + (bx + 0.5f) * bin, y0 + (by + 0.5f) * bin);
    const float d2 = (uv - cp).squaredNorm();
    const int k = by * g + bx;
    if (d2 < best[k]) {
      best[k] = d2;
      ctrl[k] = p;
    }
    const float dc = (uv - centre).squaredNorm();
    if (dc < best_centre) {
      best_centre = dc;
      c.centre_point = p;
    }
  }
}

double Scorer::PairContinuity(const SubRegionlet& a, const CellStats& ca,
                              const SubRegionlet& b,
                              const CellStats& cb) const {
  const int g = o_.control_grid;
  const bool horizontal = a.grid_y == b.grid_y;
  const bool a_first = horizontal ? a.grid_x < b.grid_x : a.grid_y < b.grid_y;
  // The line of control points (column or row) of `c` nearest the other cell
  // that holds any.
  auto facing = [&](const CellStats& c, bool towards_high, int* pts) {
    const int* ctrl = ctrl_.data() + c.ctrl;
    int n = 0;
    for (int step = 0; step < g && n == 0; ++step) {
      const int line = towards_high ? g - 1 - step : step;
      for (int t = 0; t < g; ++t) {
        const int k = horizontal ? t * g + line : line * g + t;
        if (ctrl[k] >= 0) pts[n++] = ctrl[k];
      }
    }
    return n;
  };
  int fa[16], fb[16];
  const int na = facing(ca, a_first, fa), nb = facing(cb, !a_first, fb);
  if (na == 0 || nb == 0) return 1.0;
  // Each facing point's gap to the nearest point of the other line, summed
  // over both lines (a's points first). Gap is symmetric, so each gap is
  // computed once: row minima are a's nearest gaps, column minima b's.
  double col_best[16];
  std::fill(col_best, col_best + nb, std::numeric_limits<double>::infinity());
  double total = 0.0;
  for (int i = 0; i < na; ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < nb; ++j) {
      const double gap = Gap(fa[i], fb[j]);
      best = std::min(best, gap);
      col_best[j] = std::min(col_best[j], gap);
    }
    total += best;
  }
  for (int j = 0; j < nb; ++j) total += col_best[j];
  const int m = na + nb;
  return Normalise(total / m, 0.5 * (ca.mean_z + cb.mean_z));
}

RegionletScore Scorer::Score(const Regionlet& r) {
  RegionletScore out;
  const int nsub = static_cast<int>(r.subregionlets.size());
  cells_.assign(nsub, CellStats{});
  std::vector<CellStats>& cells = cells_;
  ctrl_.clear();
  hist_bins_.clear();
  hist_counts_.clear();
  uint8_t* mask = mask_.data() + width_ + 1;
  for (int32_t p : r.pixels) mask[p] = 1;
  // Pixel edges of p on the region's border (x and y without an integer
  // division).
  const ExactQuotient row_of(width_);
  auto perimeter_of = [&](int32_t p) __attribute__((always_inline)) {
    const int y = row_of(p);
    const int x = p - y * width_;
    int n = 0;
    n += (x == 0 || !mask[p - 1]);
    n += (x + 1 == width_ || !mask[p + 1]);
    n += (y == 0 || !mask[p - width_]);
    n += (y + 1 == height_ || !mask[p + width_]);
    return n;
  };
  // The same for a pixel not on the image border (no bounds to test).
  auto inner_perimeter_of = [&](int32_t p) __attribute__((always_inline)) {
    return 4 -
           (mask[p - 1] + mask[p + 1] + mask[p - width_] + mask[p + width_]);
  };
  // One pass over the pixels and points: each cell's perimeter edges, colour
  // bins and moments, which (sharing the regionlet's origin) add up to the
  // regionlet's; pixels and points of dropped cells come last.
  int perimeter = 0;
  Moments all;
  PixelMoments all_pix;
  if (!r.points.empty()) all.SetOrigin(data_.cloud.points[r.points[0]]);
  int pixel_tail = 0, point_tail = 0;
  for (int i = 0; i < nsub; ++i) {
    const SubRegionlet& s = r.subregionlets[i];
    CellStats& c = cells[i];
    // Colour bins counted into two interleaved histograms (runs of equal
    // bins would otherwise chain every increment on the previous store).
    // Cells off the image border (their pixels lie in their square) skip the
    // border tests.
    const bool inner = s.cell.x_min >= 1 && s.cell.x_max <= width_ - 2 &&
                       s.cell.y_min >= 1 && s.cell.y_max <= height_ - 2;
    int t = s.pixel_begin;
    if (inner) {
      for (; t + 1 < s.pixel_end; t += 2) {
        const int32_t p = r.pixels[t], q = r.pixels[t + 1];
        ++even_[bins_[p]];
        ++odd_[bins_[q]];
        c.perimeter += inner_perimeter_of(p) + inner_perimeter_of(q);
      }
    } else {
      for (; t + 1 < s.pixel_end; t += 2) {
        const int32_t p = r.pixels[t], q = r.pixels[t + 1];
        ++even_[bins_[p]];
        ++odd_[bins_[q]];
        c.perimeter += perimeter_of(p) + perimeter_of(q);
      }
    }
    if (t < s.pixel_end) {
      ++even_[bins_[r.pixels[t]]];
      c.perimeter += perimeter_of(r.pixels[t]);
    }
    TakeHistogram(c);
    perimeter += c.perimeter;
    pixel_tail = std::max(pixel_tail, s.pixel_end);
    point_tail = std::max(point_tail, s.point_end);
    c.area = s.pixel_count();
    c.moments.origin = all.origin;  // shared, so that the cells' sums add up
    c.moments.has_origin = true;
    for (int t = s.point_begin; t < s.point_end; ++t) {
      const int q = r.points[t];
      c.moments.Add(data_.cloud.points[q]);
      c.pix.Add(data_.pixels[q].x(), data_.pixels[q].y());
    }
    all.Merge(c.moments);
    all_pix.Merge(c.pix);
    c.pca = PcaOf(c.moments);
    c.mean_z = std::max(1e-3, c.pca.mean.z());
    ControlPoints(r, s, c);
    // Self-continuity (Eq. 5) over the 4-connected control grid.
    const int g = o_.control_grid;
    const int* ctrl = ctrl_.data() + c.ctrl;
    double worst = 0.0;
    for (int by = 0; by < g; ++by) {
      for (int bx = 0; bx < g; ++bx) {
        const int a = ctrl[by * g + bx];
        if (a < 0) continue;
        if (bx + 1 < g && ctrl[by * g + bx + 1] >= 0)
          worst = std::max(worst, Gap(a, ctrl[by * g + bx + 1]));
        if (by + 1 < g && ctrl[(by + 1) * g + bx] >= 0)
          worst = std::max(worst, Gap(a, ctrl[(by + 1) * g + bx]));
      }
    }
    c.self_continuity = Normalise(worst, c.mean_z);
    c.verticality = Verticality(c.pca, c.pix, c.mean_z);
    c.compactness = Compactness(c.area, c.perimeter);
    const double v[3] = {c.self_continuity, c.verticality, c.compactness};
    c.log_phi = LogMean(v, cell_w_.data(), 3);
  }
  for (size_t t = pixel_tail; t < r.pixels.size(); ++t)
    perimeter += perimeter_of(r.pixels[t]);
  for (size_t t = point_tail; t < r.points.size(); ++t) {
    const int q = r.points[t];
    all.Add(data_.cloud.points[q]);
    all_pix.Add(data_.pixels[q].x(), data_.pixels[q].y());
  }
  for (int32_t p : r.pixels) mask[p] = 0;
  const Pca pca = PcaOf(all);
  const double mean_z = std::max(1e-3, pca.mean.z());

  // Regionlet-level self-continuity: the sub-regionlet centres, connected like
  // the sub-regionlets.
  double worst = 0.0;
  for (int i = 0; i < nsub; ++i) {
    for (int j : r.subregionlets[i].neighbors) {
      if (j <= i || cells[i].centre_point < 0 || cells[j].centre_point < 0)
        continue;
      worst =
          std::max(worst, Gap(cells[i].centre_point, cells[j].centre_point));
    }
  }
  const double npix_image = static_cast<double>(width_) * height_;
  const double appearance =
      std::log(std::max<double>(2.0, r.pixels.size())) / std::log(npix_image);
  double shape = 1.0;
  const double extent =
      4.0 * std::sqrt(pca.eig(0));  // +-2 sigma along the main axis, metres
  auto halving = [](double value, double lo, double hi) {
    if (value <= 0.0) return 0.0;
    if (value < lo) return value / lo;
    if (value > hi) return hi / value;
    return 1.0;
  };
  switch (o_.shape_model) {
    case kShapePlanar:
      shape = pca.ok ? Normalise(std::sqrt(pca.eig(2)), mean_z) : 0.0;
      break;
    case kShapeSize:
      shape = halving(extent, o_.size_min_m, o_.size_max_m);
      break;
    case kShapeScale: {
      const double target = o_.scale_extent_per_depth * mean_z;
      shape = halving(extent, target, target);
      break;
    }
    default:
      break;
  }
  const double self_continuity = Normalise(worst, mean_z);
  const double verticality = Verticality(pca, all_pix, mean_z);
  const double compactness =
      Compactness(static_cast<int>(r.pixels.size()), perimeter);
  const double rv[5] = {appearance, shape, self_continuity, verticality,
                        compactness};
  const double log_phi_r = LogMean(rv, regionlet_w_.data(), 5);

  // Pairwise terms (Eq. 6) on neighbouring sub-regionlets, each unordered pair
  // evaluated once.
  pair_log_sum_.assign(nsub, 0.0);
  pair_count_.assign(nsub, 0);
  std::vector<double>& pair_log_sum = pair_log_sum_;
  std::vector<int>& pair_count = pair_count_;
  double sums[6] = {0, 0, 0, 0, 0, 0};
  int npairs = 0;
  for (int i = 0; i < nsub; ++i) {
    ScatterHistogram(cells[i], false);
    for (int j : r.subregionlets[i].neighbors) {
      if (j <= i) continue;
      const CellStats& a = cells[i];
      const CellStats& b = cells[j];
      const double z = 0.5 * (a.mean_z + b.mean_z);
      const double pc =
          PairContinuity(r.subregionlets[i], a, r.subregionlets[j], b);
      double cv = 1.0, proj = 1.0, align = 1.0, surf = 1.0;
      if (a.pca.ok && b.pca.ok) {
        const double cosa =
            std::clamp(a.pca.normal.dot(b.pca.normal), -1.0, 1.0);
        const double sina = std::sqrt(1.0 - cosa * cosa);
        const bool convex =
            (a.pca.normal - b.pca.normal).dot(a.pca.mean - b.pca.mean) > 0.0;
        if (o_.concavity_mode == 0) {
          cv = 0.5 * (1.0 + (convex ? sina : -sina));
        } else {
          cv = convex ? 1.0 : 1.0 - sina;
        }
        const Eigen::Vector3d dmu = a.pca.mean - b.pca.mean;
        // RMS distance of one cell's points to the other's plane (Eq. 8-9 with
        // the mean of squared errors).
        auto rms = [](const Pca& from, const Pca& plane,
                      const Eigen::Vector3d& offset) {
          const Eigen::Vector3d& n = plane.normal;
          return std::sqrt(
              std::max(0.0, n.dot(from.cov * n) + std::pow(n.dot(offset), 2)));
        };
        proj = Normalise(
            std::min(rms(a.pca, b.pca, dmu), rms(b.pca, a.pca, -dmu)), z);
        align = Normalise(std::min(std::abs(b.pca.normal.dot(dmu)),
                                   std::abs(a.pca.normal.dot(dmu))),
                          z);
        surf = 1.0 - (a.pca.lps - b.pca.lps).norm() / std::sqrt(2.0);
        if (convex && o_.convex_continuation == 1) proj = align = surf = 1.0;
      }
      double inter = 0.0;
      if (a.area > 0 && b.area > 0) inter = HistogramIntersection(a, b);
      const double values[6] = {pc, cv, proj, align, inter, surf};
      for (int k = 0; k < 6; ++k) sums[k] += values[k];
      const double lp = LogMean(values, pair_w_.data(), 6);
      ++npairs;
      pair_log_sum[i] += lp;
      pair_log_sum[j] += lp;
      ++pair_count[i];
      ++pair_count[j];
    }
    ScatterHistogram(cells[i], true);
  }
  // Eq. 2-3 in log space.
  double children = 0.0;
  double sub_sums[3] = {0, 0, 0};
  for (int i = 0; i < nsub; ++i) {
    sub_sums[0] += cells[i].self_continuity;
    sub_sums[1] += cells[i].verticality;
    sub_sums[2] += cells[i].compactness;
    if (o_.combine_mode == kCombineProduct) {
      children += cells[i].log_phi + pair_log_sum[i];
    } else {
      children += cells[i].log_phi +
                  (pair_count[i] > 0 ? pair_log_sum[i] / pair_count[i] : 0.0);
    }
  }
  if (nsub == 0) {
    children = std::log(o_.min_feature);
  } else if (o_.combine_mode == kCombineMean) {
    children /= nsub;
  }
  out.log_score =
      log_phi_r + children +
      o_.appearance_log_weight *
          std::log(std::max<double>(1.0, r.pixels.size()) / npix_image);

  const double inv_sub = nsub > 0 ? 1.0 / nsub : 0.0,
               inv_pairs = npairs > 0 ? 1.0 / npairs : 0.0;
  // The 3D features only where there is range data (absent, not 0, without).
  const bool r3 = data_.has_range;
  out.features.reserve(18);
  for (const auto& [name, value, is_3d] :
       std::initializer_list<std::tuple<const char*, double, bool>>{
           {"appearance", appearance, false},
           {"shape", shape, true},
           {"self_continuity", self_continuity, true},
           {"verticality", verticality, true},
           {"compactness", compactness, false},
           {"sub_self_continuity", sub_sums[0] * inv_sub, true},
           {"sub_verticality", sub_sums[1] * inv_sub, true},
           {"sub_compactness", sub_sums[2] * inv_sub, false},
           {"pair_continuity", sums[0] * inv_pairs, true},
           {"concavity", sums[1] * inv_pairs, true},
           {"projection", sums[2] * inv_pairs, true},
           {"alignment", sums[3] * inv_pairs, true},
           {"color_histogram", sums[4] * inv_pairs, false},
           {"surface_compatibility", sums[5] * inv_pairs, true},
           {"log_phi_regionlet", log_phi_r, false},
           {"log_children", children, false},
           {"subregionlets", static_cast<double>(nsub), false},
           {"pairs", static_cast<double>(npairs), false}}) {
    if ((r3 || !is_3d) &&
        (data_.has_color || std::string_view(name) != "color_histogram"))
      out.features.push_back({name, value});
  }

  // Centroid and PCA box of its points.
  out.centroid = pca.mean.cast<float>();
  out.plane_normal = pca.normal.cast<float>();
  out.plane_rms_m = static_cast<float>(std::sqrt(pca.eig(2)));
  if (!r.points.empty()) {
    Eigen::Matrix3d axes = pca.axes;
    if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);
    // In float, with scalar dot products (millimetre precision is plenty for
    // a box, and the double matrix product cost a tenth of the scoring).
    const Eigen::Vector3f a0 = axes.col(0).cast<float>(),
                          a1 = axes.col(1).cast<float>(),
                          a2 = axes.col(2).cast<float>();
    const Eigen::Vector3f mean = pca.mean.cast<float>();
    float lo0 = std::numeric_limits<float>::infinity(), lo1 = lo0, lo2 = lo0;
    float hi0 = -lo0, hi1 = -lo0, hi2 = -lo0;
    for (int32_t q : r.points) {
      const Eigen::Vector3f d = data_.cloud.points[q] - mean;
      const float v0 = a0.dot(d), v1 = a1.dot(d), v2 = a2.dot(d);
      lo0 = std::min(lo0, v0), hi0 = std::max(hi0, v0);
      lo1 = std::min(lo1, v1), hi1 = std::max(hi1, v1);
      lo2 = std::min(lo2, v2), hi2 = std::max(hi2, v2);
    }
    const Eigen::Vector3d lo(lo0, lo1, lo2), hi(hi0, hi1, hi2);
    out.box3d.axes = axes.cast<float>();
    out.box3d.extent = (hi - lo).cast<float>();
    out.box3d.center = (pca.mean + axes * (0.5 * (lo + hi))).cast<float>();
  }
  return out;
}

// kInvalidArgument when regionlet `i` does not belong to `data` (a pixel or
// point index out of range, sub-regionlet ranges out of bounds).
absl::Status CheckRegionlet(const FrameData& data, const Regionlet& r,
                            size_t i) {
  const int32_t limit = static_cast<int32_t>(data.image_size.area());
  // Branch-free so that it vectorises (every pixel of every hypothesis).
  int bad = 0;
  for (int32_t p : r.pixels) bad |= (p < 0) | (p >= limit);
  if (bad) {
    return absl::InvalidArgumentError(
        absl::StrCat("regionlets[", i, "]: a pixel is outside the image"));
  }
  for (int32_t q : r.points) {
    if (q < 0 || static_cast<size_t>(q) >= data.cloud.size() ||
        data.pixel_of_point[q] < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "regionlets[", i, "]: point ", q, " is not a visible point"));
    }
  }
  for (const SubRegionlet& s : r.subregionlets) {
    if (s.pixel_begin < 0 || s.pixel_end > static_cast<int>(r.pixels.size()) ||
        s.point_begin < 0 || s.point_end > static_cast<int>(r.points.size()) ||
        r.cell_size_px <= 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "regionlets[", i, "]: sub-regionlet ranges out of bounds"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Validate(const NoiseModel& noise) {
  if (!(noise.noise_at_1m_m > 0.0) || !std::isfinite(noise.noise_at_1m_m)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "noise_at_1m_m: must be finite and > 0, got ", noise.noise_at_1m_m));
  }
  if (!(noise.noise_depth_exponent >= 0.0 &&
        noise.noise_depth_exponent <= 3.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("noise_depth_exponent: must be in [0, 3], got ",
                     noise.noise_depth_exponent));
  }
  return absl::OkStatus();
}

absl::Status Validate(const ScoringOptions& o) {
  const std::pair<const char*, double> weights[] = {
      {"w_appearance", o.w_appearance},
      {"w_shape", o.w_shape},
      {"w_self_continuity", o.w_self_continuity},
      {"w_verticality", o.w_verticality},
      {"w_compactness", o.w_compactness},
      {"w_pair_continuity", o.w_pair_continuity},
      {"w_concavity", o.w_concavity},
      {"w_projection", o.w_projection},
      {"w_alignment", o.w_alignment},
      {"w_color", o.w_color},
      {"w_surface", o.w_surface}};
  for (const auto& [name, w] : weights) {
    if (!(w >= 0.0) || !std::isfinite(w)) {
      return absl::InvalidArgumentError(absl::StrCat(
          name, ": feature weight must be finite and >= 0, got ", w));
    }
  }
  if (o.w_self_continuity + o.w_verticality + o.w_compactness <= 0.0) {
    return absl::InvalidArgumentError(
        "w_self_continuity: the sub-regionlet unary weights "
        "(w_self_continuity, w_verticality, w_compactness) "
        "must not all be 0");
  }
  if (o.w_pair_continuity + o.w_concavity + o.w_projection + o.w_alignment +
          o.w_color + o.w_surface <=
      0.0) {
    return absl::InvalidArgumentError(
        "w_pair_continuity: the pairwise weights must not all be 0");
  }
  if (o.shape_model < kShapeNone || o.shape_model > kShapeScale) {
    return absl::InvalidArgumentError(
        absl::StrCat("shape_model: must be 0 (none), 1 (planar), 2 (size) or 3 "
                     "(scale), got ",
                     o.shape_model));
  }
  if (!(o.size_min_m > 0.0) || !(o.size_max_m >= o.size_min_m) ||
      !std::isfinite(o.size_max_m)) {
    return absl::InvalidArgumentError(
        "size_min_m: needs 0 < size_min_m <= size_max_m (finite)");
  }
  if (!(o.scale_extent_per_depth > 0.0) ||
      !std::isfinite(o.scale_extent_per_depth)) {
    return absl::InvalidArgumentError(
        "scale_extent_per_depth: must be finite and > 0");
  }
  if (absl::Status s = Validate(o.noise); !s.ok()) return s;
  if (o.concavity_mode != 0 && o.concavity_mode != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("concavity_mode: must be 0 or 1, got ", o.concavity_mode));
  }
  if (o.convex_continuation != 0 && o.convex_continuation != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "convex_continuation: must be 0 or 1, got ", o.convex_continuation));
  }
  if (o.feature_mean != 0 && o.feature_mean != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "feature_mean: must be 0 (arithmetic) or 1 (geometric), got ",
        o.feature_mean));
  }
  if (o.combine_mode != kCombineProduct && o.combine_mode != kCombineMean) {
    return absl::InvalidArgumentError(absl::StrCat(
        "combine_mode: must be 0 (product) or 1 (mean), got ", o.combine_mode));
  }
  if (!(o.appearance_log_weight >= 0.0 && o.appearance_log_weight <= 100.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("appearance_log_weight: must be in [0, 100], got ",
                     o.appearance_log_weight));
  }
  if (!(o.min_feature > 0.0 && o.min_feature < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_feature: must be in (0, 1), got ", o.min_feature));
  }
  if (o.control_grid < 2 || o.control_grid > 16) {
    return absl::InvalidArgumentError(
        absl::StrCat("control_grid: must be in [2, 16], got ", o.control_grid));
  }
  if (o.num_threads < 0)
    return absl::InvalidArgumentError("num_threads: must be >= 0");
  return absl::OkStatus();
}

absl::StatusOr<std::vector<RegionletScore>> ScoreRegionlets(
    const FrameData& data, const std::vector<Regionlet>& regionlets,
    const ScoringOptions& o) {
  if (absl::Status s = Validate(o); !s.ok()) return s;
  const int64_t npix = static_cast<int64_t>(data.image_size.area());
  if (data.rgb.type() != CV_8UC3 || data.rgb.size() != data.image_size ||
      data.pixels.size() != data.cloud.size() ||
      data.pixel_of_point.size() != data.cloud.size() ||
      !(data.focal_px > 0.0)) {
    return absl::InvalidArgumentError(
        "data: frame data is inconsistent; build it with PrepareFrame");
  }
  std::vector<uint16_t> bins(npix);
  const int rows = data.rgb.rows, cols = data.rgb.cols;
  constexpr int kRowBlock = 60;
  segmentation::ParallelFor(
      (rows + kRowBlock - 1) / kRowBlock, o.num_threads, [&](int b) {
        for (int y = b * kRowBlock; y < std::min(rows, (b + 1) * kRowBlock);
             ++y) {
          const uint8_t* row = data.rgb.ptr<uint8_t>(y);
          uint16_t* out = bins.data() + static_cast<size_t>(y) * cols;
          for (int x = 0; x < cols; ++x) {
            out[x] = static_cast<uint16_t>(((row[3 * x] >> 5) << 6) |
                                           ((row[3 * x + 1] >> 5) << 3) |
                                           (row[3 * x + 2] >> 5));
          }
        }
      });
  // Each regionlet is checked by the worker that scores it (its lists are
  // then in cache); the error reported is the lowest-index one, as a check of
  // all regionlets first would give.
  std::vector<RegionletScore> out(regionlets.size());
  std::vector<absl::Status> checks(regionlets.size());
  const int n = static_cast<int>(regionlets.size());
  const int threads =
      std::min(segmentation::ResolveThreadCount(o.num_threads), std::max(1, n));
  std::atomic<int> next{0};
  const CancelToken* token = CurrentCancelToken();
  auto worker = [&]() {
    const ScopedCancel scope(token);
    Scorer scorer(data, o, bins);
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
      // A cancelled analysis stops taking regionlets; the check below
      // reports it.
      if (CancelRequested()) break;
      checks[i] = CheckRegionlet(data, regionlets[i], i);
      if (checks[i].ok()) out[i] = scorer.Score(regionlets[i]);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  DISCERN_RETURN_IF_ERROR(CheckCancel("scoring"));
  for (const absl::Status& st : checks)
    if (!st.ok()) return st;
  return out;
}

}  // namespace discern::scoring
