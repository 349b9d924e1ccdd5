#include "core/regionlets/build_regionlets.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/segmentation/parallel.h"

namespace discern::regionlets {
namespace {

using segmentation::ParallelFor;

// The regionlets of one segmentation; neighbours index this segmentation's
// output.
std::vector<Regionlet> FromSegmentation(const FrameData& data,
                                        const SegmentationInput& in,
                                        int seg_index,
                                        const RegionletOptions& o) {
  const segmentation::Segmentation& seg = *in.segmentation;
  const int width = data.image_size.width, height = data.image_size.height;
  const int npix = width * height, nseg = seg.num_segments;
  // Label of each pixel in this segmentation.
  std::vector<int32_t> pixel_label;
  const int32_t* owner = data.owner.ptr<int32_t>(0);
  if (in.modality == Modality::kImage) {
    pixel_label = seg.labels;
  } else {
    pixel_label.assign(npix, -1);
    for (int i = 0; i < npix; ++i) {
      if (owner[i] >= 0) pixel_label[i] = seg.labels[owner[i]];
    }
  }
  std::vector<int> pix_count(nseg, 0), pt_count(nseg, 0);
  for (int i = 0; i < npix; ++i) {
    if (pixel_label[i] >= 0) ++pix_count[pixel_label[i]];
  }
  auto point_label = [&](size_t p) -> int32_t {
    const int32_t pix = data.pixel_of_point[p];
    if (pix < 0) return -1;
    return in.modality == Modality::kImage ? pixel_label[pix] : seg.labels[p];
  };
  const size_t npts = data.cloud.size();
  for (size_t p = 0; p < npts; ++p) {
    const int32_t l = point_label(p);
    if (l >= 0) ++pt_count[l];
  }
  std::vector<int> local(nseg, -1);
  std::vector<Regionlet> out;
  for (int l = 0; l < nseg; ++l) {
    if (pix_count[l] < o.min_pixels || pt_count[l] < o.min_points) continue;
    local[l] = static_cast<int>(out.size());
    Regionlet r;
    r.modality = in.modality;
    r.threshold_k = seg.k;
    r.segmentation = seg_index;
    r.segment = l;
    r.pixels.reserve(pix_count[l]);
    r.points.reserve(pt_count[l]);
    r.box = {width, height, -1, -1};
    out.push_back(std::move(r));
  }
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int i = y * width + x;
      const int32_t l = pixel_label[i];
      if (l < 0 || local[l] < 0) continue;
      Regionlet& r = out[local[l]];
      r.pixels.push_back(i);
      r.box.x_min = std::min(r.box.x_min, x);
      r.box.x_max = std::max(r.box.x_max, x);
      r.box.y_min = std::min(r.box.y_min, y);
      r.box.y_max = std::max(r.box.y_max, y);
    }
  }
  for (size_t p = 0; p < npts; ++p) {
    const int32_t l = point_label(p);
    if (l >= 0 && local[l] >= 0)
      out[local[l]].points.push_back(static_cast<int32_t>(p));
  }
  // Adjacency: kept segments meeting across a 4-neighbour pixel edge.
  // Runs of boundary pixels repeat the same pair, so a pair equal to the last
  // one pushed is skipped before the sort.
  std::vector<uint64_t> pairs;
  uint64_t last = ~uint64_t{0};
  auto add_pair = [&](int32_t a, int32_t b) {
    if (a == b || a < 0 || b < 0) return;
    const int la = local[a], lb = local[b];
    if (la < 0 || lb < 0) return;
    const uint64_t key = (static_cast<uint64_t>(std::min(la, lb)) << 32) |
                         static_cast<uint32_t>(std::max(la, lb));
    if (key == last) return;
    last = key;
    pairs.push_back(key);
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int i = y * width + x;
      if (x + 1 < width) add_pair(pixel_label[i], pixel_label[i + 1]);
      if (y + 1 < height) add_pair(pixel_label[i], pixel_label[i + width]);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  for (uint64_t pr : pairs) {
    const int a = static_cast<int>(pr >> 32),
              b = static_cast<int>(pr & 0xffffffffu);
    out[a].neighbors.push_back(b);
    out[b].neighbors.push_back(a);
  }
  return out;
}

// Groups a regionlet's pixels and points by grid cell and keeps the cells that
// pass the fill rules.
void BuildSubRegionlets(const FrameData& data, const RegionletOptions& o,
                        Regionlet& r) {
  const int width = data.image_size.width, height = data.image_size.height;
  const int side =
      std::max(1, static_cast<int>(std::lround(static_cast<double>(height) /
                                               o.subregionlet_divisor)));
  r.cell_size_px = side;
  const int gx = (r.box.width() + side - 1) / side,
            gy = (r.box.height() + side - 1) / side;
  const int ncell = gx * gy;
  auto cell_of_pixel = [&](int32_t pix) {
    const int x = pix % width, y = pix / width;
    return ((y - r.box.y_min) / side) * gx + (x - r.box.x_min) / side;
  };
  std::vector<int> npix(ncell, 0), npts(ncell, 0);
  for (int32_t pix : r.pixels) ++npix[cell_of_pixel(pix)];
  // A point belongs to the cell its visible pixel falls in; points projecting
  // outside the box are left out.
  std::vector<int> point_cell(r.points.size(), -1);
  for (size_t t = 0; t < r.points.size(); ++t) {
    const int32_t pix = data.pixel_of_point[r.points[t]];
    const int x = pix % width, y = pix / width;
    if (x < r.box.x_min || x > r.box.x_max || y < r.box.y_min ||
        y > r.box.y_max)
      continue;
    point_cell[t] = cell_of_pixel(pix);
    ++npts[point_cell[t]];
  }
  std::vector<int> kept(ncell, -1);
  r.subregionlets.clear();
  for (int c = 0; c < ncell; ++c) {
    const int cx = c % gx, cy = c / gx;
    PixelBox cell{r.box.x_min + cx * side, r.box.y_min + cy * side,
                  std::min(width - 1, r.box.x_min + (cx + 1) * side - 1),
                  std::min(height - 1, r.box.y_min + (cy + 1) * side - 1)};
    if (npix[c] < o.min_cell_fill * static_cast<float>(side * side) ||
        npix[c] == 0 || npts[c] < o.min_cell_points) {
      continue;
    }
    kept[c] = static_cast<int>(r.subregionlets.size());
    SubRegionlet s;
    s.grid_x = cx;
    s.grid_y = cy;
    s.cell = cell;
    r.subregionlets.push_back(s);
  }
  // Stable grouping: offsets of kept cells in order, then everything else.
  const int nk = static_cast<int>(r.subregionlets.size());
  std::vector<int> pix_off(nk + 1, 0), pt_off(nk + 1, 0);
  for (int c = 0; c < ncell; ++c) {
    if (kept[c] < 0) continue;
    pix_off[kept[c] + 1] = npix[c];
    pt_off[kept[c] + 1] = npts[c];
  }
  for (int k = 0; k < nk; ++k) {
    pix_off[k + 1] += pix_off[k];
    pt_off[k + 1] += pt_off[k];
  }
  for (int k = 0; k < nk; ++k) {
    r.subregionlets[k].pixel_begin = pix_off[k];
    r.subregionlets[k].pixel_end = pix_off[k + 1];
    r.subregionlets[k].point_begin = pt_off[k];
    r.subregionlets[k].point_end = pt_off[k + 1];
  }
  std::vector<int32_t> pixels(r.pixels.size()), points(r.points.size());
  int rest_pix = pix_off[nk], rest_pt = pt_off[nk];
  std::vector<int> wp(pix_off.begin(), pix_off.end() - 1),
      wq(pt_off.begin(), pt_off.end() - 1);
  for (int32_t pix : r.pixels) {
    const int k = kept[cell_of_pixel(pix)];
    pixels[k >= 0 ? wp[k]++ : rest_pix++] = pix;
  }
  for (size_t t = 0; t < r.points.size(); ++t) {
    const int k = point_cell[t] >= 0 ? kept[point_cell[t]] : -1;
    points[k >= 0 ? wq[k]++ : rest_pt++] = r.points[t];
  }
  r.pixels = std::move(pixels);
  r.points = std::move(points);
  for (int c = 0; c < ncell; ++c) {
    if (kept[c] < 0) continue;
    const int cx = c % gx, cy = c / gx;
    SubRegionlet& s = r.subregionlets[kept[c]];
    if (cx > 0 && kept[c - 1] >= 0) s.neighbors.push_back(kept[c - 1]);
    if (cx + 1 < gx && kept[c + 1] >= 0) s.neighbors.push_back(kept[c + 1]);
    if (cy > 0 && kept[c - gx] >= 0) s.neighbors.push_back(kept[c - gx]);
    if (cy + 1 < gy && kept[c + gx] >= 0) s.neighbors.push_back(kept[c + gx]);
  }
}

bool BoxesOverlap(const PixelBox& a, const PixelBox& b) {
  return a.x_min <= b.x_max && b.x_min <= a.x_max && a.y_min <= b.y_max &&
         b.y_min <= a.y_max;
}

}  // namespace

