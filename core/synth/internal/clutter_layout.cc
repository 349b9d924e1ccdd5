#include "core/synth/internal/clutter_layout.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/synth/internal/convex_distance.h"

namespace discern::synth_internal {
namespace {

using synth::ShapeKind;
using synth::TextureKind;

constexpr double kPi = 3.14159265358979323846;
// Touching objects are placed this far apart (their hulls' distance).
constexpr double kTouchGapM = 0.0005;
// Every other pair of objects is at least this far apart.
constexpr double kMinGapM = 0.0002;
// Footprints stay this far inside the top they stand on.
constexpr double kEdgeMarginM = 0.005;
// Stacks and leaning bases end at most this high above their ground.
constexpr double kMaxStackHeightM = 0.32;

constexpr std::array<Rgb8, 19> kClutterPalette = {{
    {200, 40, 40},    // red
    {40, 160, 60},    // green
    {40, 70, 200},    // blue
    {220, 200, 40},   // yellow
    {230, 120, 30},   // orange
    {130, 50, 160},   // purple
    {40, 180, 190},   // cyan
    {235, 235, 230},  // white
    {120, 75, 35},    // brown
    {230, 120, 170},  // pink
    {60, 60, 65},     // dark grey
    {120, 130, 40},   // olive
    {30, 40, 110},    // navy
    {20, 120, 110},   // teal
    {210, 190, 150},  // beige
    {120, 30, 40},    // maroon
    {150, 200, 60},   // lime
    {120, 170, 230},  // light blue
    {30, 30, 30},     // black
}};
constexpr std::array<Rgb8, 5> kClutterTablePalette = {{{170, 130, 90},
                                                       {150, 150, 145},
                                                       {195, 175, 145},
                                                       {110, 80, 55},
                                                       {225, 225, 220}}};
constexpr std::array<Rgb8, 4> kClutterWallPalette = {
    {{215, 210, 200}, {180, 195, 210}, {205, 200, 170}, {160, 165, 160}}};
constexpr std::array<Rgb8, 3> kClutterFloorPalette = {
    {{110, 100, 90}, {135, 135, 145}, {90, 75, 60}}};
constexpr std::array<Rgb8, 5> kFurniturePalette = {{{150, 110, 70},
                                                    {120, 85, 55},
                                                    {225, 225, 220},
                                                    {160, 160, 165},
                                                    {120, 135, 150}}};

Eigen::Matrix3d Rz(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Primitive Part(ShapeKind shape, const Eigen::Vector3d& half,
               const Eigen::Vector3d& centre,
               const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity(),
               double thickness_m = 0.0) {
  Primitive p;
  p.shape = shape;
  p.half = half;
  p.center = centre;
  p.rotated = true;
  p.rotation = rotation;
  p.thickness_m = thickness_m;
  return p;
}

// An object before placement: its parts in its own frame (z up).
struct Body {
  ShapeKind kind = ShapeKind::kBox;
  std::vector<Primitive> parts;
};

// The largest horizontal extent of the parts from the body's z axis.
double BodyRadius(const Body& b) {
  double r = 0.0;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d dir(std::cos(i * kPi / 4), std::sin(i * kPi / 4),
                              0.0);
    for (const Primitive& p : b.parts)
      r = std::max(r, SupportPoint(p, dir).dot(dir));
  }
  return r;
}

// Scales the body down uniformly (walls keep at least 3 mm) so that its
// radius is at most r_max.
void FitRadius(Body* b, double r_max) {
  const double r = BodyRadius(*b);
  if (r <= r_max) return;
  const double s = r_max / r;
  for (Primitive& p : b->parts) {
    p.half *= s;
    p.center *= s;
    if (p.thickness_m > 0) p.thickness_m = std::max(0.003, p.thickness_m * s);
  }
}

// A compound of 2-3 overlapping primitives, bottom near z = 0.
Body CompoundBody(Rng& rng) {
  Body b;
  b.kind = ShapeKind::kCompound;
  const int recipe = rng.UniformInt(0, 6);
  switch (recipe) {
    case 0: {  // a step: a low box and a taller one overlapping its end
      const double a1 = rng.Uniform(0.02, 0.05);
      const double depth = rng.Uniform(0.02, 0.045);
      const double c1 = rng.Uniform(0.015, 0.04);
      const double a2 = rng.Uniform(0.015, 0.035);
      const double c2 = c1 + rng.Uniform(0.02, 0.06);
      const double overlap = rng.Uniform(0.008, 0.014);
      b.parts.push_back(Part(ShapeKind::kBox, {a1, depth, c1}, {0, 0, c1}));
      b.parts.push_back(
          Part(ShapeKind::kBox, {a2, depth, c2}, {a1 + a2 - overlap, 0, c2}));
      break;
    }
    case 1: {  // a mug: a cup with a handle
      const double r = rng.Uniform(0.035, 0.055);
      const double hh = rng.Uniform(0.04, 0.06);
      const double wall = rng.Uniform(0.004, 0.006);
      const double hx = rng.Uniform(0.01, 0.014);
      const double hy = rng.Uniform(0.004, 0.006);
      const double hz = hh * rng.Uniform(0.45, 0.65);
      b.parts.push_back(Part(ShapeKind::kOpenCylinder, {r, r, hh}, {0, 0, hh},
                             Eigen::Matrix3d::Identity(), wall));
      b.parts.push_back(
          Part(ShapeKind::kBox, {hx, hy, hz}, {r + hx - 0.004, 0, hh}));
      break;
    }
    case 2: {  // a bottle: body, domed shoulder, neck
      const double r = rng.Uniform(0.025, 0.045);
      const double hh = rng.Uniform(0.04, 0.09);
      const double neck_r = r * rng.Uniform(0.3, 0.45);
      const double neck_hh = rng.Uniform(0.015, 0.03);
      b.parts.push_back(Part(ShapeKind::kCylinder, {r, r, hh}, {0, 0, hh}));
      b.parts.push_back(Part(ShapeKind::kSphere, {r, r, r}, {0, 0, 2 * hh}));
      b.parts.push_back(Part(ShapeKind::kCylinder, {neck_r, neck_r, neck_hh},
                             {0, 0, 2 * hh + 0.75 * r + neck_hh}));
      break;
    }
    case 3: {  // two crossing flat ellipsoids
      const double a = rng.Uniform(0.04, 0.07);
      const double w = rng.Uniform(0.015, 0.025);
      const double c = rng.Uniform(0.015, 0.025);
      const double angle = rng.Uniform(0.6, kPi / 2);
      b.parts.push_back(Part(ShapeKind::kEllipsoid, {a, w, c}, {0, 0, c}));
      b.parts.push_back(
          Part(ShapeKind::kEllipsoid, {a, w, c}, {0, 0, c}, Rz(angle)));
      break;
    }
    case 4: {  // a hammer: a lying handle and a box head at one end
      const double r = rng.Uniform(0.01, 0.018);
      const double hh = rng.Uniform(0.05, 0.09);
      const double hx = rng.Uniform(0.012, 0.02);
      const double hy = rng.Uniform(0.03, 0.045);
      const double hz = rng.Uniform(0.015, 0.025);
      const Eigen::Matrix3d lying =
          Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY())
              .toRotationMatrix();
      b.parts.push_back(
          Part(ShapeKind::kCylinder, {r, r, hh}, {0, 0, r}, lying));
      b.parts.push_back(
          Part(ShapeKind::kBox, {hx, hy, hz}, {hh + hx - 0.01, 0, hz}));
      break;
    }
    case 5: {  // two crossing boxes
      const double a = rng.Uniform(0.03, 0.06);
      const double w = rng.Uniform(0.012, 0.025);
      const double c = rng.Uniform(0.015, 0.05);
      const double angle = rng.Uniform(0.5, kPi / 2);
      b.parts.push_back(Part(ShapeKind::kBox, {a, w, c}, {0, 0, c}));
      b.parts.push_back(Part(ShapeKind::kBox, {a, w, c}, {0, 0, c}, Rz(angle)));
      break;
    }
    default: {  // a lamp-like toy: a disk base, a ball, a small ball on top
      const double r = rng.Uniform(0.03, 0.05);
      const double hh = rng.Uniform(0.008, 0.018);
      const double r2 = rng.Uniform(0.025, 0.04);
      const double r3 = r2 * rng.Uniform(0.5, 0.75);
      const double z2 = 2 * hh + r2 - 0.005;
      b.parts.push_back(Part(ShapeKind::kCylinder, {r, r, hh}, {0, 0, hh}));
      b.parts.push_back(Part(ShapeKind::kSphere, {r2, r2, r2}, {0, 0, z2}));
      b.parts.push_back(
          Part(ShapeKind::kSphere, {r3, r3, r3}, {0, 0, z2 + r2 + 0.6 * r3}));
      break;
    }
  }
  return b;
}

// One primitive of the given kind with the clutter scenes' sizes.
Body SingleBody(ShapeKind kind, Rng& rng) {
  Body b;
  b.kind = kind;
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  switch (kind) {
    case ShapeKind::kBox: {
      const double hz = rng.Uniform(0.015, 0.1);
      const double hy = rng.Uniform(0.02, 0.08);
      const double hx = rng.Uniform(0.02, 0.08);
      b.parts.push_back(Part(kind, {hx, hy, hz}, origin));
      break;
    }
    case ShapeKind::kCylinder: {
      const double r = rng.Uniform(0.025, 0.055);
      const double hh = rng.Uniform(0.025, 0.11);
      b.parts.push_back(Part(kind, {r, r, hh}, origin));
      break;
    }
    case ShapeKind::kSphere: {
      const double r = rng.Uniform(0.03, 0.06);
      b.parts.push_back(Part(kind, {r, r, r}, origin));
      break;
    }
    case ShapeKind::kBowl: {
      const double r = rng.Uniform(0.05, 0.1);
      const double wall = rng.Uniform(0.004, 0.008);
      b.parts.push_back(Part(kind, {r, r, 0.5 * r}, origin,
                             Eigen::Matrix3d::Identity(), wall));
      break;
    }
    case ShapeKind::kOpenCylinder: {
      const double r = rng.Uniform(0.035, 0.08);
      const double hh = rng.Uniform(0.03, 0.075);
      const double wall = rng.Uniform(0.004, 0.007);
      b.parts.push_back(
          Part(kind, {r, r, hh}, origin, Eigen::Matrix3d::Identity(), wall));
      break;
    }
    case ShapeKind::kEllipsoid: {
      // Lying with its shortest axis vertical, so that it rests stably.
      const double a = rng.Uniform(0.035, 0.08);
      const double bb = rng.Uniform(0.025, std::min(a, 0.06));
      const double c = rng.Uniform(0.02, std::min(bb, 0.045));
      b.parts.push_back(Part(kind, {a, bb, c}, origin));
      break;
    }
    case ShapeKind::kCompound:
      return CompoundBody(rng);
  }
  return b;
}

// A thin box (a book, a board) or a bottle-like cylinder that leans.
Body LeaningBody(Rng& rng, double max_height_m) {
  Body b;
  const bool box = rng.Bernoulli(0.6);
  const double height = std::min(max_height_m, rng.Uniform(0.1, 0.24));
  if (box) {
    b.kind = ShapeKind::kBox;
    const double hx = rng.Uniform(0.008, 0.025);
    const double hy = rng.Uniform(0.03, 0.07);
    b.parts.push_back(
        Part(ShapeKind::kBox, {hx, hy, 0.5 * height}, Eigen::Vector3d::Zero()));
  } else {
    b.kind = ShapeKind::kCylinder;
    const double r = rng.Uniform(0.02, 0.04);
    b.parts.push_back(Part(ShapeKind::kCylinder, {r, r, 0.5 * height},
                           Eigen::Vector3d::Zero()));
  }
  return b;
}

ShapeKind DrawKind(Rng& rng, bool stacked) {
  const double u = rng.Uniform();
  if (stacked) {
    return u < 0.45   ? ShapeKind::kBox
           : u < 0.65 ? ShapeKind::kCylinder
           : u < 0.8  ? ShapeKind::kBowl
           : u < 0.9  ? ShapeKind::kOpenCylinder
                      : ShapeKind::kEllipsoid;
  }
  return u < 0.24   ? ShapeKind::kBox
         : u < 0.4  ? ShapeKind::kCylinder
         : u < 0.45 ? ShapeKind::kSphere
         : u < 0.55 ? ShapeKind::kBowl
         : u < 0.65 ? ShapeKind::kOpenCylinder
         : u < 0.77 ? ShapeKind::kEllipsoid
                    : ShapeKind::kCompound;
}

// The body placed with `rotation` and its lowest point at height support_z
// above (x, y); the frame and dimensions of its parts' bounding box.
ClutterObject Place(const Body& body, const Eigen::Vector2d& xy,
                    const Eigen::Matrix3d& rotation, double support_z) {
  ClutterObject o;
  o.kind = body.kind;
  const Eigen::Vector3d offset(xy.x(), xy.y(), 0.0);
  for (const Primitive& local : body.parts) {
    Primitive p = local;
    p.center = offset + rotation * local.center;
    p.rotation = rotation * local.rotation;
    o.parts.push_back(p);
  }
  double lowest = 1e9;
  for (const Primitive& p : o.parts)
    lowest = std::min(lowest, SupportPoint(p, -Eigen::Vector3d::UnitZ()).z());
  for (Primitive& p : o.parts) p.center.z() += support_z - lowest;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d axis = rotation.col(i);
    double lo = 1e9, hi = -1e9;
    for (const Primitive& p : o.parts) {
      hi = std::max(hi, SupportPoint(p, axis).dot(axis));
      lo = std::min(lo, SupportPoint(p, -axis).dot(axis));
    }
    centre += 0.5 * (lo + hi) * axis;
    o.dimensions[i] = hi - lo;
  }
  o.object_to_world.linear() = rotation;
  o.object_to_world.translation() = centre;
  return o;
}

