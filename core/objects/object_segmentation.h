// File: core/objects/object_segmentation.h
//
// What the structures of a frame are, and which of them are the objects on
// the table: the step after any segmentation pipeline that turns its ranked
// structures and scene segmentation into
//   - a role for every structure (StructureRole: OBJECT, SUPPORT, BACKGROUND,
//     UNKNOWN), decided from the frame's own geometry: the support plane (found
//     here by RANSAC on the range data, or given by the pipeline; a second
//     surface parallel to it, a shelf or a second table, supports objects
//     too), the share of the structure's points on it, above it inside its
//     footprint, below it or outside it, the structure's 3D extent and how
//     much of it has no depth.
//     OBJECT is given to the objects of the object segmentation only, so that
//     the OBJECT structures are one per object; a structure that looks like an
//     object without being one of them (a part, an alternative) is UNKNOWN;
//   - an object instance segmentation: the scene segments above the support are
//     cut to their points above it, and neighbouring ones are joined into one
//     object where they meet without a depth jump at a convex or flat edge (the
//     faces of a box, the top and side of a cylinder; the convexity criterion
//     of LCCP, Stein et al. 2014) or where one is a small fragment; touching
//     objects meet at concave edges (a box standing on a box) or at depth jumps
//     (one in front of another) and stay apart. Each object becomes a Structure
//     of role OBJECT; they lead the ranked list, ordered by the rank of their
//     best-ranked part.
//
//   DISCERN_ASSIGN_OR_RETURN(
//       objects::ObjectSegmentation seg,
//       objects::SegmentObjects(frame, std::move(structures), labels));
//   for (int i = 0; i < seg.object_count; ++i) seg.structures[i];  // OBJECTs
//
// The values that decided a role are among each structure's features
// ("role_on_support", "role_above", "role_below", "role_outside",
// "role_extent_m", "role_no_depth", "role_height_m", "role_border").

#ifndef DISCERN_CORE_OBJECTS_OBJECT_SEGMENTATION_H_
#define DISCERN_CORE_OBJECTS_OBJECT_SEGMENTATION_H_

#include <optional>
#include <string_view>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/option_info.h"
#include "core/common/rgbd_frame.h"
#include "core/common/scene.h"
#include "opencv2/core.hpp"

