// File: core/scoring/scoring.h
//
// Structure-ness of regionlets (the first paper's Section V, Table I, Eq. 2-9),
// in log space. Unary terms (Eq. 4, a weighted mean of features in [0, 1]) at
// the regionlet level: appearance (maximality prior log|I|, normalised), 3D
// shape model, self-continuity, verticality, contour compactness; at the
// sub-regionlet level: self-continuity, verticality, contour compactness.
// Pairwise terms (Eq. 6) between 4-connected sub-regionlets: pair continuity,
// concavity (Eq. 7), projection (Eq. 8-9), alignment, colour histogram and
// surface compatibility. Depth-error features use the paper's sensor-noise
// normalisation: an error of noise_at_1m_m * z^noise_depth_exponent scores 0.5
// (RGB-D: 3 % of depth; stereo: 1.5 cm at 1 m, growing with z^2).
//
//   DISCERN_ASSIGN_OR_RETURN(std::vector<RegionletScore> scores,
//   ScoreRegionlets(data, regionlets, {}));

#ifndef DISCERN_CORE_SCORING_SCORING_H_
#define DISCERN_CORE_SCORING_SCORING_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/regionlets/regionlet.h"

namespace discern::scoring {

// The 3D shape model Sh(R) (Section V-A2); values as doubles so that it can be
// set by name.
enum ShapeModel : int {
  kShapeNone = 0,
  kShapePlanar = 1,
  kShapeSize = 2,
  kShapeScale = 3
};

// How Eq. 2-3 combine in log space (see ScoringOptions::combine_mode).
enum CombineMode : int { kCombineProduct = 0, kCombineMean = 1 };

// The sensor-noise model of the paper's normalisation: a depth-type error of
// noise_at_1m_m * z^noise_depth_exponent metres (z the depth) scores 0.5.
// Shared by the scoring and the ranking's fragment test (RankingOptions).
struct NoiseModel {
  double noise_at_1m_m = 0.03;        // RGB-D 0.03 (3 %), stereo 0.015
  double noise_depth_exponent = 1.0;  // 1 for RGB-D (relative error), 2 stereo
};

// kInvalidArgument naming the field: noise_at_1m_m finite and > 0,
// noise_depth_exponent in [0, 3].
absl::Status Validate(const NoiseModel& noise);

struct ScoringOptions {
  // Feature weights w_i of Eq. 4 (unary) and Eq. 6 (pairwise); >= 0, and each
  // term needs one > 0.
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
  int shape_model = kShapeNone;  // ShapeModel
  // Size model: largest 3D extent (metres) that scores 1; outside, the score
  // halves per factor 2.
  double size_min_m = 0.04;
  double size_max_m = 0.6;
  // Scale model: preferred largest extent = scale_extent_per_depth * mean
  // depth; halves per factor 2 off it.
  double scale_extent_per_depth = 0.2;
  // Noise normalisation of the depth-type errors (NoiseModel).
  NoiseModel noise;
  // Concavity (Eq. 7) to [0, 1]: 0 = (1 + Cv) / 2 (rewards convex, penalises
  // concave, flat = 0.5); 1 = flat and convex score 1, concave 1 - sin(alpha).
  int concavity_mode = 1;
  // 1: a convex pair (LCCP's test) scores 1 on projection, alignment and
  // surface compatibility, which measure whether two cells continue one
  // surface: at an object's convex edge (a box's front and top) the surface is
  // expected to change, and penalising it makes an object's faces outrank the
  // whole object. 0: the paper's (every pair scored alike).
  int convex_continuation = 0;
  int combine_mode = kCombineMean;  // CombineMode
  // Eq. 4 and 6 as a weighted arithmetic mean (0, the paper's) or a weighted
  // geometric mean (1: log phi is the weighted mean of the features' logs).
  int feature_mean = 0;
  // Weight of the maximality prior added outside Eq. 4 as appearance_log_weight
  // * log(|I| / image pixels) (0 keeps App only inside phi(R)). [0, 100]
  double appearance_log_weight = 0.0;
  double min_feature =
      1e-3;  // features are clamped to [min_feature, 1] before the log; (0, 1)
  int control_grid =
      8;  // control points per sub-regionlet side (8 x 8 = 64); [2, 16]
  int num_threads = 0;  // 0 = all hardware threads; same result for any count
};

absl::Status Validate(const ScoringOptions& options);

struct RegionletScore {
  double log_score = 0.0;  // log St(R); higher is more structured
  // Regionlet-level feature values, then means over sub-regionlets ("sub_...")
  // and over pairs ("pair_..."), and the log terms ("log_phi_regionlet",
  // "log_children").
  std::vector<std::pair<std::string, double>> features;
  Eigen::Vector3f centroid =
      Eigen::Vector3f::Zero();  // mean of its 3D points (colour frame)
  OrientedBox box3d;            // PCA box of its 3D points
  // PCA plane of its 3D points: unit normal (smallest axis, towards the
  // camera) through `centroid`, and the RMS distance of the points to it
  // (metres). Used by the ranking to recognise fragments of one surface.
  Eigen::Vector3f plane_normal = Eigen::Vector3f::UnitZ();
  float plane_rms_m = 0.0f;
};

// One score per regionlet (same order). Without range data
// (FrameData::has_range false) only the 2D features enter the score and the
// features list: appearance, compactness, sub_compactness and color_histogram
// (with the log terms and counts); the 3D ones are absent, not zero.
// kInvalidArgument for invalid options or
// regionlets that do not belong to `data` (pixel or point indices out of
// range).
absl::StatusOr<std::vector<RegionletScore>> ScoreRegionlets(
    const regionlets::FrameData& data,
    const std::vector<regionlets::Regionlet>& regionlets,
    const ScoringOptions& options = {});

}  // namespace discern::scoring

#endif  // DISCERN_CORE_SCORING_SCORING_H_