void Translate(ClutterObject* o, const Eigen::Vector3d& delta) {
  for (Primitive& p : o->parts) p.center += delta;
  o->object_to_world.translation() += delta;
}

double TopZ(const ClutterObject& o) {
  double top = -1e9;
  for (const Primitive& p : o.parts)
    top = std::max(top, SupportPoint(p, Eigen::Vector3d::UnitZ()).z());
  return top;
}

// The distance between two objects' hulls (per part), or a lower bound above
// 1 cm when their bounding spheres are that far apart.
double ObjectDistance(const ClutterObject& a, const ClutterObject& b) {
  const double bound =
      (a.object_to_world.translation() - b.object_to_world.translation())
          .norm() -
      0.5 * a.dimensions.norm() - 0.5 * b.dimensions.norm();
  if (bound > 0.01) return bound;
  double d = 1e9;
  for (const Primitive& p : a.parts) {
    for (const Primitive& q : b.parts) d = std::min(d, ConvexDistance(p, q));
  }
  return d;
}

// True when o keeps kMinGapM from every object but `except`.
bool Fits(const ClutterObject& o, const std::vector<ClutterObject>& objects,
          int except) {
  for (int j = 0; j < static_cast<int>(objects.size()); ++j) {
    if (j != except && ObjectDistance(o, objects[j]) < kMinGapM) return false;
  }
  return true;
}