namespace discern::objects {

// Every knob has a name (ListObjectOptions) and is reachable per request as
// "objects.<name>". The defaults were chosen by cross-validation over the mOSD
// learn set (docs/objects.md says how and gives the held-out figures).
struct ObjectOptions {
  // The grid the geometry is read on: one range point per cell of this many
  // colour pixels a side (the nearest one). [1, 8].
  int cell_px = 2;
  // Support plane RANSAC: hypotheses, inlier distance (metres), candidate
  // planes tried in turn (each on the points the previous ones left).
  int ransac_iterations = 200;
  double ransac_distance_m = 0.012;
  int candidate_planes = 3;
  // The support's normal is within this many degrees of the camera's up (-y).
  double support_max_tilt_deg = 75.0;
  // A point is on the support within this distance of its plane, above it
  // between above_min_m and max_height_m over it (inside the footprint of the
  // plane's inliers), below it under -support_distance_m.
  double support_distance_m = 0.012;
  double above_min_m = 0.006;
  double max_height_m = 0.5;
  // Above the support also means at least this far inside the footprint of
  // its inliers (metres): a wall standing at the support's edge projects onto
  // the edge and is not above it.
  double footprint_margin_m = 0.0;
  // A plane's footprint is the hull of its inliers whose surface normal can
  // be read and is within this many degrees of the plane's: a wall meeting
  // the plane along a line adds nothing to it. [0, 90]
  double flat_normal_deg = 45.0;
  // 1: a second surface parallel to the support (normal within
  // flat_normal_deg), within max_height_m of it, is found among the points
  // neither on nor above the support, and what stands on it inside its
  // footprint is above a support too (a shelf, a second table). 0: one
  // support.
  int second_support = 1;
  // Roles. SUPPORT: at least this share of a structure's points on the
  // support. OBJECT: at least object_min_above of them above it and a 3D
  // extent (longest side) of at most object_max_extent_m. BACKGROUND: at least
  // background_min_share below or outside the footprint, or an extent over
  // background_min_extent_m. A structure with less than min_depth_share of its
  // cells holding a point is UNKNOWN.
  double support_min_share = 0.6;
  double object_min_above = 0.5;
  double object_max_extent_m = 0.6;
  double background_min_share = 0.5;
  double background_min_extent_m = 1.0;
  double min_depth_share = 0.3;
  // Object instances. A scene segment takes part when at least
  // segment_min_above of its owned cells with depth are above the support.
  double segment_min_above = 0.35;
  // Neighbouring cells are continuous when their depths differ by at most
  // this fraction of the depth.
  double max_relative_jump = 0.03;
  // Two parts are joined when they share at least min_contact_cells
  // continuous neighbour pairs and their mean convexity (LCCP's
  // (n_a - n_b) . (p_a - p_b) / |p_a - p_b|, with points probe_cells inside
  // each part) is at least min_convexity (0 = flat; negative admits slightly
  // concave edges, positive demands convex ones).
  int min_contact_cells = 4;
  int probe_cells = 4;
  double min_convexity = 0.0;
  // A part's cells above the support are cut into pieces where neighbouring
  // cells' depths differ by more than split_jump of the depth (0: never; more
  // than max_relative_jump, since a surface seen at a grazing angle steps by a
  // few per cent from cell to cell), and the joining rules work on the
  // pieces: a scene segment that spans two objects, one in front of the
  // other, comes apart where they meet. Pieces that no jump separates from
  // another (islands of a segment) stay one, and a piece of a fragment's size
  // (fragment_max_pixels) that no rule joins to another stays with its
  // segment's largest piece.
  double split_jump = 0.08;
  // With split_jump > 0, pieces are also cut along colour regions: a
  // Felzenszwalb-Huttenlocher segmentation of the part's continuous cells by
  // the distance of their mean chromaticities (each channel over their sum,
  // so that shading does not cut a surface), with this threshold k (0:
  // never). The joining rules put an object's regions back where they read
  // the edge between them, so objects of different colours touching without
  // a depth jump come apart. Off by default: printed packaging loses faces
  // and lids to it (docs/objects-alternatives.md); for plain-coloured objects.
  double color_split_k = 0.0;
  // A part with fewer pixels than this is a fragment: it joins the neighbour
  // it shares the most continuous contact with, whatever the edge.
  int fragment_max_pixels = 1500;
  // Objects with fewer pixels than this are dropped.
  int min_object_pixels = 200;
  // A part's pixels without depth in its object: 0 none (an object holds only
  // pixels with a point above the support), 1 the holes inside it (cells
  // without depth mostly surrounded by the part's cells above the support:
  // grazing angles, specular spots), 2 all of them.
  int keep_no_depth = 1;
  // Rings of cells on the support (within support_distance_m of it) next to a
  // part's cells above it, in the same scene segment, that its object keeps:
  // an object's lowest pixels are as close to the plane as the table's, and
  // above_min_m alone cuts them off. [0, 8]
  int support_band_cells = 3;
  // Threads for the cell classes, the roles and the per-pixel passes; 0 = all
  // hardware threads. Results are identical for any count.
  int num_threads = 0;
};

// OK, or kInvalidArgument naming the first field out of range.
absl::Status Validate(const ObjectOptions& options);

// Sets the option called `name` (ListObjectOptions). kInvalidArgument for an
// unknown name or a value out of range; `options` is then unchanged.
absl::Status SetObjectOption(ObjectOptions& options, std::string_view name,
                             double value);
std::vector<OptionInfo> ListObjectOptions();

// The surface objects stand on.
struct SupportSurface {
  bool found = false;
  // n . x + d = 0, |n| = 1, n towards the camera (d > 0).
  Eigen::Vector4f plane = Eigen::Vector4f::Zero();
  int inlier_cells = 0;
};

struct ObjectSegmentation {
  // The input structures with their roles, behind the objects: indices
  // [0, object_count) are the object instances (role OBJECT, in their order),
  // the rest the input structures in their order. Ranks are the indices.
  std::vector<Structure> structures;
  int object_count = 0;
  // The input scene segmentation re-indexed into `structures`
  // (CV_32SC1, -1 none).
  cv::Mat labels;
  // CV_32SC1 of the colour image's size: the object (index into `structures`,
  // < object_count) owning each pixel, -1 for none. Each pixel belongs to at
  // most one object.
  cv::Mat object_labels;
  SupportSurface support;
  std::vector<StageTiming> timings;
};

// Roles and object instances for one pipeline's output. `structures` are
// ranked (index 0 best); `labels` is their scene segmentation (CV_32SC1 of the
// colour image's size, index into `structures`, -1 none; may be empty, and
// then there are no object instances). `support_hint`, when given (a plane
// pipeline's support plane), is used instead of the RANSAC search. A frame
// without range data gets every role UNKNOWN and no objects.
// kInvalidArgument for invalid options, an invalid frame or labels of the
// wrong size or type.
absl::StatusOr<ObjectSegmentation> SegmentObjects(
    const RgbdFrame& frame, std::vector<Structure> structures,
    const cv::Mat& labels, const ObjectOptions& options = {},
    std::optional<Eigen::Vector4f> support_hint = std::nullopt);

}  // namespace discern::objects

#endif  // DISCERN_CORE_OBJECTS_OBJECT_SEGMENTATION_H_
