// File: core/structure/structure.h
//
// Structure discovery (the first paper, Collet et al.):
// Felzenszwalb-Huttenlocher segmentations of the colour image (k = 50..500) and
// of the range data (eigenvalue features, k = 1..10) are turned into
// multi-modal regionlets, near-duplicates merged, every regionlet scored for
// structure-ness (Eq. 2-9 in log space) and ranked; the scene segmentation
// gives each pixel (and each 3D point) to the highest-ranked regionlet that
// contains it. Every knob is a field of StructureOptions and can also be set by
// its documented name (structure_options.h).
//
//   DISCERN_ASSIGN_OR_RETURN(structure::StructureResult result,
//   structure::DiscoverStructures(frame)); const Structure& best =
//   result.structures[0];   // rank 0; best.features say why

#ifndef DISCERN_CORE_STRUCTURE_STRUCTURE_H_
#define DISCERN_CORE_STRUCTURE_STRUCTURE_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::structure {

// All knobs, flat so that each has one name (ListStructureOptions() gives
// names, ranges and docs; integer fields hold counts or switches). Defaults are
// the values tuned on the whole mOSD learn set.
struct StructureOptions {
  // Hypotheses (Section III). Image: FH on RGB distance, thresholds
  // k_min..k_max by k_step.
  int use_image = 1;  // 0/1: image segmentations
  double image_k_min = 50.0;
  double image_k_max = 500.0;
  double image_k_step = 50.0;
  double image_smoothing_sigma_px =
      0.5;  // Gaussian pre-smoothing (FH: 0.5); 0 = none
  int image_min_segment_px =
      50;  // FH post-processing merge of smaller components
  // The image graph is built on the colour image resized by this factor (area
  // interpolation), with k and the minimum size scaled by its square so that
  // they keep their meaning in full-resolution pixels; labels are mapped back
  // to every full-resolution pixel. 1 = the paper's full-resolution graph.
  double image_scale = 0.5;
  // Range: FH on eigenvalue-feature distance.
  int use_range = 1;  // 0/1: range segmentations
  double range_k_min = 1.0;
  double range_k_max = 10.0;
  double range_k_step = 1.0;
  int range_min_segment_points = 30;  // FH post-processing, range points
  int range_max_neighbors = 20;       // covariance neighbourhood size (points)
  int range_window_radius_cells = 2;  // organized grid window half-width
  double range_max_relative_jump =
      0.04;  // depth jump (fraction of depth) that cuts grid neighbours
  double range_normal_weight =
      0.0;  // extra edge weight on normal angle (0 = paper)
  double range_concavity_weight = 30.0;  // extra weight on concave bends (LCCP)
  double range_feature_scale = 1.0;  // edge weight = scale * feature distance
  int range_target_width =
      320;  // organized range data wider than this is subsampled on its grid
  double visibility_relative_jump =
      0.05;  // a point is visible at its pixel within this depth fraction
  double paint_spacing_factor =
      0.75;  // Z-buffer disc radius = factor * neighbour spacing (pixels)
  double paint_max_radius_px = 12.0;
  // Regionlets (Section IV).
  int min_regionlet_pixels = 400;
  int min_regionlet_points = 20;
  int subregionlet_divisor =
      12;  // sub-regionlet side = image height / divisor (40 px at 480 rows)
  double min_cell_fill =
      0.15;  // fraction of a cell's square its pixels must cover
  int min_cell_points = 6;
  double merge_iou =
      0.9;  // near-duplicate hypotheses (mask IoU above) are merged
  // Scoring (Section V): feature weights (Eq. 4, 6).
  double w_appearance = 1.0;
  double w_shape = 1.0;
  double w_self_continuity = 1.0;
  double w_verticality = 1.0;
  double w_compactness = 1.0;
  double w_pair_continuity = 1.0;
  double w_concavity = 1.0;
  double w_projection = 1.0;
  double w_alignment = 1.0;
  double w_color = 1.0;
  double w_surface = 1.0;
  int shape_model = 0;  // 0 none, 1 planar (PCA), 2 size, 3 scale
  double size_min_m = 0.04;
  double size_max_m = 0.6;
  double scale_extent_per_depth = 0.2;
  double noise_at_1m_m =
      0.03;  // error scoring 0.5 at 1 m (RGB-D 3 %; stereo 0.015)
  double noise_depth_exponent = 1.0;  // 1 RGB-D (relative), 2 stereo
  int concavity_mode =
      1;  // 0: (1 + sin a) / 2; 1: only concave pairs penalised
  // 1: convex pairs score 1 on projection, alignment and surface
  // compatibility (scoring.h); 0: the paper's.
  int convex_continuation = 1;
  // How the terms combine in log space (tuned on the whole mOSD learn set and
  // the synthetic scenes; see docs/structure-discovery.md): the literal
  // product of Eq. 2-3 (combine_mode 0) with geometric means for Eq. 4 and 6
  // (feature_mean 1), so that one failing feature (a depth jump, a concave
  // crease) costs a pair its full log, and the maximality prior as a separate
  // term appearance_log_weight * log(|I| / image pixels), which the sum over
  // sub-regionlets otherwise overwhelms (the literal product favours small
  // regions).
  int feature_mean = 1;  // Eq. 4/6: 0 arithmetic (paper), 1 geometric mean
  int combine_mode = 0;  // 0: literal product of Eq. 2-3; 1: means
  double appearance_log_weight = 16.0;  // extra log(|I| / image pixels) term
  int control_grid = 8;                 // control points per sub-regionlet side
  // Ranking (ranking.h). diversify 1 (default): greedy non-maximum suppression
  // on mask IoU, standard in object-proposal ranking (CPMC's maximal marginal
  // relevance, NMS in detection), which the paper does not have: a regionlet
  // overlapping a higher-scoring kept one by IoU > diversity_iou is demoted
  // behind all kept ones. The plain ranking (diversify 0, the paper's) puts
  // table and wall variants in every top rank (recall@10 0 % on mOSD).
  // diversity_iou was chosen by 5-fold cross-validation over the mOSD learn
  // set together with the object segmentation's options (docs/objects.md).
  int diversify = 1;
  double diversity_iou = 0.3;
  // Surface fragments (ranking.h): a planar regionlet coplanar with a touching
  // higher-ranked planar one is demoted too (1), the range segmentations cut
  // a table into many object-sized flat patches that outscore the objects.
  int demote_fragments = 1;
  double fragment_max_angle_deg = 15.0;
  double fragment_tolerance = 2.0;  // x the depth noise (noise_at_1m_m rule)
  // Demote regionlets more than this fraction covered by kept ones (1 = off).
  double max_covered_fraction = 0.9;
  // Output.
  int max_structures =
      20;  // top structures returned (plus any that own scene pixels); 0 = all
  int num_threads =
      0;  // 0 = all hardware threads; results identical for any count
};