// A horizontal top objects stand on.
struct SupportTop {
  double z = 0.0;
  Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();
};

bool InsideTop(const ClutterObject& o, const SupportTop& top) {
  for (const Primitive& p : o.parts) {
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector3d dir = Eigen::Vector3d::Zero();
      dir[axis] = 1.0;
      if (SupportPoint(p, dir)[axis] > top.hi[axis] - kEdgeMarginM ||
          SupportPoint(p, -dir)[axis] < top.lo[axis] + kEdgeMarginM)
        return false;
    }
  }
  return true;
}

// The ground an object finally stands on (following stacks down).
int Ground(const std::vector<ClutterObject>& objects, int i) {
  int s = objects[i].support;
  while (s >= 0) s = objects[s].support;
  return s;
}

TextureKind ClutterTexture(Rng& rng, bool textures) {
  const double u = rng.Uniform();
  if (!textures) return TextureKind::kPlain;
  if (u < 0.35) return TextureKind::kPlain;
  if (u < 0.55) return TextureKind::kStripes;
  if (u < 0.75) return TextureKind::kChecker;
  return TextureKind::kNoise;
}

// Colours an object: with `same` the neighbour's colour and texture (the hard
// case for image segmentation), else a jittered palette colour that stands
// out from the table and from the neighbour.
void Paint(ClutterObject* o, const ClutterObject* neighbour, bool same,
           const World& w, bool textures, Rng& rng) {
  Primitive look;
  if (neighbour != nullptr && same) {
    look = neighbour->parts[0];
  } else {
    Rgb8 color = kClutterPalette[0];
    for (int attempt = 0; attempt < 30; ++attempt) {
      const Rgb8 base = kClutterPalette[rng.UniformInt(
          0, static_cast<int>(kClutterPalette.size()) - 1)];
      const int jr = rng.UniformInt(-18, 18);
      const int jg = rng.UniformInt(-18, 18);
      const int jb = rng.UniformInt(-18, 18);
      color = {static_cast<uint8_t>(std::clamp(base.r + jr, 0, 255)),
               static_cast<uint8_t>(std::clamp(base.g + jg, 0, 255)),
               static_cast<uint8_t>(std::clamp(base.b + jb, 0, 255))};
      if (ColorDistance(color, w.table.color) > 60.0 &&
          (neighbour == nullptr ||
           ColorDistance(color, neighbour->parts[0].color) > 60.0))
        break;
    }
    look.color = color;
    look.color2 = SecondColor(color, rng);
    look.texture = ClutterTexture(rng, textures);
    look.texture_scale_m = rng.Uniform(0.012, 0.035);
  }
  const uint32_t texture_seed =
      static_cast<uint32_t>(rng.UniformInt(0, 1 << 30));
  for (Primitive& p : o->parts) {
    p.color = look.color;
    p.color2 = look.color2;
    p.texture = look.texture;
    p.texture_scale_m = look.texture_scale_m;
    p.texture_seed = texture_seed;
  }
}

