#include "core/regionlets/build_regionlets.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/common/cancel.h"
#include "core/common/exact_quotient.h"
#include "core/segmentation/parallel.h"

namespace discern::regionlets {
namespace {

using segmentation::ParallelFor;
using segmentation::ParallelForWorkers;

// Per-worker scratch memory, reused across segmentations and regionlets so
// that the per-frame work does not allocate and fault in fresh pages for every
// segmentation (results never depend on it).
struct Scratch {
  std::vector<int32_t> row_label;    // range modality: one row's labels
  std::vector<int32_t> point_label;  // label of each cloud point, -1 none
  std::vector<int> pix_count, pt_count, local, cursor_pt;
  std::vector<uint64_t> pairs;
  struct Run {
    int label, x_begin, x_end;  // label (-1 none), colour columns [begin, end)
  };
  std::vector<Run> runs;  // the label image's rows as maximal runs
  std::vector<int>
      row_runs;  // label row sy: runs[row_runs[sy], row_runs[sy + 1])
  // Sub-regionlets.
  struct Chunk {
    int first, len, cell;  // pixels first .. first + len - 1 lie in one cell
  };
  std::vector<Chunk> chunks;
  std::vector<int> cell_of_point, npix, npts, kept;
  std::vector<int32_t> grouped;
};

// How colour pixels read a label image of size gw x gh (gw <= W, gh <= H):
// colour column x reads label column min(gw - 1, floor((x + 0.5) * gw / W)),
// likewise rows. The map is monotone and onto, so each label column covers
// the colour columns [col_begin[sx], col_begin[sx + 1]) and each label row
// the colour rows [row_begin[sy], row_begin[sy + 1]). The identity for a
// full-resolution label image.
struct LabelGrid {
  cv::Size size;
  std::vector<int> col_begin, row_begin;  // gw + 1 and gh + 1 entries
  // Label-image index of each cloud point's visible pixel, -1 none.
  std::vector<int32_t> label_of_point;
};

LabelGrid MakeLabelGrid(const FrameData& data, cv::Size size) {
  const int width = data.image_size.width, height = data.image_size.height;
  const int gw = size.width, gh = size.height;
  LabelGrid g;
  g.size = size;
  std::vector<int> map_x(width), map_y(height);
  for (int x = 0; x < width; ++x)
    map_x[x] = std::min(gw - 1, static_cast<int>((x + 0.5) * gw / width));
  for (int y = 0; y < height; ++y)
    map_y[y] = std::min(gh - 1, static_cast<int>((y + 0.5) * gh / height));
  g.col_begin.assign(gw + 1, width);
  g.row_begin.assign(gh + 1, height);
  for (int x = width - 1; x >= 0; --x) g.col_begin[map_x[x]] = x;
  for (int y = height - 1; y >= 0; --y) g.row_begin[map_y[y]] = y;
  g.label_of_point.resize(data.pixel_of_point.size());
  for (size_t p = 0; p < data.pixel_of_point.size(); ++p) {
    const int32_t pix = data.pixel_of_point[p];
    if (pix < 0) {
      g.label_of_point[p] = -1;
      continue;
    }
    const int y = pix / width, x = pix - y * width;
    g.label_of_point[p] = map_y[y] * gw + map_x[x];
  }
  return g;
}

// Each regionlet of one segmentation as intervals [begin, end) of linear
// colour pixels: regionlet k's are bounds[2 * offset[k], 2 * offset[k + 1]),
// ascending and disjoint, and its pixel count is pixel_count[k]. The duplicate
// test counts common pixels over these, a few intervals per row instead of
// every pixel, and only the hypotheses that survive it get their pixel list,
// written straight from the intervals in its sub-regionlet grouping
// (BuildSubRegionlets): about half of all hypotheses merge into an earlier
// one, and no ascending list is written and then regrouped.
struct PixelRuns {
  std::vector<int32_t> bounds;
  std::vector<int> offset;
  std::vector<int> pixel_count;
};

// kInvalidArgument when a label is outside -1 .. num_segments - 1.
absl::Status CheckLabels(const segmentation::Segmentation& seg, size_t index) {
  const int32_t* l = seg.labels.data();
  const size_t n = seg.labels.size();
  const int32_t hi = seg.num_segments;
  bool bad = false;
  for (size_t i = 0; i < n; ++i) bad |= (l[i] < -1) | (l[i] >= hi);
  if (!bad) return absl::OkStatus();
  for (size_t i = 0; i < n; ++i) {
    if (l[i] < -1 || l[i] >= hi) {
      return absl::InvalidArgumentError(absl::StrCat(
          "inputs[", index, "]: label ", l[i], " outside -1..", hi - 1));
    }
  }
  return absl::OkStatus();
}

// The regionlets of one segmentation; neighbours index this segmentation's
// output. One pass over the label image (at its own resolution; a range
// segmentation's is read through the Z-buffer, FrameData::owner, as it goes)
// cuts every row into maximal runs of equal labels, in colour columns, and
// counts pixels per label. Everything else works on the runs: the adjacent
// label pairs (between neighbouring runs of a row, and where the runs of two
// consecutive label rows overlap with different labels), the boxes, and the
// pixel intervals (PixelRuns, one per run and colour row that reads the label
// row); the pixel lists are written later, for the hypotheses that are not
// merged into an earlier one.
std::vector<Regionlet> FromSegmentation(const FrameData& data,
                                        const SegmentationInput& in,
                                        int seg_index, const LabelGrid& grid,
                                        const RegionletOptions& o, Scratch& s,
                                        PixelRuns& pixel_runs) {
  const segmentation::Segmentation& seg = *in.segmentation;
  const int width = data.image_size.width;
  const int nseg = seg.num_segments;
  const bool image = in.modality == Modality::kImage;
  const int32_t* labels = seg.labels.data();
  const int gw = grid.size.width, gh = grid.size.height;
  const int* col_begin = grid.col_begin.data();
  const int* row_begin = grid.row_begin.data();
  const int32_t* owner = data.owner.ptr<int32_t>(0);
  s.pix_count.assign(nseg, 0);
  s.pt_count.assign(nseg, 0);
  s.runs.clear();
  s.row_runs.resize(gh + 1);
  s.row_label.resize(gw);
  for (int sy = 0; sy < gh; ++sy) {
    const int32_t* row = labels + static_cast<size_t>(sy) * gw;
    if (!image) {
      const int32_t* ow = owner + static_cast<size_t>(sy) * gw;
      int32_t* rl = s.row_label.data();
      for (int sx = 0; sx < gw; ++sx)
        rl[sx] = ow[sx] >= 0 ? labels[ow[sx]] : -1;
      row = rl;
    }
    const int rows = row_begin[sy + 1] - row_begin[sy];
    s.row_runs[sy] = static_cast<int>(s.runs.size());
    for (int sx = 0; sx < gw;) {
      const int32_t l = row[sx];
      int e = sx + 1;
      while (e < gw && row[e] == l) ++e;
      if (l >= 0) s.pix_count[l] += (col_begin[e] - col_begin[sx]) * rows;
      s.runs.push_back({l, col_begin[sx], col_begin[e]});
      sx = e;
    }
  }
  s.row_runs[gh] = static_cast<int>(s.runs.size());
  // A point's label: its visible pixel's (image) or its own (range).
  const size_t npts = data.cloud.size();
  s.point_label.resize(npts);
  const int32_t* pop = data.pixel_of_point.data();
  const int32_t* lop = grid.label_of_point.data();
  for (size_t p = 0; p < npts; ++p) {
    const int32_t l = pop[p] < 0 ? -1 : (image ? labels[lop[p]] : labels[p]);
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
    r.points.resize(s.pt_count[l]);
    r.box = {width, data.image_size.height, -1, -1};
  }
  s.cursor_pt.assign(nkept, 0);
  pixel_runs.pixel_count.resize(nkept);
  for (int l = 0; l < nseg; ++l) {
    if (s.local[l] >= 0) pixel_runs.pixel_count[s.local[l]] = s.pix_count[l];
  }
  // Interval counts per kept regionlet: one per label run and colour row.
  std::vector<int>& run_offset = pixel_runs.offset;
  run_offset.assign(nkept + 1, 0);
  for (int sy = 0; sy < gh; ++sy) {
    const int rows = row_begin[sy + 1] - row_begin[sy];
    for (int i = s.row_runs[sy]; i < s.row_runs[sy + 1]; ++i) {
      const int32_t l = s.runs[i].label;
      if (l >= 0 && s.local[l] >= 0) run_offset[s.local[l] + 1] += rows;
    }
  }
  for (int k = 0; k < nkept; ++k) run_offset[k + 1] += run_offset[k];
  pixel_runs.bounds.resize(2 * static_cast<size_t>(run_offset[nkept]));
  int32_t* bounds = pixel_runs.bounds.data();
  std::vector<int> cursor_run(run_offset.begin(), run_offset.end() - 1);
  // Adjacency: kept segments meeting across a 4-neighbour pixel edge. Each
  // label pixel covers at least one colour pixel, so the colour image's
  // adjacent label pairs are the label image's. Boundaries repeat the same
  // pair, so a pair equal to the last one pushed is skipped before the sort.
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
  const Scratch::Run* runs = s.runs.data();
  for (int sy = 0; sy < gh; ++sy) {
    const int r0 = s.row_runs[sy], r1 = s.row_runs[sy + 1];
    for (int i = r0; i + 1 < r1; ++i)
      add_pair(runs[i].label, runs[i + 1].label);
    if (sy + 1 < gh) {
      // The runs of this row and the next overlap in turn along the row.
      int i = r0, j = r1;
      const int j1 = s.row_runs[sy + 2];
      while (i < r1 && j < j1) {
        if (runs[i].label != runs[j].label)
          add_pair(runs[i].label, runs[j].label);
        if (runs[i].x_end < runs[j].x_end) {
          ++i;
        } else if (runs[j].x_end < runs[i].x_end) {
          ++j;
        } else {
          ++i;
          ++j;
        }
      }
    }
    const int y0 = row_begin[sy], y1 = row_begin[sy + 1];
    for (int i = r0; i < r1; ++i) {
      const int k = runs[i].label >= 0 ? local[runs[i].label] : -1;
      if (k < 0) continue;
      Regionlet& r = out[k];
      r.box.x_min = std::min(r.box.x_min, runs[i].x_begin);
      r.box.x_max = std::max(r.box.x_max, runs[i].x_end - 1);
      r.box.y_min = std::min(r.box.y_min, y0);
      r.box.y_max = std::max(r.box.y_max, y1 - 1);
    }
    for (int y = y0; y < y1; ++y) {
      const int32_t base = y * width;
      for (int i = r0; i < r1; ++i) {
        const int k = runs[i].label >= 0 ? local[runs[i].label] : -1;
        if (k < 0) continue;
        int32_t* b = bounds + 2 * static_cast<size_t>(cursor_run[k]++);
        b[0] = base + runs[i].x_begin;
        b[1] = base + runs[i].x_end;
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

// Writes a regionlet's pixels grouped by grid cell, groups its points the same
// way and keeps the cells that pass the fill rules. The pixels are its
// `num_runs` intervals `runs` (PixelRuns: the maximal runs of consecutive
// pixels of one row, ascending; `num_pixels` in all), cut at cell borders: one
// division per run, not per pixel. Within a cell the pixels stay ascending.
void BuildSubRegionlets(const FrameData& data, const RegionletOptions& o,
                        const int32_t* runs, size_t num_runs, size_t num_pixels,
                        Regionlet& r, Scratch& s) {
  const int width = data.image_size.width, height = data.image_size.height;
  const int side =
      std::max(1, static_cast<int>(std::lround(static_cast<double>(height) /
                                               o.subregionlet_divisor)));
  r.cell_size_px = side;
  const int gx = (r.box.width() + side - 1) / side,
            gy = (r.box.height() + side - 1) / side;
  const int ncell = gx * gy;
  s.npix.assign(ncell, 0);
  s.npts.assign(ncell, 0);
  const size_t np = num_pixels, nq = r.points.size();
  // The pixel runs cut at cell borders.
  s.chunks.clear();
  {
    for (size_t q = 0; q < num_runs; ++q) {
      const int32_t start = runs[2 * q];
      const size_t len = static_cast<size_t>(runs[2 * q + 1] - start);
      const int y = start / width, x = start - y * width;
      const int row_cell = ((y - r.box.y_min) / side) * gx;
      int rel = x - r.box.x_min;  // column in the box
      size_t done = 0;
      while (done < len) {
        const int col = rel / side;
        const size_t clen =
            std::min(len - done, static_cast<size_t>((col + 1) * side - rel));
        const int c = row_cell + col;
        s.chunks.push_back(
            {start + static_cast<int>(done), static_cast<int>(clen), c});
        s.npix[c] += static_cast<int>(clen);
        done += clen;
        rel += static_cast<int>(clen);
      }
    }
  }
  // A point belongs to the cell its visible pixel falls in; points projecting
  // outside the box are left out.
  s.cell_of_point.assign(nq, -1);
  // Row, column and cell without integer divisions. A regionlet's points are
  // visible: their pixels are >= 0.
  const ExactQuotient row_of(width), cell_of(side);
  for (size_t t = 0; t < nq; ++t) {
    const int32_t pix = data.pixel_of_point[r.points[t]];
    const int y = row_of(pix), x = pix - y * width;
    if (x < r.box.x_min || x > r.box.x_max || y < r.box.y_min ||
        y > r.box.y_max)
      continue;
    const int c = cell_of(y - r.box.y_min) * gx + cell_of(x - r.box.x_min);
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
  // The pixels straight into their grouped places; the points through the
  // scratch buffer (no new allocation).
  int rest = pix_off[nk];
  r.pixels.resize(np);
  int32_t* pixels = r.pixels.data();
  for (const Scratch::Chunk& ch : s.chunks) {
    const int k = s.kept[ch.cell];
    int& at = k >= 0 ? pix_off[k] : rest;
    for (int j = 0; j < ch.len; ++j) pixels[at + j] = ch.first + j;
    at += ch.len;
  }
  rest = pt_off[nk];
  s.grouped.resize(nq);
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

// Whether the mask IoU of two pixel sets of na and nb pixels, given as
// ascending disjoint intervals [a[2i], a[2i + 1]) (ra of them) and likewise b,
// is above t, decided exactly as MaskIoU > t (the same double division): the
// intersection I is counted exactly over the intervals, and iou(I) is compared
// through the smallest passing intersection. `max_inter` bounds the
// intersection from above (e.g. the area common to the two boxes): no
// intersection passing means no count at all.
bool IouAbove(const int32_t* a, size_t ra, size_t na, const int32_t* b,
              size_t rb, size_t nb, double t, size_t max_inter) {
  const size_t sum = na + nb;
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
  if (i_min > max_inter) return false;
  size_t i = 0, j = 0, inter = 0;
  while (i < ra && j < rb) {
    const int32_t a0 = a[2 * i], a1 = a[2 * i + 1], b0 = b[2 * j],
                  b1 = b[2 * j + 1];
    const int32_t lo = std::max(a0, b0), hi = std::min(a1, b1);
    if (lo < hi) inter += static_cast<size_t>(hi - lo);
    if (a1 < b1) {
      ++i;
    } else {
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
  const cv::Size image_size = data.image_size;
  // One label grid per distinct label image size (the colour size first).
  std::vector<LabelGrid> grids;
  std::vector<int> grid_of(inputs.size(), 0);
  grids.push_back(MakeLabelGrid(data, image_size));
  for (size_t i = 0; i < inputs.size(); ++i) {
    const SegmentationInput& in = inputs[i];
    if (in.segmentation == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: segmentation is null"));
    }
    if (in.modality != Modality::kImage && in.modality != Modality::kRange) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: modality must be kImage or kRange"));
    }
    const bool image = in.modality == Modality::kImage;
    if (!image && !in.label_size.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "inputs[", i, "]: label_size is for image segmentations only"));
    }
    const cv::Size size = in.label_size.empty() ? image_size : in.label_size;
    if (image &&
        (size.width < 1 || size.height < 1 || size.width > image_size.width ||
         size.height > image_size.height)) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: label_size ", size.width, "x",
                       size.height, " must be within 1x1 .. the colour size ",
                       image_size.width, "x", image_size.height));
    }
    const size_t want =
        image ? static_cast<size_t>(size.area()) : data.cloud.size();
    if (in.segmentation->labels.size() != want) {
      return absl::InvalidArgumentError(
          absl::StrCat("inputs[", i, "]: ", in.segmentation->labels.size(),
                       " labels, expected ", want,
                       image ? " (label image pixels)" : " (points)"));
    }
    if (image && size != image_size) {
      const auto it =
          std::find_if(grids.begin(), grids.end(),
                       [&](const LabelGrid& g) { return g.size == size; });
      grid_of[i] = static_cast<int>(it - grids.begin());
      if (it == grids.end()) grids.push_back(MakeLabelGrid(data, size));
    }
  }
  // One scratch per worker thread (worker ids are below the thread count).
  // Each task checks its labels before reading through them; the first bad
  // input (in input order) is reported.
  std::vector<Scratch> scratch(segmentation::ResolveThreadCount(o.num_threads));
  std::vector<std::vector<Regionlet>> per(inputs.size());
  std::vector<PixelRuns> per_runs(inputs.size());
  std::vector<absl::Status> label_status(inputs.size());
  ParallelForWorkers(
      static_cast<int>(inputs.size()), o.num_threads, [&](int i, int w) {
        if (CancelRequested()) return;  // reported below
        label_status[i] = CheckLabels(*inputs[i].segmentation, i);
        if (!label_status[i].ok()) return;
        per[i] = FromSegmentation(data, inputs[i], i, grids[grid_of[i]], o,
                                  scratch[w], per_runs[i]);
      });
  if (absl::Status s = CheckCancel("regionlets"); !s.ok()) return s;
  for (const absl::Status& st : label_status) {
    if (!st.ok()) return st;
  }
  std::vector<Regionlet> all;
  // Each hypothesis' pixel intervals: the first bound and the interval count.
  std::vector<const int32_t*> run_begin;
  std::vector<size_t> run_count, pixel_count;
  for (size_t i = 0; i < per.size(); ++i) {
    std::vector<Regionlet>& v = per[i];
    const PixelRuns& pr = per_runs[i];
    for (size_t k = 0; k < v.size(); ++k) {
      run_begin.push_back(pr.bounds.data() +
                          2 * static_cast<size_t>(pr.offset[k]));
      run_count.push_back(static_cast<size_t>(pr.offset[k + 1] - pr.offset[k]));
      pixel_count.push_back(static_cast<size_t>(pr.pixel_count[k]));
    }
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
  // IouAbove counts common pixels over the hypotheses' pixel intervals.
  // The pairs that can pass are those whose pixel counts pass the ratio test
  // below; for a given count that is one interval of the other count (the
  // test is monotone in it), found by binary search in the counts sorted
  // ascending. The candidates' boxes are kept apart, compactly.
  const double t = o.merge_iou;
  std::vector<double> size(n), sorted_size(n);
  std::vector<int> by_size(n);
  std::vector<PixelBox> boxes(n);
  for (int i = 0; i < n; ++i) {
    size[i] = static_cast<double>(pixel_count[i]);
    boxes[i] = all[i].box;
    by_size[i] = i;
  }
  std::sort(by_size.begin(), by_size.end(), [&](int a, int b) {
    return size[a] < size[b] || (size[a] == size[b] && a < b);
  });
  for (int i = 0; i < n; ++i) sorted_size[i] = size[by_size[i]];
  ParallelFor(n, o.num_threads, [&](int i) {
    if (i % 64 == 0 && CancelRequested()) return;  // reported below
    const double si = size[i];
    const auto lo =
        std::partition_point(sorted_size.begin(), sorted_size.end(),
                             [&](double sj) { return sj < t * si; });
    const auto hi = std::partition_point(
        lo, sorted_size.end(), [&](double sj) { return !(si < t * sj); });
    std::vector<int>& dups = dup_of[i];
    for (auto it = lo; it != hi; ++it) {
      const int j = by_size[it - sorted_size.begin()];
      if (j >= i) continue;
      const double sj = size[j];
      if (std::min(si, sj) < t * std::max(si, sj)) continue;
      const PixelBox &a = boxes[i], &b = boxes[j];
      if (!BoxesOverlap(a, b)) continue;
      // Their common pixels lie in the boxes' intersection.
      const size_t common_area =
          static_cast<size_t>(std::min(a.x_max, b.x_max) -
                              std::max(a.x_min, b.x_min) + 1) *
          static_cast<size_t>(std::min(a.y_max, b.y_max) -
                              std::max(a.y_min, b.y_min) + 1);
      if (IouAbove(run_begin[i], run_count[i], pixel_count[i], run_begin[j],
                   run_count[j], pixel_count[j], t, common_area))
        dups.push_back(j);
    }
    std::sort(dups.begin(), dups.end());
  });
  if (absl::Status s = CheckCancel("regionlets"); !s.ok()) return s;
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
  std::vector<const int32_t*> kept_runs;
  std::vector<size_t> kept_run_count, kept_pixel_count;
  for (int i = 0; i < n; ++i) {
    if (rep[i] != i) continue;
    new_index[i] = static_cast<int>(kept.size());
    kept.push_back(std::move(all[i]));
    kept_runs.push_back(run_begin[i]);
    kept_run_count.push_back(run_count[i]);
    kept_pixel_count.push_back(pixel_count[i]);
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
      static_cast<int>(kept.size()), o.num_threads, [&](int i, int w) {
        if (CancelRequested()) return;  // reported below
        BuildSubRegionlets(data, o, kept_runs[i], kept_run_count[i],
                           kept_pixel_count[i], kept[i], scratch[w]);
      });
  if (absl::Status s = CheckCancel("regionlets"); !s.ok()) return s;
  return kept;
}

}  // namespace discern::regionlets
