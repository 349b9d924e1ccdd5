#include "core/structure/ranking.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/common/exact_quotient.h"

namespace discern::structure {
namespace {

bool Intersects(const PixelBox& a, const PixelBox& b) {
  return a.x_min <= b.x_max && b.x_min <= a.x_max && a.y_min <= b.y_max &&
         b.y_min <= a.y_max;
}

// Calls f(pixel) for the pixels of `r` that may lie inside `box`: those of the
// sub-regionlets whose square meets it, and every pixel not in a kept
// sub-regionlet (they come last). Stops when f returns true; returns whether
// it did.
template <typename F>
bool AnyPixelNear(const regionlets::Regionlet& r, const PixelBox& box, F f) {
  const int32_t* px = r.pixels.data();
  int tail = 0;
  for (const regionlets::SubRegionlet& s : r.subregionlets) {
    tail = std::max(tail, s.pixel_end);
    if (!Intersects(s.cell, box)) continue;
    for (int t = s.pixel_begin; t < s.pixel_end; ++t)
      if (f(px[t])) return true;
  }
  for (size_t t = tail; t < r.pixels.size(); ++t)
    if (f(px[t])) return true;
  return false;
}

// Whether every pixel index is in [0, limit). Branch-free so that it
// vectorises.
bool PixelsInside(const std::vector<int32_t>& px, int32_t limit) {
  int bad = 0;
  for (int32_t p : px) bad |= (p < 0) | (p >= limit);
  return bad == 0;
}

// The error for the first (lowest-index) regionlet with a pixel outside the
// image. Regionlets are checked when they are first used; the error names the
// lowest bad index whichever is found first.
absl::Status PixelOutsideError(
    const std::vector<regionlets::Regionlet>& regionlets, cv::Size image_size) {
  const int32_t limit = static_cast<int32_t>(image_size.area());
  for (size_t i = 0; i < regionlets.size(); ++i) {
    if (!PixelsInside(regionlets[i].pixels, limit)) {
      return absl::InvalidArgumentError(
          absl::StrCat("regionlets[", i, "]: pixel outside the ",
                       image_size.width, "x", image_size.height, " image"));
    }
  }
  return absl::InternalError("no regionlet pixel outside the image");
}

// The smallest intersection `inter` for which the IoU test
// inter / (na + nb - inter) > thr passes, computed with that same double
// expression (monotone in inter); max_inter + 1 when none up to max_inter
// does.
int64_t MinPassingIntersection(double na, double nb, double thr,
                               int64_t max_inter) {
  auto passes = [&](int64_t inter) {
    const double i = static_cast<double>(inter);
    return i / (na + nb - i) > thr;
  };
  int64_t lo = std::clamp<int64_t>(
      static_cast<int64_t>(thr * (na + nb) / (1.0 + thr)) - 2, 0, max_inter);
  while (lo > 0 && passes(lo)) lo = std::max<int64_t>(0, lo - 16);
  while (lo <= max_inter && !passes(lo)) ++lo;
  return lo;
}

}  // namespace

absl::Status Validate(const RankingOptions& o) {
  if (o.diversify != 0 && o.diversify != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "diversify: must be 0 (plain) or 1 (diversified), got ", o.diversify));
  }
  if (!(o.diversity_iou > 0.0 && o.diversity_iou <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "diversity_iou: must be in (0, 1], got ", o.diversity_iou));
  }
  if (o.demote_fragments != 0 && o.demote_fragments != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "demote_fragments: must be 0 or 1, got ", o.demote_fragments));
  }
  if (!(o.fragment_max_angle_deg >= 0.0 && o.fragment_max_angle_deg <= 90.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("fragment_max_angle_deg: must be in [0, 90], got ",
                     o.fragment_max_angle_deg));
  }
  if (!(o.fragment_tolerance > 0.0) || !std::isfinite(o.fragment_tolerance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("fragment_tolerance: must be finite and > 0, got ",
                     o.fragment_tolerance));
  }
  if (!(o.max_covered_fraction > 0.0 && o.max_covered_fraction <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_covered_fraction: must be in (0, 1], got ",
                     o.max_covered_fraction));
  }
  if (absl::Status s = scoring::Validate(o.noise); !s.ok()) return s;
  return absl::OkStatus();
}