// Moves `o` (resting on its support) along `dir` away from `other` until
// their hulls are kTouchGapM apart (bisection from the other's centre).
void SlideToTouch(ClutterObject* o, const ClutterObject& other,
                  const Eigen::Vector2d& dir) {
  const Eigen::Vector2d start = other.object_to_world.translation().head<2>();
  auto move_to = [&](double s) {
    const Eigen::Vector2d target = start + s * dir;
    const Eigen::Vector2d now = o->object_to_world.translation().head<2>();
    Translate(o,
              Eigen::Vector3d(target.x() - now.x(), target.y() - now.y(), 0.0));
  };
  double lo = 0.0,
         hi = 0.5 * (o->dimensions.norm() + other.dimensions.norm()) + 0.02;
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    move_to(mid);
    (ObjectDistance(*o, other) < kTouchGapM ? lo : hi) = mid;
  }
  move_to(hi);
}

struct Placement {
  const synth::ClutterOptions* options = nullptr;
  const Eigen::Isometry3d* world_to_color = nullptr;
  const CameraIntrinsics* k = nullptr;
  SupportTop table, second;
};

// Places one more object on `ground` (kOnTable or kOnSecondSurface); false
// when 60 tries found no place.
bool PlaceOne(ClutterLayout* layout, int ground, const Placement& where,
              Rng& rng) {
  const synth::ClutterOptions& opt = *where.options;
  std::vector<ClutterObject>& objects = layout->objects;
  const SupportTop& top = ground == kOnTable ? where.table : where.second;
  enum class Mode { kFree, kTouch, kStack, kLean };
  for (int attempt = 0; attempt < 60; ++attempt) {
    const double mode_u = rng.Uniform();
    const double same_u = rng.Uniform();
    const double dir_angle = rng.Uniform(0.0, 2 * kPi);
    const double yaw = rng.Uniform(0.0, kPi);
    Mode mode = Mode::kFree;
    if (ground == kOnTable) {
      if (mode_u < opt.touching_probability) {
        mode = Mode::kTouch;
      } else if (mode_u < opt.touching_probability + opt.stacking_probability) {
        mode = Mode::kStack;
      } else if (mode_u < opt.touching_probability + opt.stacking_probability +
                              opt.leaning_probability) {
        mode = Mode::kLean;
      }
    } else if (mode_u < 0.4) {
      mode = Mode::kTouch;
    }
    // The objects this one may relate to.
    std::vector<int> candidates;
    for (int j = 0; j < static_cast<int>(objects.size()); ++j) {
      const ClutterObject& c = objects[j];
      if (Ground(objects, j) != ground || c.leaning) continue;
      const double height = TopZ(c) - top.z;
      const bool flat_top =
          c.kind == ShapeKind::kBox || c.kind == ShapeKind::kCylinder;
      if (mode == Mode::kTouch && c.support == ground) candidates.push_back(j);
      if (mode == Mode::kStack && flat_top && height < kMaxStackHeightM - 0.04)
        candidates.push_back(j);
      if (mode == Mode::kLean && c.support == ground && height >= 0.06 &&
          height < kMaxStackHeightM)
        candidates.push_back(j);
    }
    if (candidates.empty()) mode = Mode::kFree;
    const int other = candidates.empty()
                          ? -1
                          : candidates[rng.UniformInt(
                                0, static_cast<int>(candidates.size()) - 1)];
    const Eigen::Vector2d dir(std::cos(dir_angle), std::sin(dir_angle));
    ClutterObject o;
    switch (mode) {
      case Mode::kFree: {
        const double pix_u = rng.Uniform(0.03, 0.97);
        const double pix_v = rng.Uniform(ground == kOnTable ? 0.2 : 0.0, 0.97);
        const Body body = SingleBody(DrawKind(rng, false), rng);
        Eigen::Vector2d xy;
        if (!PixelOnHorizontalPlane(*where.world_to_color, *where.k,
                                    pix_u * (where.k->width - 1),
                                    pix_v * (where.k->height - 1), top.z, &xy))
          continue;
        o = Place(body, xy, Rz(yaw), top.z);
        o.support = ground;
        break;
      }
      case Mode::kTouch: {
        const Body body = SingleBody(DrawKind(rng, false), rng);
        o = Place(body, objects[other].object_to_world.translation().head<2>(),
                  Rz(yaw), top.z);
        SlideToTouch(&o, objects[other], dir);
        o.support = ground;
        break;
      }
      case Mode::kStack: {
        const ClutterObject& base = objects[other];
        const Primitive& bp = base.parts[0];
        const double inscribed = std::min(bp.half.x(), bp.half.y());
        const double off_x = rng.Uniform(-0.3, 0.3);
        const double off_y = rng.Uniform(-0.3, 0.3);
        const double turn = rng.Uniform(-0.5, 0.5);
        Body body = SingleBody(DrawKind(rng, true), rng);
        if (inscribed < 0.022) continue;
        FitRadius(&body, 1.15 * inscribed);
        const Eigen::Vector3d shift =
            bp.rotation *
            Eigen::Vector3d(off_x * inscribed, off_y * inscribed, 0.0);
        const Eigen::Vector2d xy = (bp.center + shift).head<2>();
        const double base_yaw =
            std::atan2(bp.rotation(1, 0), bp.rotation(0, 0));
        o = Place(body, xy, Rz(base_yaw + turn), TopZ(base));
        o.support = other;
        if (TopZ(o) - top.z > kMaxStackHeightM) continue;
        break;
      }
      case Mode::kLean: {
        const ClutterObject& base = objects[other];
        const double tilt = rng.Uniform(12.0, 30.0) * kPi / 180.0;
        const Body body =
            LeaningBody(rng, std::max(0.06, 1.3 * (TopZ(base) - top.z) + 0.02));
        // The top tilts towards the base: about the horizontal axis normal to
        // dir; a box's thin side faces the base.
        const Eigen::Vector3d axis(dir.y(), -dir.x(), 0.0);
        const Eigen::Matrix3d rotation =
            Eigen::AngleAxisd(tilt, axis).toRotationMatrix() *
            Rz(std::atan2(dir.y(), dir.x()));
        o = Place(body, base.object_to_world.translation().head<2>(), rotation,
                  top.z);
        SlideToTouch(&o, base, dir);
        o.support = ground;
        o.leaning = true;
        o.leans_on = other;
        break;
      }
    }
    if (!InsideTop(o, top)) continue;
    if (!Fits(o, objects, mode == Mode::kStack ? other : -1)) continue;
    const bool related = mode != Mode::kFree;
    Paint(&o, related ? &objects[other] : nullptr,
          related && same_u < opt.same_color_probability, layout->world,
          opt.textures, rng);
    objects.push_back(std::move(o));
    return true;
  }
  return false;
}

