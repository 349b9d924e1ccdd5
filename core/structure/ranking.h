// File: core/structure/ranking.h
//
// Ranking of scored regionlets (the first paper's Section V-C: sort by log
// St(R)), with an optional diversification that the paper does not have, and
// the scene segmentation (each pixel to the highest-ranked regionlet holding
// it).
//
// The plain ranking sorts by log score. On real scenes it fills the top ranks
// with near-duplicates of the largest structures (table and wall from several
// thresholds and both modalities, which duplicate merging at IoU 0.9 keeps
// apart): on the whole mOSD learn set recall@10 of the plain ranking is 0 %.
// The diversified ranking is greedy non-maximum suppression, as in object
// detection and in CPMC's maximal-marginal-relevance reranking of object
// proposals: walking the score order, a regionlet whose mask IoU with an
// already kept (higher-scoring) regionlet exceeds `diversity_iou` is demoted
// behind every kept one; kept and demoted regionlets each stay in score order.
// The second demotion rule is for surfaces the hypotheses cut into pieces: a
// large flat table is split by the range segmentations into many patches of
// object size that do not overlap each other by IoU 0.5 but, being flat and
// uniform, all outscore the objects (on mOSD they took every top rank even
// after IoU suppression). A planar regionlet that is coplanar with a kept
// planar regionlet and overlaps or touches it (4-neighbour pixels) is a
// fragment of the same surface and is demoted too. Objects are not coplanar
// with their support, so they stay.
// Demoted regionlets stay in the ranking (they may still own pixels of the
// scene segmentation that no kept regionlet covers).
//
//   DISCERN_ASSIGN_OR_RETURN(Ranking ranking,
//                            RankRegionlets(regionlets, scores, image_size));
//   const int best = ranking.order[0];  // index into `regionlets`

#ifndef DISCERN_CORE_STRUCTURE_RANKING_H_
#define DISCERN_CORE_STRUCTURE_RANKING_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/regionlets/regionlet.h"
#include "core/scoring/scoring.h"
#include "opencv2/core.hpp"

namespace discern::structure {

struct RankingOptions {
  // 0: plain ranking by log score (the paper's); 1: diversified (greedy NMS on
  // mask IoU, demoted regionlets after all kept ones).
  int diversify = 1;
  // Mask IoU above which a lower-scoring regionlet is demoted. (0, 1]; 1
  // demotes only exact duplicates. StructureOptions' default.
  double diversity_iou = 0.3;
  // Surface fragments (diversify 1 only): 0 off, 1 demote a planar regionlet
  // coplanar with a touching or overlapping kept planar one.
  int demote_fragments = 1;
  // Coplanar: normals within this angle, and each centroid within the
  // tolerance of the other's plane. Planar: RMS point-to-plane distance within
  // half the tolerance. Tolerance = fragment_tolerance x the depth noise
  // noise.noise_at_1m_m x z^noise.noise_depth_exponent at the centroid's depth
  // (the scoring's sensor-noise model, scoring::NoiseModel).
  double fragment_max_angle_deg = 15.0;
  double fragment_tolerance = 2.0;
  scoring::NoiseModel noise;
  // Covered (diversify 1 only): a regionlet of which more than this fraction
  // of pixels is already covered by the union of the kept regionlets is
  // demoted (a part of a kept structure, or something made of kept pieces,
  // adds no new pixels). (0, 1]; 1 = off.
  double max_covered_fraction = 0.9;
};

absl::Status Validate(const RankingOptions& options);

struct Ranking {
  // Regionlet indices in rank order (rank 0 best); every regionlet once.
  std::vector<int> order;
  // Per regionlet (indexed like the input): its position in the plain score
  // order (ties by input order); why it was demoted (kKept, kOverlap: mask IoU
  // above diversity_iou, kFragment: coplanar and touching); the rank of the
  // kept regionlet that demoted it (-1 when kept) and their mask IoU (0 when
  // kept or not computed).
  // kCovered: more than max_covered_fraction of it covered by kept ones.
  enum Demotion : uint8_t {
    kKept = 0,
    kOverlap = 1,
    kFragment = 2,
    kCovered = 3
  };
  std::vector<int> score_position;
  std::vector<uint8_t> demoted;
  std::vector<int> demoted_by_rank;
  std::vector<double> demoted_by_iou;
  // Fraction of its pixels covered by the regionlets kept before it was
  // considered (0 for the plain ranking).
  std::vector<double> covered_fraction;
  int kept = 0;  // regionlets not demoted; they are order[0, kept)
  // The scene segmentation: per pixel (y * width + x) the rank (index into
  // `order`) of the highest-ranked regionlet containing it, -1 none; and per
  // rank the number of pixels it owns.
  std::vector<int32_t> owner;
  std::vector<int> owned_pixels;
};

// kInvalidArgument for invalid options, `scores` not matching `regionlets` in
// size, or a regionlet pixel outside `image_size`.
absl::StatusOr<Ranking> RankRegionlets(
    const std::vector<regionlets::Regionlet>& regionlets,
    const std::vector<scoring::RegionletScore>& scores, cv::Size image_size,
    const RankingOptions& options = {});

}  // namespace discern::structure

#endif  // DISCERN_CORE_STRUCTURE_RANKING_H_
