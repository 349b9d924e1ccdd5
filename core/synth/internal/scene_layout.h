// File: core/synth/internal/scene_layout.h
//
// The pieces shared by the scene and sequence generators: the sampled world
// (table, wall, floor, objects, light), the camera pose parametrisation, and
// rendering one view of the world into a SyntheticScene.

#ifndef DISCERN_CORE_SYNTH_INTERNAL_SCENE_LAYOUT_H_
#define DISCERN_CORE_SYNTH_INTERNAL_SCENE_LAYOUT_H_

#include <cstdint>
#include <initializer_list>
#include <random>
#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "absl/status/statusor.h"
#include "core/common/camera_intrinsics.h"
#include "core/synth/scene_generator.h"

namespace discern::synth_internal {

// A portable random source: std::mt19937_64 with distributions written out here
// (the standard library's distributions are implementation-defined), so the
// same seed gives the same numbers everywhere.
class Rng {
 public:
  explicit Rng(uint64_t seed);
  double Uniform();                      // [0, 1)
  double Uniform(double lo, double hi);  // [lo, hi)
  int UniformInt(int lo, int hi);        // [lo, hi], lo <= hi
  bool Bernoulli(double p);
  double
  Normal();  // standard normal, Box-Muller (both values of a pair are used)
  // An approximately normal value with unit variance from one 64-bit draw: the
  // sum of four 16-bit uniforms (Irwin-Hall), bounded at +-3.46. Cheap enough
  // for per-pixel colour noise.
  double ApproxNormal();

 private:
  std::mt19937_64 engine_;
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

// SplitMix64 finaliser: decorrelates seeds derived from one user seed.
uint64_t MixSeed(uint64_t seed, uint64_t stream);

struct Primitive {
  synth::ShapeKind shape = synth::ShapeKind::kBox;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // world
  double yaw_rad = 0.0;                              // about world z
  // Box half sides; cylinder (r, r, h/2); sphere (r, r, r).
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  Rgb8 color;
  Rgb8 color2;  // the texture's second colour
  synth::TextureKind texture = synth::TextureKind::kPlain;
  double texture_scale_m = 0.03;
  uint32_t texture_seed = 0;
  int resting_on = 1;
  // Clutter scenes: `rotation` (primitive -> world) replaces the yaw when
  // `rotated` is set.
  bool rotated = false;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double thickness_m = 0.0;  // the wall of kBowl and kOpenCylinder, > 0
  // The object (label 2 + object) this primitive is a part of; -1 = its own
  // index, one primitive per object as GenerateScene makes them. The objects
  // of a world are numbered 0..M-1 without gaps.
  int object = -1;
};

struct Surface {  // table top, wall and floor appearance
  Rgb8 color;
  Rgb8 color2;
  synth::TextureKind texture = synth::TextureKind::kPlain;
  double texture_scale_m = 0.05;
  uint32_t texture_seed = 0;
};

// A world-aligned box of furniture (shelf board, cabinet, side wall), label 0.
struct Block {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  // world, lo < hi
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  Surface look;
};

struct World {
  double table_height_m = 0.75;
  double table_half_x_m = 0.6;
  double table_half_y_m = 0.4;
  double wall_y_m = 0.8;  // the wall is the plane y = wall_y_m
  Surface table, wall, floor;
  // Towards the light.
  Eigen::Vector3d light_dir = Eigen::Vector3d(0.3, -0.5, 1.0).normalized();
  double ambient = 0.35;
  std::vector<Primitive> objects;  // the primitives of the objects
  std::vector<Block> blocks;       // clutter scenes' furniture
};

// Primitive -> world rotation: `rotation` when rotated, else the yaw about z.
Eigen::Matrix3d PrimitiveRotation(const Primitive& p);

// The object index of primitive i (p.object, or i when that is -1).
int ObjectOf(const World& w, int i);
// The number of objects (1 + the largest object index).
int ObjectCount(const World& w);

struct CameraPose {
  double distance_m = 1.0;
  double pitch_rad = 0.7;
  double azimuth_rad = 0.0;
  double roll_rad = 0.0;
  // Added to the camera centre's height, then the camera re-aims at the target.
  double height_offset_m = 0.0;
  Eigen::Vector2d target_xy = Eigen::Vector2d::Zero();
};

// World -> camera for a camera looking at (target, table height) from the pose.
Eigen::Isometry3d WorldToCamera(const World& world, const CameraPose& pose);

struct Layout {
  World world;
  CameraPose pose;
};

// Draws worlds and camera poses from the options' seed, one after another,
// keeping those whose objects meet the fairness constraints when rendered at
// about 320x240 (and, with full_check, at the colour camera's full size).
class LayoutSampler {
 public:
  explicit LayoutSampler(const synth::SceneOptions& options);
  // The next such layout; kFailedPrecondition once max_layout_attempts
  // layouts (over all calls) have been drawn.
  absl::StatusOr<Layout> Next(bool full_check);

 private:
  synth::SceneOptions options_;
  Rng rng_;
  double check_scale_ = 1.0;
  int count_ = 0;
  int attempts_ = 0;
};

// Renders the world from `world_to_color` with the options' rig (sensors,
// noise, nothing else), applies noise drawn from `noise_seed`, and fills the
// ground truth: one SceneObject per object (shape, texture, colour, pose,
// dimensions and resting_on of its first primitive; pixel counts and box of
// all its primitives), and the table, wall and floor planes. frame_id and
// timestamp are left to the caller.
synth::SyntheticScene RenderScene(const World& world,
                                  const Eigen::Isometry3d& world_to_color,
                                  const synth::SceneOptions& options,
                                  uint64_t noise_seed);

// True when every object of a rendered scene meets the options' fairness
// constraints (the same test LayoutSampler applies at full size).
bool MeetsConstraints(const synth::SyntheticScene& scene,
                      const synth::SceneOptions& options);

// Per object (index as ObjectOf): the pixels where it is the nearest surface
// and the pixels whose ray meets it at all, rendering labels only at `k`.
struct Visibility {
  std::vector<int> visible;
  std::vector<int> unoccluded;
};
Visibility RenderVisibility(const World& w,
                            const Eigen::Isometry3d& world_to_camera,
                            const CameraIntrinsics& k);

// A plane n . x + d = 0 of the world, in the camera frame with d >= 0.
Eigen::Vector4d PlaneInCamera(const Eigen::Vector3d& n_world, double d_world,
                              const Eigen::Isometry3d& world_to_cam);

double Rad(double deg);

// The light and the camera pose of a scene, drawn from `rng` in a fixed order
// (light y, light x, ambient, distance, pitch, azimuth, roll, target y, target
// x), shared by the tabletop and the clutter samplers.
void DrawLightAndPose(Rng& rng, const synth::CameraPoseOptions& cam, World& w,
                      CameraPose& pose);

// Appearance helpers shared with the clutter sampler.
Rgb8 SecondColor(const Rgb8& c, Rng& rng);
Surface RandomSurface(const Rgb8& color, Rng& rng, bool textures,
                      double scale_lo, double scale_hi,
                      std::initializer_list<synth::TextureKind> kinds);
double ColorDistance(const Rgb8& a, const Rgb8& b);
// The point where the ray of pixel (u, v) meets the horizontal plane at height
// z, if in front of the camera.
bool PixelOnHorizontalPlane(const Eigen::Isometry3d& world_to_camera,
                            const CameraIntrinsics& k, double u, double v,
                            double z, Eigen::Vector2d* xy);

}  // namespace discern::synth_internal

#endif  // DISCERN_CORE_SYNTH_INTERNAL_SCENE_LAYOUT_H_