// world.objects from the objects' parts, labelled by object index.
void BuildWorldObjects(ClutterLayout* layout) {
  layout->world.objects.clear();
  for (int i = 0; i < static_cast<int>(layout->objects.size()); ++i) {
    for (Primitive p : layout->objects[i].parts) {
      p.object = i;
      layout->world.objects.push_back(p);
    }
  }
}

// Removes the objects flagged in `remove` and every object resting or leaning
// on a removed one; returns how many left each ground.
std::array<int, 2> RemoveObjects(ClutterLayout* layout,
                                 std::vector<char> remove) {
  std::vector<ClutterObject>& objects = layout->objects;
  const int n = static_cast<int>(objects.size());
  for (bool changed = true; changed;) {
    changed = false;
    for (int i = 0; i < n; ++i) {
      if (remove[i]) continue;
      const int s = objects[i].support, l = objects[i].leans_on;
      if ((s >= 0 && remove[s]) || (l >= 0 && remove[l])) {
        remove[i] = 1;
        changed = true;
      }
    }
  }
  std::array<int, 2> removed = {0, 0};
  std::vector<int> new_index(n, -1);
  std::vector<ClutterObject> kept;
  for (int i = 0; i < n; ++i) {
    if (remove[i]) {
      ++removed[Ground(objects, i) == kOnTable ? 0 : 1];
      continue;
    }
    new_index[i] = static_cast<int>(kept.size());
    kept.push_back(objects[i]);
  }
  for (ClutterObject& o : kept) {
    if (o.support >= 0) o.support = new_index[o.support];
    if (o.leans_on >= 0) o.leans_on = new_index[o.leans_on];
  }
  objects = std::move(kept);
  return removed;
}

}  // namespace

