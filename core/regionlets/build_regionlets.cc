#include "core/regionlets/build_regionlets.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/segmentation/parallel.h"

namespace discern::regionlets {
namespace {

using segmentation::ParallelFor;
using segmentation::ParallelForWorkers;

// Per-worker scratch memory, reused across segmentations and regionlets so
// that the per-frame work does not allocate and fault in fresh pages for every
// segmentation (results never depend on it).
struct Scratch {
  std::vector<int32_t> pixel_label;  // range modality: label of each pixel
  std::vector<int32_t> point_label;  // label of each cloud point, -1 none
  std::vector<int> pix_count, pt_count, local, cursor_pix, cursor_pt;
  std::vector<uint64_t> pairs;
  // Sub-regionlets.
  std::vector<int> cell_of_pixel, cell_of_point, npix, npts, kept, col_cell;
  std::vector<int32_t> grouped;
};

// The regionlets of one segmentation; neighbours index this segmentation's
// output. Two passes over the label image: a histogram (by runs of equal
// labels), then one pass that writes every kept segment's pixels straight into
// its pre-sized pixel list (ascending), grows the boxes run by run and
// collects the adjacent label pairs at run ends and between rows.
std::vector<Regionlet> FromSegmentation(const FrameData& data,
                                        const SegmentationInput& in,
                                        int seg_index,
                                        const RegionletOptions& o, Scratch& s) {
  const segmentation::Segmentation& seg = *in.segmentation;
  const int width = data.image_size.width, height = data.image_size.height;
  const int npix = width * height, nseg = seg.num_segments;
  const bool image = in.modality == Modality::kImage;
  const int32_t* labels = seg.labels.data();
  // Label of each pixel in this segmentation.
  const int32_t* pl = labels;
  if (!image) {
    s.pixel_label.resize(npix);
    const int32_t* owner = data.owner.ptr<int32_t>(0);
    for (int i = 0; i < npix; ++i)
      s.pixel_label[i] = owner[i] >= 0 ? labels[owner[i]] : -1;
    pl = s.pixel_label.data();
  }
  s.pix_count.assign(nseg, 0);
  s.pt_count.assign(nseg, 0);
  for (int i = 0; i < npix;) {
    const int32_t l = pl[i];
    int e = i + 1;
    while (e < npix && pl[e] == l) ++e;
    if (l >= 0) s.pix_count[l] += e - i;
    i = e;
  }
  // A point's label: its visible pixel's (image) or its own (range).
  const size_t npts = data.cloud.size();
  s.point_label.resize(npts);
  const int32_t* pop = data.pixel_of_point.data();
  for (size_t p = 0; p < npts; ++p) {
    const int32_t pix = pop[p];
    const int32_t l = pix < 0 ? -1 : (image ? pl[pix] : labels[p]);
    s.point_label[p] = l;
    if (l >= 0) ++s.pt_count[l];
  }
  s.local.assign(nseg, -1);
  int nkept = 0;
  for (int l = 0; l < nseg; ++l) {
    if (s.pix_count[l] >= o.min_pixels && s.pt_count[l] >= o.min_points)
      s.local[l] = nkept++;
  }
  std::vector<Regionlet> out(nkept);
  for (int l = 0; l < nseg; ++l) {
    if (s.local[l] < 0) continue;
    Regionlet& r = out[s.local[l]];
    r.modality = in.modality;
    r.threshold_k = seg.k;
    r.segmentation = seg_index;
    r.segment = l;
    r.pixels.resize(s.pix_count[l]);
    r.points.resize(s.pt_count[l]);
    r.box = {width, height, -1, -1};
  }
  s.cursor_pix.assign(nkept, 0);
  s.cursor_pt.assign(nkept, 0);
  // Adjacency: kept segments meeting across a 4-neighbour pixel edge. Runs of
  // boundary pixels repeat the same pair, so a pair equal to the last one
  // pushed is skipped before the sort.
  s.pairs.clear();
  uint64_t last = ~uint64_t{0};
  const int* local = s.local.data();
  auto add_pair = [&](int32_t a, int32_t b) {
    if (a < 0 || b < 0) return;
    const int la = local[a], lb = local[b];
    if (la < 0 || lb < 0) return;
    const uint64_t key = (static_cast<uint64_t>(std::min(la, lb)) << 32) |
                         static_cast<uint32_t>(std::max(la, lb));
    if (key == last) return;
    last = key;
    s.pairs.push_back(key);
  };
  for (int y = 0; y < height; ++y) {
    const int32_t* row = pl + static_cast<size_t>(y) * width;
    const int32_t base = y * width;
    for (int x = 0; x < width;) {
      const int32_t l = row[x];
      int e = x + 1;
      while (e < width && row[e] == l) ++e;
      const int k = l >= 0 ? local[l] : -1;
      if (k >= 0) {
        Regionlet& r = out[k];
        int32_t* dst = r.pixels.data() + s.cursor_pix[k];
        for (int t = x; t < e; ++t) *dst++ = base + t;
        s.cursor_pix[k] += e - x;
        r.box.x_min = std::min(r.box.x_min, x);
        r.box.x_max = std::max(r.box.x_max, e - 1);
        r.box.y_min = std::min(r.box.y_min, y);
        r.box.y_max = std::max(r.box.y_max, y);
      }
      if (e < width) add_pair(l, row[e]);
      x = e;
    }
    if (y + 1 < height) {
      const int32_t* next = row + width;
      for (int x = 0; x < width; ++x) {
        if (row[x] != next[x]) add_pair(row[x], next[x]);
      }
    }
  }
  for (size_t p = 0; p < npts; ++p) {
    const int32_t l = s.point_label[p];
    const int k = l >= 0 ? local[l] : -1;
    if (k >= 0) out[k].points[s.cursor_pt[k]++] = static_cast<int32_t>(p);
  }
  std::sort(s.pairs.begin(), s.pairs.end());
  s.pairs.erase(std::unique(s.pairs.begin(), s.pairs.end()), s.pairs.end());
  for (uint64_t pr : s.pairs) {
    const int a = static_cast<int>(pr >> 32),
              b = static_cast<int>(pr & 0xffffffffu);
    out[a].neighbors.push_back(b);
    out[b].neighbors.push_back(a);
  }
  return out;
}

// Groups a regionlet's pixels and points by grid cell and keeps the cells that
// pass the fill rules. Each pixel's cell is found once (rows tracked along the
// ascending pixel list, columns from a table: no division per pixel).
void BuildSubRegionlets(const FrameData& data, const RegionletOptions& o,
                        Regionlet& r, Scratch& s) {
  const int width = data.image_size.width, height = data.image_size.height;
  const int side =
      std::max(1, static_cast<int>(std::lround(static_cast<double>(height) /
                                               o.subregionlet_divisor)));
  r.cell_size_px = side;
  const int gx = (r.box.width() + side - 1) / side,
            gy = (r.box.height() + side - 1) / side;
  const int ncell = gx * gy;
  s.col_cell.resize(std::max(0, r.box.width()));
  for (int x = 0; x < r.box.width(); ++x) s.col_cell[x] = x / side;
  s.npix.assign(ncell, 0);
  s.npts.assign(ncell, 0);
  const size_t np = r.pixels.size(), nq = r.points.size();
  s.cell_of_pixel.resize(np);
  {
    int row_start = 0, row_cell = 0;
    bool have_row = false;
    for (size_t t = 0; t < np; ++t) {
      const int32_t pix = r.pixels[t];
      if (!have_row || pix < row_start || pix >= row_start + width) {
        const int y = pix / width;
        row_start = y * width;
        row_cell = ((y - r.box.y_min) / side) * gx;
        have_row = true;
      }
      const int c = row_cell + s.col_cell[pix - row_start - r.box.x_min];
      s.cell_of_pixel[t] = c;
      ++s.npix[c];
    }
  }
  // A point belongs to the cell its visible pixel falls in; points projecting
  // outside the box are left out.
  s.cell_of_point.assign(nq, -1);
  for (size_t t = 0; t < nq; ++t) {
    const int32_t pix = data.pixel_of_point[r.points[t]];
    const int y = pix / width, x = pix - y * width;
    if (x < r.box.x_min || x > r.box.x_max || y < r.box.y_min ||
        y > r.box.y_max)
      continue;
    const int c = ((y - r.box.y_min) / side) * gx + (x - r.box.x_min) / side;
    s.cell_of_point[t] = c;
    ++s.npts[c];
  }
  s.kept.assign(ncell, -1);
  r.subregionlets.clear();
  for (int c = 0; c < ncell; ++c) {
    const int cx = c % gx, cy = c / gx;
    PixelBox cell{r.box.x_min + cx * side, r.box.y_min + cy * side,
                  std::min(width - 1, r.box.x_min + (cx + 1) * side - 1),
                  std::min(height - 1, r.box.y_min + (cy + 1) * side - 1)};
    if (s.npix[c] < o.min_cell_fill * static_cast<float>(side * side) ||
        s.npix[c] == 0 || s.npts[c] < o.min_cell_points) {
      continue;
    }
    s.kept[c] = static_cast<int>(r.subregionlets.size());
    SubRegionlet sub;
    sub.grid_x = cx;
    sub.grid_y = cy;
    sub.cell = cell;
    r.subregionlets.push_back(sub);
  }
  // Stable grouping: offsets of kept cells in order, then everything else.
  const int nk = static_cast<int>(r.subregionlets.size());
  std::vector<int> pix_off(nk + 1, 0), pt_off(nk + 1, 0);
  for (int c = 0; c < ncell; ++c) {
    if (s.kept[c] < 0) continue;
    pix_off[s.kept[c] + 1] = s.npix[c];
    pt_off[s.kept[c] + 1] = s.npts[c];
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
  // Scatter into the scratch buffer, then copy back (no new allocation).
  int rest = pix_off[nk];
  s.grouped.resize(np);
  for (size_t t = 0; t < np; ++t) {
    const int k = s.kept[s.cell_of_pixel[t]];
    s.grouped[k >= 0 ? pix_off[k]++ : rest++] = r.pixels[t];
  }
  std::copy(s.grouped.begin(), s.grouped.begin() + np, r.pixels.begin());
  rest = pt_off[nk];
  s.grouped.resize(std::max(np, nq));
  for (size_t t = 0; t < nq; ++t) {
    const int k = s.cell_of_point[t] >= 0 ? s.kept[s.cell_of_point[t]] : -1;
    s.grouped[k >= 0 ? pt_off[k]++ : rest++] = r.points[t];
  }
  std::copy(s.grouped.begin(), s.grouped.begin() + nq, r.points.begin());
  for (int c = 0; c < ncell; ++c) {
    if (s.kept[c] < 0) continue;
    const int cx = c % gx, cy = c / gx;
    SubRegionlet& sub = r.subregionlets[s.kept[c]];
    if (cx > 0 && s.kept[c - 1] >= 0) sub.neighbors.push_back(s.kept[c - 1]);
    if (cx + 1 < gx && s.kept[c + 1] >= 0)
      sub.neighbors.push_back(s.kept[c + 1]);
    if (cy > 0 && s.kept[c - gx] >= 0) sub.neighbors.push_back(s.kept[c - gx]);
    if (cy + 1 < gy && s.kept[c + gx] >= 0)
      sub.neighbors.push_back(s.kept[c + gx]);
  }
}

// Whether the mask IoU of two ascending pixel lists is above t, decided
// exactly as MaskIoU(a, b) > t (the same double division) but by a merge of
// the two sorted lists that stops as soon as the pixels one list has and the
// other lacks rule out the smallest intersection that would pass.
bool IouAbove(const std::vector<int32_t>& a, const std::vector<int32_t>& b,
              double t) {
  const size_t na = a.size(), nb = b.size(), sum = na + nb;
  if (sum == 0) return 0.0 > t;
  auto iou = [&](size_t inter) {
    return static_cast<double>(inter) / static_cast<double>(sum - inter);
  };
  // iou(I) is non-decreasing in I (exact integers, correctly rounded
  // division), so the passing intersections are I >= i_min.
  const size_t most = std::min(na, nb);
  const double estimate = t * static_cast<double>(sum) / (1.0 + t);
  size_t i_min = estimate > 2.0 ? static_cast<size_t>(estimate) - 2 : 0;
  if (i_min > most) return false;
  while (i_min <= most && !(iou(i_min) > t)) ++i_min;
  if (i_min > most) return false;
  if (i_min > 0 && iou(i_min - 1) > t) {
    // The estimate overshot (not expected); fall back to the full count.
    i_min = 0;
    while (!(iou(i_min) > t)) ++i_min;
  }
  const size_t max_miss_a = na - i_min, max_miss_b = nb - i_min;
  size_t i = 0, j = 0, inter = 0, miss_a = 0, miss_b = 0;
  while (i < na && j < nb) {
    if (a[i] < b[j]) {
      if (++miss_a > max_miss_a) return false;
      ++i;
    } else if (b[j] < a[i]) {
      if (++miss_b > max_miss_b) return false;
      ++j;
    } else {
      ++inter;
      ++i;
      ++j;
    }
  }
  return inter >= i_min;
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
  // One scratch per worker thread (worker ids are below the thread count).
  std::vector<Scratch> scratch(segmentation::ResolveThreadCount(o.num_threads));
  std::vector<std::vector<Regionlet>> per(inputs.size());
  ParallelForWorkers(
      static_cast<int>(inputs.size()), o.num_threads, [&](int i, int w) {
        per[i] = FromSegmentation(data, inputs[i], i, o, scratch[w]);
      });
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
  // Pixel lists are ascending here (FromSegmentation writes them in raster
  // order), which IouAbove needs.
  ParallelFor(n, o.num_threads, [&](int i) {
    const double si = static_cast<double>(all[i].pixels.size());
    for (int j = 0; j < i; ++j) {
      const double sj = static_cast<double>(all[j].pixels.size());
      if (std::min(si, sj) < o.merge_iou * std::max(si, sj)) continue;
      if (!BoxesOverlap(all[i].box, all[j].box)) continue;
      if (IouAbove(all[i].pixels, all[j].pixels, o.merge_iou))
        dup_of[i].push_back(j);
    }
  });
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
  ParallelForWorkers(
      static_cast<int>(kept.size()), o.num_threads,
      [&](int i, int w) { BuildSubRegionlets(data, o, kept[i], scratch[w]); });
  return kept;
}

}  // namespace discern::regionlets
