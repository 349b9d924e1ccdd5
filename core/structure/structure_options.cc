#include "core/structure/structure_options.h"

#include <cmath>
#include <variant>

#include "absl/strings/str_cat.h"
#include "core/structure/internal/options_internal.h"

namespace discern::structure {
namespace {

using Field = std::variant<int StructureOptions::*, double StructureOptions::*>;

struct Entry {
  const char* name;
  Field field;
  double min_value;
  double max_value;
  const char* doc;
};

#define DISCERN_OPT(field, lo, hi, doc) \
  Entry { #field, &StructureOptions::field, lo, hi, doc }

const std::vector<Entry>& Table() {
  static const std::vector<Entry>* table = new std::vector<Entry>{
      DISCERN_OPT(use_image, 0, 1, "1 = generate image (colour) segmentations"),
      DISCERN_OPT(
          image_k_min, 1e-3, 1e6,
          "first FH threshold k of the image segmentations (RGB units x px)"),
      DISCERN_OPT(image_k_max, 1e-3, 1e6, "last image threshold k (inclusive)"),
      DISCERN_OPT(image_k_step, 1e-3, 1e6, "step between image thresholds"),
      DISCERN_OPT(
          image_smoothing_sigma_px, 0, 10,
          "Gaussian pre-smoothing of the colour image, pixels (0 = none)"),
      DISCERN_OPT(
          image_min_segment_px, 1, 1e6,
          "FH post-processing: image segments smaller than this are merged"),
      DISCERN_OPT(image_scale, 0.1, 1,
                  "image graph resolution factor (k and sizes keep "
                  "full-resolution units)"),
      DISCERN_OPT(use_range, 0, 1, "1 = generate range segmentations"),
      DISCERN_OPT(range_k_min, 1e-3, 1e6,
                  "first FH threshold k of the range segmentations (feature "
                  "units x points)"),
      DISCERN_OPT(range_k_max, 1e-3, 1e6, "last range threshold k (inclusive)"),
      DISCERN_OPT(range_k_step, 1e-3, 1e6, "step between range thresholds"),
      DISCERN_OPT(range_min_segment_points, 1, 1e6,
                  "FH post-processing: range segments smaller are merged"),
      DISCERN_OPT(range_max_neighbors, 3, 64,
                  "points in each eigenvalue-feature covariance"),
      DISCERN_OPT(range_window_radius_cells, 1, 5,
                  "organized range grid: half-width of the neighbour window"),
      DISCERN_OPT(
          range_max_relative_jump, 1e-4, 1,
          "depth jump (fraction of depth) that separates range neighbours"),
      DISCERN_OPT(
          range_normal_weight, 0, 100,
          "extra range edge weight per (1 - |n_i . n_j|); 0 = the paper's"),
      DISCERN_OPT(range_concavity_weight, 0, 1000,
                  "extra range edge weight per (1 - |n_i . n_j|) on concave "
                  "connections (LCCP test); 0 = the paper's"),
      DISCERN_OPT(range_feature_scale, 1e-3, 1000,
                  "range edge weight = scale x feature distance"),
      DISCERN_OPT(
          range_target_width, 0, 16384,
          "organized range grids wider than this are subsampled (0 = never)"),
      DISCERN_OPT(visibility_relative_jump, 1e-4, 1,
                  "a point is visible at its pixel within this depth fraction"),
      DISCERN_OPT(
          paint_spacing_factor, 1e-3, 4,
          "Z-buffer disc radius = factor x projected neighbour spacing"),
      DISCERN_OPT(paint_max_radius_px, 0.5, 100,
                  "largest Z-buffer disc radius, pixels"),
      DISCERN_OPT(min_regionlet_pixels, 1, 1e8,
                  "segments with fewer pixels are not hypotheses"),
      DISCERN_OPT(min_regionlet_points, 0, 1e8,
                  "segments with fewer visible 3D points are not hypotheses"),
      DISCERN_OPT(
          subregionlet_divisor, 1, 1000,
          "sub-regionlet side = image height / divisor (12: 40 px at 480)"),
      DISCERN_OPT(min_cell_fill, 0, 1,
                  "sub-regionlets covering less of their square are dropped"),
      DISCERN_OPT(min_cell_points, 0, 1e6,
                  "sub-regionlets with fewer 3D points are dropped"),
      DISCERN_OPT(
          merge_iou, 1e-3, 1,
          "hypotheses with mask IoU above this are merged before scoring"),
      DISCERN_OPT(w_appearance, 0, 1e3,
                  "weight of the appearance (maximality prior log|I|) feature"),
      DISCERN_OPT(w_shape, 0, 1e3, "weight of the 3D shape model feature"),
      DISCERN_OPT(w_self_continuity, 0, 1e3,
                  "weight of self-continuity (Eq. 5)"),
      DISCERN_OPT(w_verticality, 0, 1e3, "weight of verticality"),
      DISCERN_OPT(w_compactness, 0, 1e3, "weight of contour compactness"),
      DISCERN_OPT(w_pair_continuity, 0, 1e3, "weight of pairwise continuity"),
      DISCERN_OPT(w_concavity, 0, 1e3, "weight of concavity (Eq. 7)"),
      DISCERN_OPT(w_projection, 0, 1e3, "weight of projection (Eq. 8-9)"),
      DISCERN_OPT(w_alignment, 0, 1e3, "weight of alignment"),
      DISCERN_OPT(w_color, 0, 1e3,
                  "weight of the colour histogram (8x8x8) similarity"),
      DISCERN_OPT(w_surface, 0, 1e3, "weight of surface compatibility"),
      DISCERN_OPT(shape_model, 0, 3,
                  "3D shape model: 0 none, 1 planar (PCA), 2 size, 3 scale"),
      DISCERN_OPT(size_min_m, 1e-4, 100,
                  "size model: smallest preferred extent, metres"),
      DISCERN_OPT(size_max_m, 1e-4, 100,
                  "size model: largest preferred extent, metres"),
      DISCERN_OPT(scale_extent_per_depth, 1e-4, 100,
                  "scale model: preferred extent per metre of depth"),
      DISCERN_OPT(noise_at_1m_m, 1e-5, 10,
                  "depth error scoring 0.5 at 1 m (RGB-D 0.03, stereo 0.015)"),
      DISCERN_OPT(noise_depth_exponent, 0, 3,
                  "noise growth with depth: 1 RGB-D (relative), 2 stereo"),
      DISCERN_OPT(concavity_mode, 0, 1,
                  "0: (1 + Cv) / 2; 1: flat/convex 1, concave 1 - sin(alpha)"),
      DISCERN_OPT(convex_continuation, 0, 1,
                  "1: convex pairs score 1 on projection, alignment and "
                  "surface compatibility; 0: the paper's"),
      DISCERN_OPT(feature_mean, 0, 1,
                  "Eq. 4/6 weighted mean: 0 arithmetic (paper), 1 geometric"),
      DISCERN_OPT(combine_mode, 0, 1,
                  "0: literal product over sub-regionlets and pairs; 1: means"),
      DISCERN_OPT(appearance_log_weight, 0, 100,
                  "weight of an extra log(|I| / image pixels) score term"),
      DISCERN_OPT(control_grid, 2, 16,
                  "control points per sub-regionlet side (8: 64 points)"),
      DISCERN_OPT(diversify, 0, 1,
                  "ranking: 0 plain by score (paper); 1 demote regionlets "
                  "overlapping a higher-ranked one (NMS)"),
      DISCERN_OPT(diversity_iou, 1e-3, 1,
                  "ranking: mask IoU above which a lower-scoring regionlet is "
                  "demoted"),
      DISCERN_OPT(demote_fragments, 0, 1,
                  "ranking: 1 demote planar regionlets coplanar with a "
                  "touching higher-ranked planar one"),
      DISCERN_OPT(fragment_max_angle_deg, 0, 90,
                  "ranking: largest normal angle of coplanar regionlets"),
      DISCERN_OPT(fragment_tolerance, 1e-3, 100,
                  "ranking: coplanarity/planarity tolerance in units of the "
                  "depth noise"),
      DISCERN_OPT(max_covered_fraction, 1e-3, 1,
                  "ranking: demote regionlets covered by kept ones above this "
                  "fraction (1 = off)"),
      DISCERN_OPT(
          max_structures, 0, 1e6,
          "top structures returned (plus those owning scene pixels); 0 = all"),
      DISCERN_OPT(num_threads, 0, 256,
                  "threads (0 = all hardware threads); results identical for "
                  "any count"),
  };
  return *table;
}

#undef DISCERN_OPT

const Entry* Find(std::string_view name) {
  for (const Entry& e : Table()) {
    if (name == e.name) return &e;
  }
  return nullptr;
}

double Read(const StructureOptions& o, const Field& f) {
  return std::visit([&](auto member) { return static_cast<double>(o.*member); },
                    f);
}

bool IsInteger(const Field& f) {
  return std::holds_alternative<int StructureOptions::*>(f);
}

}  // namespace

std::vector<OptionInfo> ListStructureOptions() {
  const StructureOptions defaults;
  std::vector<OptionInfo> out;
  for (const Entry& e : Table()) {
    out.push_back({e.name, Read(defaults, e.field), e.min_value, e.max_value,
                   IsInteger(e.field), e.doc});
  }
  return out;
}

absl::Status CheckOptionRange(std::string_view name, double value) {
  const Entry* e = Find(name);
  if (e == nullptr)
    return absl::NotFoundError(
        absl::StrCat("unknown structure option \"", std::string(name), "\""));
  if (!std::isfinite(value) || value < e->min_value || value > e->max_value) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(name), ": must be in [", e->min_value, ", ",
                     e->max_value, "], got ", value));
  }
  if (IsInteger(e->field) && value != std::floor(value)) {
    return absl::InvalidArgumentError(absl::StrCat(
        std::string(name), ": must be a whole number, got ", value));
  }
  return absl::OkStatus();
}

absl::Status SetStructureOption(StructureOptions& options,
                                std::string_view name, double value) {
  if (absl::Status s = CheckOptionRange(name, value); !s.ok()) return s;
  const Entry* e = Find(name);
  if (IsInteger(e->field)) {
    options.*std::get<int StructureOptions::*>(e->field) =
        static_cast<int>(value);
  } else {
    options.*std::get<double StructureOptions::*>(e->field) = value;
  }
  return absl::OkStatus();
}

absl::StatusOr<double> GetStructureOption(const StructureOptions& options,
                                          std::string_view name) {
  const Entry* e = Find(name);
  if (e == nullptr)
    return absl::NotFoundError(
        absl::StrCat("unknown structure option \"", std::string(name), "\""));
  return Read(options, e->field);
}

// Used by Validate(StructureOptions): every field within its documented range.
absl::Status ValidateRanges(const StructureOptions& options) {
  for (const Entry& e : Table()) {
    if (absl::Status s = CheckOptionRange(e.name, Read(options, e.field));
        !s.ok())
      return s;
  }
  return absl::OkStatus();
}

}  // namespace discern::structure