ClutterSampler::ClutterSampler(const synth::ClutterOptions& options)
    : options_(options), rng_(MixSeed(options.seed, 1000)) {
  const CameraIntrinsics& k = options.sensors.color;
  check_scale_ = std::min(
      1.0,
      std::sqrt(320.0 * 240.0 / (static_cast<double>(k.width) * k.height)));
  // min + floor((max - min + 1) u^p): p = 1 is uniform; larger p crowds the
  // counts towards min (mirrored for a mean above the middle), with mean
  // about min + (max - min + 1) / (p + 1) - 1/2.
  const int lo = options.min_objects, hi = options.max_objects;
  const double span = hi - lo + 1;
  const double middle = 0.5 * (lo + hi);
  const bool mirrored = options.mean_objects > middle;
  const double excess =
      mirrored ? hi - options.mean_objects : options.mean_objects - lo;
  const double p = std::max(1.0, span / (excess + 0.5) - 1.0);
  const int draw = std::min(
      hi - lo,
      static_cast<int>(std::floor(span * std::pow(rng_.Uniform(), p))));
  count_ = mirrored ? hi - draw : lo + draw;
}

absl::StatusOr<ClutterLayout> ClutterSampler::Next() {
  const synth::ClutterOptions& opt = options_;
  Rng& rng = rng_;
  const CameraIntrinsics& k = opt.sensors.color;
  const CameraIntrinsics k_check = k.Scaled(check_scale_);
  const synth::CameraPoseOptions& cam = opt.camera;
  const double check_pixels =
      1.15 * opt.min_object_pixels *
      (static_cast<double>(k_check.width) * k_check.height) / (640.0 * 480.0);
  const double check_fraction = std::min(1.0, opt.min_visible_fraction + 0.03);
  while (attempts_ < opt.max_layout_attempts) {
    ++attempts_;
    ClutterLayout layout;
    World& w = layout.world;
    w.table_half_x_m = rng.Uniform(0.4, 0.65);
    w.table_half_y_m = rng.Uniform(0.3, 0.45);
    w.table_height_m = rng.Uniform(0.7, 0.78);
    const double h = w.table_height_m;
    const double second_u = rng.Uniform();
    const double shelf_u = rng.Uniform();
    const bool second = second_u < opt.second_surface_probability;
    const bool shelf = second && shelf_u < 0.5;
    const bool side_table = second && !shelf;
    const double side_table_sign = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    const double wall_gap =
        shelf ? rng.Uniform(0.32, 0.6) : rng.Uniform(0.08, 0.5);
    w.wall_y_m = w.table_half_y_m + wall_gap;
    w.table = RandomSurface(
        kClutterTablePalette[rng.UniformInt(0, 4)], rng, opt.textures, 0.03,
        0.08,
        {TextureKind::kPlain, TextureKind::kNoise, TextureKind::kChecker});
    w.wall = RandomSurface(
        kClutterWallPalette[rng.UniformInt(0, 3)], rng, opt.textures, 0.05,
        0.12,
        {TextureKind::kPlain, TextureKind::kStripes, TextureKind::kNoise});
    w.floor = RandomSurface(
        kClutterFloorPalette[rng.UniformInt(0, 2)], rng, opt.textures, 0.15,
        0.3, {TextureKind::kPlain, TextureKind::kChecker, TextureKind::kNoise});
    // The camera; with a second table it looks a little towards it.
    CameraPose& pose = layout.pose;
    DrawLightAndPose(rng, cam, w, pose);
    const double towards_side = rng.Uniform(0.05, 0.18);
    if (side_table) pose.target_xy.x() += side_table_sign * towards_side;
    const Eigen::Isometry3d world_to_color = WorldToCamera(w, pose);
    const Eigen::Vector3d camera_centre =
        world_to_color.inverse().translation();

    // Furniture. The side wall stands on the side the camera is not on (and
    // away from a second table), far enough from the camera.
    const double side_wall_u = rng.Uniform();
    const double side_wall_gap = rng.Uniform(0.15, 0.6);
    const double side_wall_sign =
        side_table ? -side_table_sign : (camera_centre.x() > 0 ? -1.0 : 1.0);
    const double side_wall_x =
        side_wall_sign * (w.table_half_x_m + side_wall_gap);
    layout.has_side_wall =
        side_wall_u < opt.side_wall_probability &&
        side_wall_sign * (side_wall_x - camera_centre.x()) > 0.15;
    const Surface furniture_look = RandomSurface(
        kFurniturePalette[rng.UniformInt(0, 4)], rng, opt.textures, 0.03, 0.1,
        {TextureKind::kPlain, TextureKind::kNoise, TextureKind::kStripes});
    const Surface side_wall_look = RandomSurface(
        kClutterWallPalette[rng.UniformInt(0, 3)], rng, opt.textures, 0.05,
        0.12,
        {TextureKind::kPlain, TextureKind::kStripes, TextureKind::kNoise});
    double x_min = -2.5, x_max = 2.5;  // the shelf's extent
    if (layout.has_side_wall) {
      layout.side_wall_x_m = side_wall_x;
      Block b;
      b.lo = Eigen::Vector3d(side_wall_x, -3.0, 0.0);
      b.hi =
          Eigen::Vector3d(side_wall_x + 0.05 * side_wall_sign, w.wall_y_m, 2.5);
      for (int i = 0; i < 3; ++i) {
        if (b.lo[i] > b.hi[i]) std::swap(b.lo[i], b.hi[i]);
      }
      b.look = side_wall_look;
      w.blocks.push_back(b);
      (side_wall_sign > 0 ? x_max : x_min) = side_wall_x;
    }
    const double shelf_depth = rng.Uniform(0.18, 0.3);
    const double shelf_rise = rng.Uniform(0.06, 0.25);
    const bool cabinet = rng.Bernoulli(0.5);
    const double board = rng.Uniform(0.02, 0.04);
    const double side_gap = rng.Uniform(0.03, 0.2);
    const double side_width = rng.Uniform(0.4, 0.8);
    const double side_y0 = rng.Uniform(0.3, 0.5);
    const double side_y1 = rng.Uniform(0.3, 0.5);
    const bool side_lower = rng.Bernoulli(0.5);
    const double side_step =
        side_lower ? -rng.Uniform(0.12, 0.3) : rng.Uniform(0.06, 0.2);
    SupportTop second_top;
    if (shelf) {
      Block b;
      const double y0 =
          std::max(w.wall_y_m - shelf_depth, w.table_half_y_m + 0.03);
      b.lo = Eigen::Vector3d(x_min, y0, cabinet ? 0.0 : h + shelf_rise - board);
      b.hi = Eigen::Vector3d(x_max, w.wall_y_m, h + shelf_rise);
      b.look = furniture_look;
      w.blocks.push_back(b);
      second_top = {b.hi.z(), b.lo.head<2>(), b.hi.head<2>()};
    } else if (side_table) {
      Block b;
      const double x0 = side_table_sign * (w.table_half_x_m + side_gap);
      const double x1 = x0 + side_table_sign * side_width;
      b.lo = Eigen::Vector3d(std::min(x0, x1), -side_y0, 0.0);
      b.hi =
          Eigen::Vector3d(std::max(x0, x1),
                          std::min(side_y1, w.wall_y_m - 0.01), h + side_step);
      b.look = furniture_look;
      w.blocks.push_back(b);
      second_top = {b.hi.z(), b.lo.head<2>(), b.hi.head<2>()};
    }
    layout.has_second_surface = second;
    layout.second_surface_z_m = second_top.z;

    // Objects: those on the second surface last.
    Placement where;
    where.options = &opt;
    where.world_to_color = &world_to_color;
    where.k = &k;
    where.table = {h, Eigen::Vector2d(-w.table_half_x_m, -w.table_half_y_m),
                   Eigen::Vector2d(w.table_half_x_m, w.table_half_y_m)};
    where.second = second_top;
    const int on_second_draw = rng.UniformInt(1, 4);
    const int on_second = second ? std::min(count_ / 4, on_second_draw) : 0;
    bool placed = true;
    for (int i = 0; i < count_ && placed; ++i) {
      placed = PlaceOne(&layout,
                        i < count_ - on_second ? kOnTable : kOnSecondSurface,
                        where, rng);
    }
    if (!placed) continue;
    // Repair: objects that miss the constraints (and what rests on them) are
    // drawn again, a few rounds.
    bool fair = false;
    for (int round = 0; round < 12 && placed && !fair; ++round) {
      BuildWorldObjects(&layout);
      const Visibility vis = RenderVisibility(w, world_to_color, k_check);
      std::vector<char> remove(layout.objects.size(), 0);
      fair = true;
      for (size_t i = 0; i < layout.objects.size(); ++i) {
        if (vis.visible[i] < check_pixels || vis.unoccluded[i] == 0 ||
            vis.visible[i] < check_fraction * vis.unoccluded[i]) {
          remove[i] = 1;
          fair = false;
        }
      }
      if (fair) break;
      const std::array<int, 2> removed = RemoveObjects(&layout, remove);
      for (int i = 0; i < removed[0] && placed; ++i)
        placed = PlaceOne(&layout, kOnTable, where, rng);
      for (int i = 0; i < removed[1] && placed; ++i)
        placed = PlaceOne(&layout, kOnSecondSurface, where, rng);
    }
    if (!fair) continue;
    BuildWorldObjects(&layout);
    return layout;
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "GenerateClutterScene: no layout of ", count_,
      " objects met min_object_pixels=", opt.min_object_pixels,
      " and min_visible_fraction=", opt.min_visible_fraction, " in ",
      opt.max_layout_attempts, " attempts (seed ", opt.seed,
      "); allow fewer objects or relax the constraints"));
}

