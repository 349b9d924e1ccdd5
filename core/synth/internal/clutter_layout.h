// File: core/synth/internal/clutter_layout.h
//
// Sampling the clutter scenes' worlds: the table, wall, floor, furniture
// (shelf or second table, side wall) and 8-20 objects placed touching,
// stacked, leaning and free, repaired until every object meets the fairness
// constraints at a reduced resolution; and the ground truth the generic
// renderer does not know (compound parts, relations, furniture planes).

#ifndef DISCERN_CORE_SYNTH_INTERNAL_CLUTTER_LAYOUT_H_
#define DISCERN_CORE_SYNTH_INTERNAL_CLUTTER_LAYOUT_H_

#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "absl/status/statusor.h"
#include "core/synth/clutter_generator.h"
#include "core/synth/internal/scene_layout.h"

namespace discern::synth_internal {

// Where an object stands.
inline constexpr int kOnTable = -1;
inline constexpr int kOnSecondSurface = -2;

struct ClutterObject {
  synth::ShapeKind kind = synth::ShapeKind::kBox;  // kCompound for 2-3 parts
  std::vector<Primitive> parts;                    // world, rotated
  // Its frame: the centre of the parts' bounding box, axes the placement
  // rotation (z up unless leaning).
  Eigen::Isometry3d object_to_world = Eigen::Isometry3d::Identity();
  Eigen::Vector3d dimensions = Eigen::Vector3d::Zero();
  int support = kOnTable;  // kOnTable, kOnSecondSurface or an object index
  int leans_on = -1;       // object index, or -1
  bool leaning = false;
};

struct ClutterLayout {
  World world;  // world.objects holds every object's parts
  CameraPose pose;
  std::vector<ClutterObject> objects;
  bool has_side_wall = false;
  double side_wall_x_m = 0.0;  // its face towards the table: x = this
  bool has_second_surface = false;
  double second_surface_z_m = 0.0;  // the top's height above the floor
};

// Draws clutter layouts from the options' seed, one after another; each meets
// the fairness constraints at about 320x240 (GenerateClutterScene checks the
// full-size render).
class ClutterSampler {
 public:
  explicit ClutterSampler(const synth::ClutterOptions& options);
  // kFailedPrecondition once max_layout_attempts layouts have been drawn.
  absl::StatusOr<ClutterLayout> Next();

 private:
  synth::ClutterOptions options_;
  Rng rng_;
  double check_scale_ = 1.0;
  int count_ = 0;
  int attempts_ = 0;
};

// Replaces what RenderScene took from each object's first primitive with the
// clutter object's truth (kind, frame, dimensions, parts, resting_on,
// leaning_on) and appends the side wall and second surface planes.
void FillClutterTruth(const ClutterLayout& layout,
                      synth::SyntheticScene* scene);

}  // namespace discern::synth_internal

#endif  // DISCERN_CORE_SYNTH_INTERNAL_CLUTTER_LAYOUT_H_