absl::StatusOr<Ranking> RankRegionlets(
    const std::vector<regionlets::Regionlet>& regionlets,
    const std::vector<scoring::RegionletScore>& scores, cv::Size image_size,
    const RankingOptions& o) {
  if (absl::Status s = Validate(o); !s.ok()) return s;
  if (scores.size() != regionlets.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("scores: ", scores.size(), " scores for ",
                     regionlets.size(), " regionlets"));
  }
  if (image_size.width < 0 || image_size.height < 0 ||
      static_cast<int64_t>(image_size.width) * image_size.height >
          std::numeric_limits<int32_t>::max()) {
    return absl::InvalidArgumentError(
        absl::StrCat("image_size: ", image_size.width, "x", image_size.height,
                     " is not an image size"));
  }
  const int64_t npix = static_cast<int64_t>(image_size.area());
  const int n = static_cast<int>(regionlets.size());
  // Pixels are checked where each regionlet is first used (its pixel list is
  // then in cache for the work on it).
  const int32_t limit = static_cast<int32_t>(npix);
  Ranking out;
  std::vector<int> by_score(n);
  std::iota(by_score.begin(), by_score.end(), 0);
  // Ties by input (hypothesis) order, so that the ranking is deterministic.
  std::stable_sort(by_score.begin(), by_score.end(), [&](int a, int b) {
    return scores[a].log_score > scores[b].log_score;
  });
  out.score_position.assign(n, 0);
  for (int i = 0; i < n; ++i) out.score_position[by_score[i]] = i;
  out.demoted.assign(n, 0);
  out.demoted_by_iou.assign(n, 0.0);
  out.covered_fraction.assign(n, 0.0);
  if (o.diversify == 0) {
    out.demoted_by_rank.assign(n, -1);
    out.order = std::move(by_score);
    out.kept = n;
    out.owner.assign(static_cast<size_t>(npix), -1);
    out.owned_pixels.assign(n, 0);
    for (int rank = 0; rank < n; ++rank) {
      const std::vector<int32_t>& px = regionlets[out.order[rank]].pixels;
      if (!PixelsInside(px, limit))
        return PixelOutsideError(regionlets, image_size);
      for (int32_t p : px) {
        if (out.owner[p] < 0) out.owner[p] = rank, ++out.owned_pixels[rank];
      }
    }
    return out;
  }

  // Greedy NMS. Mask IoU is only computed where it can exceed the threshold:
  // IoU <= min(|a|, |b|, box overlap) / (|a| + |b| - that bound), which rules
  // out pairs of very different size or little box overlap without touching
  // pixels. The candidate's pixels are stamped once into a frame-size map and
  // the kept regionlet's pixels counted against it (or, for the fragment test,
  // looked up with their 4-neighbours).
  const int width = image_size.width, height = image_size.height;
  const double thr = o.diversity_iou;
  const double cos_max = std::cos(o.fragment_max_angle_deg * M_PI / 180.0);
  std::vector<double> tolerance(n, 0.0);
  std::vector<uint8_t> planar(n, 0);
  for (int i = 0; i < n; ++i) {
    const double z = std::max(1e-3f, scores[i].centroid.z());
    tolerance[i] = o.fragment_tolerance * o.noise.noise_at_1m_m *
                   std::pow(z, o.noise.noise_depth_exponent);
    planar[i] = regionlets[i].points.size() >= 3 &&
                scores[i].plane_rms_m <= 0.5 * tolerance[i];
  }
  auto coplanar = [&](int a, int b) {
    const scoring::RegionletScore& sa = scores[a];
    const scoring::RegionletScore& sb = scores[b];
    if (std::abs(sa.plane_normal.dot(sb.plane_normal)) < cos_max) return false;
    const Eigen::Vector3f d = sa.centroid - sb.centroid;
    return std::abs(sb.plane_normal.dot(d)) <= tolerance[b] &&
           std::abs(sa.plane_normal.dot(d)) <= tolerance[a];
  };
  std::vector<int32_t> stamp(static_cast<size_t>(npix), -1);
  // The scene segmentation is built along: a kept regionlet's rank is final
  // when it is kept (kept ones come first), so it takes its unowned pixels at
  // once; the owner map doubles as the union of the kept regionlets.
  // `owned` is the owner map as one byte per pixel (owned or not), which
  // stays in cache where the 4-byte owner map does not.
  out.owner.assign(static_cast<size_t>(npix), -1);
  std::vector<int32_t>& owner = out.owner;
  std::vector<uint8_t> owned_map(static_cast<size_t>(npix), 0);
  uint8_t* owned = owned_map.data();
  const ExactQuotient row_of(width);
  std::vector<int> kept, demoted;
  // Per regionlet: whether all its pixels were covered when it was considered
  // (then, the owned map only growing, it owns none).
  std::vector<uint8_t> fully_covered(n, 0);
  out.demoted_by_rank.assign(n, -1);
  kept.reserve(n);
  for (int c : by_score) {
    const regionlets::Regionlet& rc = regionlets[c];
    const double nc = static_cast<double>(rc.pixels.size());
    // Covered pixels counted and the candidate stamped in one pass, which also
    // checks the pixels: an index outside the image is clamped into it for
    // the pass (the maps are local, and the ranking then fails).
    int64_t covered_px = 0;
    int32_t* stamp_data = stamp.data();
    if (limit == 0 && !rc.pixels.empty())
      return PixelOutsideError(regionlets, image_size);
    const uint32_t last = static_cast<uint32_t>(limit) - 1;
    int bad = 0;
    for (int32_t p : rc.pixels) {
      bad |= (p < 0) | (p >= limit);
      const uint32_t q = std::min(static_cast<uint32_t>(p), last);
      covered_px += owned[q];
      stamp_data[q] = c;
    }
    if (bad) return PixelOutsideError(regionlets, image_size);
    out.covered_fraction[c] =
        nc > 0 ? static_cast<double>(covered_px) / nc : 0.0;
    fully_covered[c] = covered_px == static_cast<int64_t>(rc.pixels.size());
    for (int kept_rank = 0; kept_rank < static_cast<int>(kept.size());
         ++kept_rank) {
      const int k = kept[kept_rank];
      const regionlets::Regionlet& rk = regionlets[k];
      const double nk = static_cast<double>(rk.pixels.size());
      // Box overlap, and whether the boxes touch (overlap once grown by 1).
      const int64_t bw = std::min(rc.box.x_max, rk.box.x_max) -
                         std::max(rc.box.x_min, rk.box.x_min) + 1;
      const int64_t bh = std::min(rc.box.y_max, rk.box.y_max) -
                         std::max(rc.box.y_min, rk.box.y_min) + 1;
      if (bw < 0 || bh < 0) continue;
      if (bw > 0 && bh > 0) {
        const double bound = std::min(
            {nc, nk, static_cast<double>(bw) * static_cast<double>(bh)});
        if (bound > thr * (nc + nk - bound)) {
          // Only rk's pixels in cells meeting rc's box (and its tail) can be
          // in rc; the count stops once the pixels left cannot reach the
          // smallest passing intersection (then the IoU is not above thr).
          const int64_t needed = MinPassingIntersection(
              nc, nk, thr, static_cast<int64_t>(std::min(nc, nk)));
          int64_t left = 0;
          int tail = 0;
          for (const regionlets::SubRegionlet& s : rk.subregionlets) {
            tail = std::max(tail, s.pixel_end);
            if (Intersects(s.cell, rc.box)) left += s.pixel_count();
          }
          left += static_cast<int64_t>(rk.pixels.size()) - tail;
          int64_t inter = 0;
          auto count = [&](int begin, int end) {
            for (int t = begin; t < end; ++t)
              inter += stamp_data[rk.pixels[t]] == c;
            left -= end - begin;
            return inter + left < needed;
          };
          bool below = inter + left < needed;
          for (const regionlets::SubRegionlet& s : rk.subregionlets) {
            if (below) break;
            if (Intersects(s.cell, rc.box))
              below = count(s.pixel_begin, s.pixel_end);
          }
          if (!below) below = count(tail, static_cast<int>(rk.pixels.size()));
          if (below) inter = 0;  // not above thr; not reported
          const double iou = static_cast<double>(inter) /
                             (nc + nk - static_cast<double>(inter));
          if (iou > thr) {
            out.demoted[c] = Ranking::kOverlap;
            out.demoted_by_iou[c] = iou;
            out.demoted_by_rank[c] = kept_rank;
            break;
          }
        }
      }
      if (o.demote_fragments == 0 || !planar[c] || !planar[k] ||
          !coplanar(c, k))
        continue;
      PixelBox grown = rc.box;
      grown.x_min -= 1, grown.y_min -= 1, grown.x_max += 1, grown.y_max += 1;
      const bool touches = AnyPixelNear(rk, grown, [&](int32_t p) {
        // x and y without an integer division.
        const int y = row_of(p);
        const int x = p - y * width;
        return stamp_data[p] == c || (x > 0 && stamp_data[p - 1] == c) ||
               (x + 1 < width && stamp_data[p + 1] == c) ||
               (y > 0 && stamp_data[p - width] == c) ||
               (y + 1 < height && stamp_data[p + width] == c);
      });
      if (touches) {
        out.demoted[c] = Ranking::kFragment;
        out.demoted_by_rank[c] = kept_rank;
        break;
      }
    }
    if (!out.demoted[c] && out.covered_fraction[c] > o.max_covered_fraction)
      out.demoted[c] = Ranking::kCovered;
    if (out.demoted[c]) {
      demoted.push_back(c);
    } else {
      const int rank = static_cast<int>(kept.size());
      kept.push_back(c);
      int owned_px = 0;
      for (int32_t p : rc.pixels) {
        if (!owned[p]) owner[p] = rank, owned[p] = 1, ++owned_px;
      }
      out.owned_pixels.push_back(owned_px);
    }
  }
  out.kept = static_cast<int>(kept.size());
  out.order = std::move(kept);
  out.order.insert(out.order.end(), demoted.begin(), demoted.end());
  for (int rank = out.kept; rank < n; ++rank) {
    int owned_px = 0;
    if (fully_covered[out.order[rank]]) {
      out.owned_pixels.push_back(0);
      continue;
    }
    for (int32_t p : regionlets[out.order[rank]].pixels) {
      if (!owned[p]) owner[p] = rank, owned[p] = 1, ++owned_px;
    }
    out.owned_pixels.push_back(owned_px);
  }
  return out;
}

}  // namespace discern::structure