void FillClutterTruth(const ClutterLayout& layout,
                      synth::SyntheticScene* scene) {
  const Eigen::Isometry3d& world_to_color = scene->world_to_color;
  for (size_t i = 0; i < layout.objects.size(); ++i) {
    const ClutterObject& c = layout.objects[i];
    synth::SceneObject& o = scene->objects[i];
    o.shape = c.kind;
    o.resting_on = c.support == kOnTable           ? 1
                   : c.support == kOnSecondSurface ? 0
                                                   : 2 + c.support;
    o.leaning_on = c.leans_on >= 0 ? 2 + c.leans_on : 0;
    if (c.kind != ShapeKind::kCompound) continue;
    o.pose = world_to_color * c.object_to_world;
    o.dimensions = c.dimensions;
    o.wall_thickness_m = 0.0;
    for (const Primitive& p : c.parts) {
      Eigen::Isometry3d part_to_world = Eigen::Isometry3d::Identity();
      part_to_world.linear() = p.rotation;
      part_to_world.translation() = p.center;
      o.parts.push_back({.shape = p.shape,
                         .pose = world_to_color * part_to_world,
                         .dimensions = 2.0 * p.half,
                         .wall_thickness_m = p.thickness_m});
    }
  }
  if (layout.has_side_wall) {
    scene->planes.push_back(
        {"side_wall",
         PlaneInCamera(Eigen::Vector3d::UnitX(), -layout.side_wall_x_m,
                       world_to_color),
         0});
  }
  if (layout.has_second_surface) {
    scene->planes.push_back(
        {"second_surface",
         PlaneInCamera(Eigen::Vector3d::UnitZ(), -layout.second_surface_z_m,
                       world_to_color),
         0});
  }
}

}  // namespace discern::synth_internal