absl::Status Validate(const RegionletOptions& o) {
  if (o.min_pixels < 1)
    return absl::InvalidArgumentError(
        absl::StrCat("min_pixels: must be >= 1, got ", o.min_pixels));
  if (o.min_points < 0)
    return absl::InvalidArgumentError(
        absl::StrCat("min_points: must be >= 0, got ", o.min_points));
  if (o.subregionlet_divisor < 1 || o.subregionlet_divisor > 1000) {
    return absl::InvalidArgumentError(
        absl::StrCat("subregionlet_divisor: must be in [1, 1000], got ",
                     o.subregionlet_divisor));
  }
  if (!(o.min_cell_fill >= 0.0f && o.min_cell_fill <= 1.0f)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "min_cell_fill: must be in [0, 1], got ", o.min_cell_fill));
  }
  if (o.min_cell_points < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_cell_points: must be >= 0, got ", o.min_cell_points));
  }
  if (!(o.merge_iou > 0.0 && o.merge_iou <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("merge_iou: must be in (0, 1], got ", o.merge_iou));
  }
  if (o.num_threads < 0)
    return absl::InvalidArgumentError(
        absl::StrCat("num_threads: must be >= 0, got ", o.num_threads));
  return absl::OkStatus();
}

double MaskIoU(const Regionlet& a, const Regionlet& b, cv::Mat& scratch) {
  uint8_t* m = scratch.ptr<uint8_t>(0);
  for (int32_t p : a.pixels) m[p] = 1;
  size_t inter = 0;
  for (int32_t p : b.pixels) inter += m[p];
  for (int32_t p : a.pixels) m[p] = 0;
  const double uni =
      static_cast<double>(a.pixels.size() + b.pixels.size() - inter);
  return uni > 0.0 ? static_cast<double>(inter) / uni : 0.0;
}