struct StructureResult {
  // Ranked, rank 0 best: every structure in the top max_structures and every
  // one owning scene pixels.
  std::vector<Structure> structures;
  cv::Mat scene_labels;  // CV_32SC1 colour-image size: index into `structures`
                         // of the owner, -1 none
  std::vector<StageTiming> timings;  // per stage, ms
  // One per point of the frame's range data (its own layout, e.g. 640x480 for
  // an organized cloud): index into `structures` of the owner of the pixel the
  // point is seen at, -1 when not visible or unowned.
  std::vector<int32_t> point_labels;
};

// OK, or kInvalidArgument naming the first option out of range (or
// inconsistent, e.g. image_k_min > image_k_max, or both modalities off).
absl::Status Validate(const StructureOptions& options);

// Structure discovery on one frame (any colour/range resolutions and R,t).
// A colour-only frame (RangeKind::kNone) is analysed image-only whatever
// use_range says: image segmentations, regionlets without points, and only the
// 2D cues of the scoring (the 3D features are absent from
// Structure::features, and point_labels is empty). kInvalidArgument for
// invalid options or an invalid frame (Validate(RgbdFrame));
// kFailedPrecondition for a colour-only frame with use_image = 0.
absl::StatusOr<StructureResult> DiscoverStructures(
    const RgbdFrame& frame, const StructureOptions& options = {});

}  // namespace discern::structure

#endif  // DISCERN_CORE_STRUCTURE_STRUCTURE_H_