absl::StatusOr<std::vector<Regionlet>> BuildRegionlets(
    const FrameData& data, const std::vector<SegmentationInput>& inputs,
    const RegionletOptions& o) {
  if (absl::Status s = Validate(o); !s.ok()) return s;
  const size_t npix = static_cast<size_t>(data.image_size.area());
  if (data.owner.type() != CV_32SC1 || data.owner.total() != npix ||
      data.pixel_of_point.size() != data.cloud.size()) {
    return absl::InvalidArgumentError(
        "data: frame data is inconsistent; build it with PrepareFrame");
  }
  for (size_t i = 0; i < inputs.size(); ++i) {
    const SegmentationInput& in = inputs[i];
    if (in.segmentation == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: segmentation is null"));
    }
    const size_t want =
        in.modality == Modality::kImage ? npix : data.cloud.size();
    if (in.modality != Modality::kImage && in.modality != Modality::kRange) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: modality must be kImage or kRange"));
    }
    if (in.segmentation->labels.size() != want) {
      return absl::InvalidArgumentError(absl::StrCat(
          "inputs[", i, "]: ", in.segmentation->labels.size(),
          " labels, expected ", want,
          in.modality == Modality::kImage ? " (pixels)" : " (points)"));
    }
    for (int32_t l : in.segmentation->labels) {
      if (l < -1 || l >= in.segmentation->num_segments) {
        return absl::InvalidArgumentError(
            absl::StrCat("inputs[", i, "]: label ", l, " outside -1..",
                         in.segmentation->num_segments - 1));
      }
    }
  }
  std::vector<std::vector<Regionlet>> per(inputs.size());
  ParallelFor(static_cast<int>(inputs.size()), o.num_threads,
              [&](int i) { per[i] = FromSegmentation(data, inputs[i], i, o); });
  std::vector<Regionlet> all;
  for (auto& v : per) {
    const int base = static_cast<int>(all.size());
    for (Regionlet& r : v) {
      for (int& nb : r.neighbors) nb += base;
      all.push_back(std::move(r));
    }
  }
  per.clear();

  // Duplicate merging, in input order: each hypothesis is compared with the
  // earlier representatives that could reach the IoU (size ratio >= merge_iou,
  // overlapping boxes). Candidate tests run in parallel per hypothesis against
  // all earlier hypotheses; the sequential pass then follows representatives,
  // so the outcome does not depend on the thread count.
  const int n = static_cast<int>(all.size());
  std::vector<std::vector<int>> dup_of(
      n);  // earlier hypotheses j < i with IoU(i, j) > merge_iou
  const int threads = segmentation::ResolveThreadCount(o.num_threads);
  std::vector<cv::Mat> scratch(threads);
  for (auto& m : scratch) m = cv::Mat::zeros(data.image_size, CV_8UC1);
  std::atomic<int> next{0};
  auto worker = [&](int t) {
    for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) {
      const double si = static_cast<double>(all[i].pixels.size());
      for (int j = 0; j < i; ++j) {
        const double sj = static_cast<double>(all[j].pixels.size());
        if (std::min(si, sj) < o.merge_iou * std::max(si, sj)) continue;
        if (!BoxesOverlap(all[i].box, all[j].box)) continue;
        if (MaskIoU(all[i], all[j], scratch[t]) > o.merge_iou)
          dup_of[i].push_back(j);
      }
    }
  };
  {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
    worker(0);
    for (auto& th : pool) th.join();
  }
  std::vector<int> rep(n, -1);
  for (int i = 0; i < n; ++i) {
    rep[i] = i;
    for (int j : dup_of[i]) {
      if (rep[j] == j) {  // the first earlier representative it duplicates
        rep[i] = j;
        break;
      }
    }
  }
  std::vector<int> new_index(n, -1);
  std::vector<Regionlet> kept;
  for (int i = 0; i < n; ++i) {
    if (rep[i] != i) continue;
    new_index[i] = static_cast<int>(kept.size());
    kept.push_back(std::move(all[i]));
  }
  for (int i = 0; i < n; ++i) {
    if (rep[i] == i) continue;
    Regionlet& r = kept[new_index[rep[i]]];
    ++r.merged_count;
    if (all[i].modality != r.modality) r.modality = Modality::kMerged;
  }
  for (Regionlet& r : kept) {
    std::vector<int> nb;
    for (int j : r.neighbors) {
      const int m = new_index[rep[j]];
      if (m >= 0) nb.push_back(m);
    }
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    r.neighbors = std::move(nb);
  }
  // Self-neighbours can appear when a neighbour merged into the regionlet
  // itself.
  for (size_t i = 0; i < kept.size(); ++i) {
    auto& nb = kept[i].neighbors;
    nb.erase(std::remove(nb.begin(), nb.end(), static_cast<int>(i)), nb.end());
  }
  ParallelFor(static_cast<int>(kept.size()), o.num_threads,
              [&](int i) { BuildSubRegionlets(data, o, kept[i]); });
  return kept;
}

}  // namespace discern::regionlets
