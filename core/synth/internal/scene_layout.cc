#include "core/synth/internal/scene_layout.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace discern::synth_internal {
namespace {

using synth::ShapeKind;
using synth::TextureKind;

constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = 1e-9;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Surface ids of a ray hit: the fixed surfaces, the furniture blocks (Hit's
// block says which), then object primitives from kFirstObject on.
constexpr int kNoSurface = -1;
constexpr int kFloor = 0;
constexpr int kWall = 1;
constexpr int kTable = 2;
constexpr int kBlock = 3;
constexpr int kFirstObject = 4;

// ---------------------------------------------------------------------------------------------------------
// Ray casting. Rays are o + t d with d's camera-frame z component equal to 1,
// so t is the depth along the camera's optical axis.

struct Hit {
  double t = kInf;
  int surface = kNoSurface;
  // World, unit, facing the ray.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  // Texture coordinates (object frame or world).
  Eigen::Vector3d local = Eigen::Vector3d::Zero();
  // The world ray direction (camera-frame z = 1).
  Eigen::Vector3d ray = Eigen::Vector3d::Zero();
  int block = -1;  // the furniture block, when surface == kBlock
};

Eigen::Matrix3d YawMatrix(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// The nearest of several candidate surface hits (t > kEps).
struct Nearest {
  double t = kInf;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  void Offer(double candidate, const Eigen::Vector3d& normal) {
    if (candidate > kEps && candidate < t) {
      t = candidate;
      n = normal;
    }
  }
  // t and the normal turned to face the ray d.
  double Result(const Eigen::Vector3d& d, Eigen::Vector3d* normal) const {
    if (t == kInf) return kInf;
    *normal = n.dot(d) > 0.0 ? -n : n;
    return t;
  }
};

// The roots t0 <= t1 of |o + t d|^2 = r^2, over x, y and z (or x and y only
// when `planar`); false when the ray misses.
bool QuadricRoots(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r,
                  bool planar, double* t0, double* t1) {
  const int dims = planar ? 2 : 3;
  double a = 0.0, b = 0.0, c = -r * r;
  for (int i = 0; i < dims; ++i) {
    a += d[i] * d[i];
    b += 2.0 * o[i] * d[i];
    c += o[i] * o[i];
  }
  if (a < 1e-18) return false;
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return false;
  const double s = std::sqrt(disc);
  *t0 = (-b - s) / (2.0 * a);
  *t1 = (-b + s) / (2.0 * a);
  return true;
}

// A horizontal disk or annulus z = z0, r_in <= |xy| <= r_out.
void OfferDisk(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double z0,
               double r_in, double r_out, Nearest* best) {
  if (std::abs(d.z()) < 1e-15) return;
  const double t = (z0 - o.z()) / d.z();
  const double rr = (o + t * d).head<2>().squaredNorm();
  if (rr >= r_in * r_in && rr <= r_out * r_out)
    best->Offer(t, Eigen::Vector3d::UnitZ());
}

// Intersects a primitive in its own frame; returns t (or kInf) and the local
// normal.
double IntersectLocal(const Primitive& p, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d, Eigen::Vector3d* n) {
  switch (p.shape) {
    case ShapeKind::kBox: {
      double t_near = -kInf, t_far = kInf;
      int axis = -1;
      for (int i = 0; i < 3; ++i) {
        if (std::abs(d[i]) < 1e-15) {
          if (std::abs(o[i]) > p.half[i]) return kInf;
          continue;
        }
        double t1 = (-p.half[i] - o[i]) / d[i];
        double t2 = (p.half[i] - o[i]) / d[i];
        if (t1 > t2) std::swap(t1, t2);
        if (t1 > t_near) {
          t_near = t1;
          axis = i;
        }
        t_far = std::min(t_far, t2);
        if (t_near > t_far) return kInf;
      }
      if (axis < 0 || t_near <= kEps) return kInf;
      *n = Eigen::Vector3d::Zero();
      (*n)[axis] = d[axis] > 0 ? -1.0 : 1.0;
      return t_near;
    }
    case ShapeKind::kCylinder: {
      const double r = p.half.x(), hh = p.half.z();
      double best = kInf;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a > 1e-18) {
        const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
        const double c = o.x() * o.x() + o.y() * o.y() - r * r;
        const double disc = b * b - 4.0 * a * c;
        if (disc >= 0.0) {
          const double t = (-b - std::sqrt(disc)) / (2.0 * a);
          const double z = o.z() + t * d.z();
          if (t > kEps && std::abs(z) <= hh) {
            best = t;
            const Eigen::Vector3d q = o + t * d;
            *n = Eigen::Vector3d(q.x(), q.y(), 0.0).normalized();
          }
        }
      }
      if (std::abs(d.z()) > 1e-15) {
        for (double cap : {hh, -hh}) {
          const double t = (cap - o.z()) / d.z();
          if (t <= kEps || t >= best) continue;
          const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
          if (x * x + y * y <= r * r) {
            best = t;
            *n = Eigen::Vector3d(0.0, 0.0, cap > 0 ? 1.0 : -1.0);
          }
        }
      }
      return best;
    }
    case ShapeKind::kSphere: {
      const double r = p.half.x();
      const double a = d.squaredNorm();
      const double b = 2.0 * o.dot(d);
      const double c = o.squaredNorm() - r * r;
      const double disc = b * b - 4.0 * a * c;
      if (disc < 0.0) return kInf;
      const double t = (-b - std::sqrt(disc)) / (2.0 * a);
      if (t <= kEps) return kInf;
      *n = (o + t * d) / r;
      return t;
    }
    case ShapeKind::kBowl: {
      // The solid between the lower hemispheres of radii r and r - thickness
      // (centre at z = +half.z, the rim's plane), closed by the rim annulus:
      // the first hit is the nearest meeting with any of these three pieces.
      const double r = p.half.x(), r_in = r - p.thickness_m;
      const Eigen::Vector3d oc = o - Eigen::Vector3d(0.0, 0.0, p.half.z());
      Nearest best;
      for (double radius : {r, r_in}) {
        double t0, t1;
        if (!QuadricRoots(oc, d, radius, /*planar=*/false, &t0, &t1)) continue;
        for (double t : {t0, t1}) {
          const Eigen::Vector3d q = oc + t * d;
          if (q.z() <= 0.0) best.Offer(t, q / radius);
        }
      }
      OfferDisk(oc, d, 0.0, r_in, r, &best);
      return best.Result(d, n);
    }
    case ShapeKind::kOpenCylinder: {
      // Outer side, inner side above the bottom, rim annulus, outer bottom and
      // inner bottom.
      const double r = p.half.x(), r_in = r - p.thickness_m, hh = p.half.z();
      const double floor_z = -hh + p.thickness_m;
      Nearest best;
      for (double radius : {r, r_in}) {
        double t0, t1;
        if (!QuadricRoots(o, d, radius, /*planar=*/true, &t0, &t1)) continue;
        for (double t : {t0, t1}) {
          const Eigen::Vector3d q = o + t * d;
          if (q.z() <= hh && q.z() >= (radius == r ? -hh : floor_z))
            best.Offer(t, Eigen::Vector3d(q.x(), q.y(), 0.0) / radius);
        }
      }
      OfferDisk(o, d, hh, r_in, r, &best);
      OfferDisk(o, d, -hh, 0.0, r, &best);
      OfferDisk(o, d, floor_z, 0.0, r_in, &best);
      return best.Result(d, n);
    }
    case ShapeKind::kEllipsoid: {
      // The unit sphere in coordinates scaled by the semi-axes.
      const Eigen::Vector3d inv = p.half.cwiseInverse();
      double t0, t1;
      if (!QuadricRoots(o.cwiseProduct(inv), d.cwiseProduct(inv), 1.0,
                        /*planar=*/false, &t0, &t1)) {
        return kInf;
      }
      Nearest best;
      best.Offer(t0, (o + t0 * d).cwiseProduct(inv).cwiseProduct(inv));
      best.n.normalize();
      return best.Result(d, n);
    }
    case ShapeKind::kCompound:
      return kInf;  // compounds are made of other primitives
  }
  return kInf;
}

// The slab test against a world-aligned box; t (or kInf) and the outward
// normal.
double IntersectBlock(const Block& b, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d, Eigen::Vector3d* n) {
  Primitive box;
  box.half = 0.5 * (b.hi - b.lo);
  return IntersectLocal(box, o - 0.5 * (b.lo + b.hi), d, n);
}

// Precomputed per-object data for one view.
struct ViewObject {
  Eigen::Matrix3d world_to_local;  // R_z(-yaw)
  Eigen::Vector3d origin_local;    // the camera centre in the object frame
  cv::Rect screen;                 // pixels whose rays can hit the object
};

struct View {
  const World* world = nullptr;
  bool distorted = false;
  Eigen::Isometry3d camera_to_world;
  CameraIntrinsics k;
  std::vector<ViewObject> objects;
};

// The pixel rectangle covering the projection of a primitive's bounding box
// (whole image when a corner is behind the camera).
cv::Rect ScreenRect(const Primitive& p,
                    const Eigen::Isometry3d& world_to_camera,
                    const CameraIntrinsics& k) {
  const cv::Rect full(0, 0, k.width, k.height);
  const Eigen::Matrix3d r = PrimitiveRotation(p);
  double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(i & 1 ? p.half.x() : -p.half.x(),
                                 i & 2 ? p.half.y() : -p.half.y(),
                                 i & 4 ? p.half.z() : -p.half.z());
    // Every shape fits in its box; a 1 % margin covers rounding.
    const Eigen::Vector3d c =
        world_to_camera * (p.center + r * (corner * 1.01));
    if (c.z() < 0.02) return full;
    const Eigen::Vector2d uv = k.Project(c);
    u0 = std::min(u0, uv.x());
    v0 = std::min(v0, uv.y());
    u1 = std::max(u1, uv.x());
    v1 = std::max(v1, uv.y());
  }
  // Distortion can bend the outline: widen by a few pixels.
  const int x0 = static_cast<int>(std::floor(u0)) - 3,
            y0 = static_cast<int>(std::floor(v0)) - 3;
  const int x1 = static_cast<int>(std::ceil(u1)) + 3,
            y1 = static_cast<int>(std::ceil(v1)) + 3;
  return cv::Rect(x0, y0, std::max(0, x1 - x0 + 1), std::max(0, y1 - y0 + 1)) &
         full;
}

View MakeView(const World& world, const Eigen::Isometry3d& world_to_camera,
              const CameraIntrinsics& k) {
  View view;
  view.world = &world;
  view.camera_to_world = world_to_camera.inverse();
  view.k = k;
  view.distorted = k.HasDistortion();
  const Eigen::Vector3d origin = view.camera_to_world.translation();
  for (const Primitive& p : world.objects) {
    ViewObject vo;
    vo.world_to_local = p.rotated ? Eigen::Matrix3d(p.rotation.transpose())
                                  : YawMatrix(-p.yaw_rad);
    vo.origin_local = vo.world_to_local * (origin - p.center);
    vo.screen = ScreenRect(p, world_to_camera, k);
    view.objects.push_back(vo);
  }
  return view;
}

// The world direction of the ray through pixel (u, v), scaled so that its
// camera-frame z is 1.
Eigen::Vector3d PixelRay(const View& view, int u, int v) {
  Eigen::Vector3d dir_cam;
  if (view.distorted) {
    dir_cam = view.k.BackProject(Eigen::Vector2d(u, v), 1.0);
  } else {
    dir_cam = Eigen::Vector3d((u - view.k.cx) / view.k.fx,
                              (v - view.k.cy) / view.k.fy, 1.0);
  }
  return view.camera_to_world.linear() * dir_cam;
}

// The nearest hit along the ray of pixel (u, v). When `any_hit` is given, every
// object whose surface the ray meets (occluded or not) gets its flag set.
Hit CastPixel(const View& view, int u, int v, std::vector<char>* any_hit) {
  const World& w = *view.world;
  const Eigen::Vector3d o = view.camera_to_world.translation();
  const Eigen::Vector3d d = PixelRay(view, u, v);
  Hit hit;
  hit.ray = d;
  // Floor z = 0, wall y = wall_y, table top z = h inside its rectangle.
  if (std::abs(d.z()) > 1e-15) {
    const double t = -o.z() / d.z();
    if (t > kEps && t < hit.t) {
      hit.t = t;
      hit.surface = kFloor;
      hit.normal = Eigen::Vector3d(0, 0, d.z() < 0 ? 1.0 : -1.0);
    }
    const double tt = (w.table_height_m - o.z()) / d.z();
    if (tt > kEps && tt < hit.t) {
      const Eigen::Vector3d q = o + tt * d;
      if (std::abs(q.x()) <= w.table_half_x_m &&
          std::abs(q.y()) <= w.table_half_y_m) {
        hit.t = tt;
        hit.surface = kTable;
        hit.normal = Eigen::Vector3d(0, 0, d.z() < 0 ? 1.0 : -1.0);
      }
    }
  }
  if (std::abs(d.y()) > 1e-15) {
    const double t = (w.wall_y_m - o.y()) / d.y();
    if (t > kEps && t < hit.t) {
      hit.t = t;
      hit.surface = kWall;
      hit.normal = Eigen::Vector3d(0, d.y() > 0 ? -1.0 : 1.0, 0);
    }
  }
  for (size_t j = 0; j < w.blocks.size(); ++j) {
    Eigen::Vector3d n;
    const double t = IntersectBlock(w.blocks[j], o, d, &n);
    if (t < hit.t) {
      hit.t = t;
      hit.surface = kBlock;
      hit.block = static_cast<int>(j);
      hit.normal = n;
    }
  }
  for (size_t i = 0; i < w.objects.size(); ++i) {
    const ViewObject& vo = view.objects[i];
    if (!vo.screen.contains(cv::Point(u, v))) continue;
    Eigen::Vector3d n;
    const Eigen::Vector3d dl = vo.world_to_local * d;
    const double t = IntersectLocal(w.objects[i], vo.origin_local, dl, &n);
    if (t == kInf) continue;
    if (any_hit != nullptr) (*any_hit)[ObjectOf(w, static_cast<int>(i))] = 1;
    if (t < hit.t) {
      hit.t = t;
      hit.surface = kFirstObject + static_cast<int>(i);
      hit.normal = vo.world_to_local.transpose() * n;
      hit.local = vo.origin_local + t * dl;
    }
  }
  if (hit.surface >= kFloor && hit.surface <= kBlock) hit.local = o + hit.t * d;
  return hit;
}

int LabelOfSurface(const World& w, int surface) {
  if (surface == kTable) return 1;
  if (surface >= kFirstObject) return ObjectOf(w, surface - kFirstObject) + 2;
  return 0;
}

// ---------------------------------------------------------------------------------------------------------
// Appearance.

uint32_t Hash3(int x, int y, int z, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B1u;
  h ^= static_cast<uint32_t>(x) * 0x85EBCA77u;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<uint32_t>(y) * 0xC2B2AE3Du;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<uint32_t>(z) * 0x27D4EB2Fu;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return h;
}

double LatticeValue(int x, int y, int z, uint32_t seed) {
  return (Hash3(x, y, z, seed) & 0xFFFFFF) / 16777215.0;
}

// Smooth value noise in [0, 1] at `p` (units of the lattice spacing).
double ValueNoise(const Eigen::Vector3d& p, uint32_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()),
               fz = std::floor(p.z());
  const int x = static_cast<int>(fx), y = static_cast<int>(fy),
            z = static_cast<int>(fz);
  auto smooth = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double tx = smooth(p.x() - fx), ty = smooth(p.y() - fy),
               tz = smooth(p.z() - fz);
  double acc = 0.0;
  for (int i = 0; i < 8; ++i) {
    const int dx = i & 1, dy = (i >> 1) & 1, dz = (i >> 2) & 1;
    const double wgt =
        (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty) * (dz ? tz : 1 - tz);
    acc += wgt * LatticeValue(x + dx, y + dy, z + dz, seed);
  }
  return acc;
}

// The blend factor between a surface's two colours at texture coordinates `q`.
double TextureBlend(TextureKind texture, const Eigen::Vector3d& q, double scale,
                    uint32_t seed, bool vertical) {
  switch (texture) {
    case TextureKind::kPlain:
      return 0.0;
    case TextureKind::kStripes: {
      const double c = vertical ? q.z() : q.x();
      return static_cast<int64_t>(std::floor(c / scale + 0.37)) & 1 ? 1.0 : 0.0;
    }
    case TextureKind::kChecker: {
      const Eigen::Vector3d s = q / scale + Eigen::Vector3d::Constant(0.37);
      const int64_t sum = static_cast<int64_t>(std::floor(s.x())) +
                          static_cast<int64_t>(std::floor(s.y())) +
                          static_cast<int64_t>(std::floor(s.z()));
      return sum & 1 ? 1.0 : 0.0;
    }
    case TextureKind::kNoise: {
      const double n = 0.65 * ValueNoise(q / scale, seed) +
                       0.35 * ValueNoise(q / (0.35 * scale), seed + 1);
      return std::clamp(1.6 * (n - 0.5) + 0.5, 0.0, 1.0);
    }
  }
  return 0.0;
}

Eigen::Vector3d Mix(const Rgb8& a, const Rgb8& b, double t) {
  return (1.0 - t) * Eigen::Vector3d(a.r, a.g, a.b) +
         t * Eigen::Vector3d(b.r, b.g, b.b);
}

// Linear RGB (0..255, before noise) of a hit.
Eigen::Vector3d Shade(const World& w, const Hit& hit) {
  if (hit.surface == kNoSurface) return Eigen::Vector3d::Zero();
  Eigen::Vector3d albedo;
  if (hit.surface >= kFirstObject) {
    const Primitive& p = w.objects[hit.surface - kFirstObject];
    albedo = Mix(p.color, p.color2,
                 TextureBlend(p.texture, hit.local, p.texture_scale_m,
                              p.texture_seed, true));
  } else {
    const Surface& s = hit.surface == kTable   ? w.table
                       : hit.surface == kWall  ? w.wall
                       : hit.surface == kBlock ? w.blocks[hit.block].look
                                               : w.floor;
    Eigen::Vector3d q = hit.local;
    if (hit.surface == kWall)
      q = Eigen::Vector3d(q.x(), q.z(), 0.0);  // wall pattern in its own plane
    albedo = Mix(
        s.color, s.color2,
        TextureBlend(s.texture, q, s.texture_scale_m, s.texture_seed, false));
  }
  const double lambert = std::max(0.0, hit.normal.dot(w.light_dir));
  return albedo * (w.ambient + (1.0 - w.ambient) * lambert);
}

// ---------------------------------------------------------------------------------------------------------
// Rendering one view.

struct RenderOutput {
  cv::Mat labels;  // CV_32SC1
  cv::Mat depth;   // CV_32FC1, exact z, 0 = nothing
  cv::Mat cosine;  // CV_32FC1, |cos| between the ray and the normal
  cv::Mat shaded;  // CV_32FC3 linear RGB, when asked
  std::vector<int>
      visible;  // per object: pixels where it is the nearest surface
  std::vector<int> unoccluded;  // per object: pixels whose ray meets it at all
};

RenderOutput RenderView(const World& w,
                        const Eigen::Isometry3d& world_to_camera,
                        const CameraIntrinsics& k, bool shade) {
  const View view = MakeView(w, world_to_camera, k);
  RenderOutput out;
  out.labels.create(k.height, k.width, CV_32SC1);
  out.depth.create(k.height, k.width, CV_32FC1);
  out.cosine.create(k.height, k.width, CV_32FC1);
  if (shade) out.shaded.create(k.height, k.width, CV_32FC3);
  const int objects = ObjectCount(w);
  out.visible.assign(objects, 0);
  out.unoccluded.assign(objects, 0);
  std::vector<char> any_hit(objects, 0);
  for (int v = 0; v < k.height; ++v) {
    int* label_row = out.labels.ptr<int>(v);
    float* depth_row = out.depth.ptr<float>(v);
    float* cos_row = out.cosine.ptr<float>(v);
    for (int u = 0; u < k.width; ++u) {
      std::fill(any_hit.begin(), any_hit.end(), 0);
      const Hit hit = CastPixel(view, u, v, &any_hit);
      for (size_t i = 0; i < any_hit.size(); ++i)
        out.unoccluded[i] += any_hit[i];
      label_row[u] = LabelOfSurface(w, hit.surface);
      if (hit.surface >= kFirstObject) ++out.visible[label_row[u] - 2];
      if (hit.surface == kNoSurface) {
        depth_row[u] = 0.0f;
        cos_row[u] = 0.0f;
      } else {
        depth_row[u] = static_cast<float>(hit.t);
        cos_row[u] = static_cast<float>(std::abs(hit.normal.dot(hit.ray)) /
                                        hit.ray.norm());
      }
      if (shade) {
        const Eigen::Vector3d c = Shade(w, hit);
        out.shaded.at<cv::Vec3f>(v, u) = cv::Vec3f(c.x(), c.y(), c.z());
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------------
// Layout sampling.

// Footprint of a primitive on the table plane: an oriented rectangle (boxes) or
// a circle.
bool FootprintsOverlap(const Primitive& a, const Primitive& b) {
  const Eigen::Vector2d ca = a.center.head<2>(), cb = b.center.head<2>();
  const bool a_round = a.shape != ShapeKind::kBox,
             b_round = b.shape != ShapeKind::kBox;
  if (a_round && b_round) return (ca - cb).norm() < a.half.x() + b.half.x();
  if (a_round != b_round) {
    const Primitive& box = a_round ? b : a;
    const Primitive& round = a_round ? a : b;
    const Eigen::Rotation2Dd to_local(-box.yaw_rad);
    const Eigen::Vector2d q =
        to_local * (round.center.head<2>() - box.center.head<2>());
    const Eigen::Vector2d clamped(
        std::clamp(q.x(), -box.half.x(), box.half.x()),
        std::clamp(q.y(), -box.half.y(), box.half.y()));
    return (q - clamped).norm() < round.half.x();
  }
  // Two oriented rectangles: separating axis test over the four edge normals.
  const std::array<const Primitive*, 2> boxes = {&a, &b};
  for (const Primitive* axis_box : boxes) {
    for (int k = 0; k < 2; ++k) {
      const double ang = axis_box->yaw_rad + k * kPi / 2;
      const Eigen::Vector2d axis(std::cos(ang), std::sin(ang));
      double proj[2][2];
      for (int j = 0; j < 2; ++j) {
        const Primitive& p = *boxes[j];
        const Eigen::Vector2d ex(std::cos(p.yaw_rad), std::sin(p.yaw_rad));
        const Eigen::Vector2d ey(-std::sin(p.yaw_rad), std::cos(p.yaw_rad));
        const double c = axis.dot(p.center.head<2>());
        const double r = p.half.x() * std::abs(axis.dot(ex)) +
                         p.half.y() * std::abs(axis.dot(ey));
        proj[j][0] = c - r;
        proj[j][1] = c + r;
      }
      if (proj[0][1] <= proj[1][0] || proj[1][1] <= proj[0][0]) return false;
    }
  }
  return true;
}

bool Collide(const Primitive& a, const Primitive& b) {
  const double a0 = a.center.z() - a.half.z(), a1 = a.center.z() + a.half.z();
  const double b0 = b.center.z() - b.half.z(), b1 = b.center.z() + b.half.z();
  if (a1 <= b0 + 1e-9 || b1 <= a0 + 1e-9) return false;
  return FootprintsOverlap(a, b);
}

// The radius of the smallest circle around the centre holding the footprint.
double FootprintRadius(const Primitive& p) {
  return p.shape == ShapeKind::kBox ? p.half.head<2>().norm() : p.half.x();
}

bool FootprintInsideTable(const Primitive& p, const World& w, double margin) {
  const Eigen::Vector2d c = p.center.head<2>();
  double ex, ey;
  if (p.shape == ShapeKind::kBox) {
    const double cs = std::abs(std::cos(p.yaw_rad)),
                 sn = std::abs(std::sin(p.yaw_rad));
    ex = p.half.x() * cs + p.half.y() * sn;
    ey = p.half.x() * sn + p.half.y() * cs;
  } else {
    ex = ey = p.half.x();
  }
  return std::abs(c.x()) + ex <= w.table_half_x_m - margin &&
         std::abs(c.y()) + ey <= w.table_half_y_m - margin;
}

// True when the footprint of `top` lies inside the top face of box `base`.
bool SupportedBy(const Primitive& top, const Primitive& base) {
  const Eigen::Rotation2Dd to_local(-base.yaw_rad);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d corner(i & 1 ? top.half.x() : -top.half.x(),
                                 i & 2 ? top.half.y() : -top.half.y());
    const Eigen::Vector2d q =
        to_local *
        (top.center.head<2>() + Eigen::Rotation2Dd(top.yaw_rad) * corner -
         base.center.head<2>());
    if (std::abs(q.x()) > base.half.x() || std::abs(q.y()) > base.half.y())
      return false;
  }
  return true;
}

// Every bounding-box corner in front of the camera and at least `margin_px`
// inside the image.
bool InsideImage(const Primitive& p, const Eigen::Isometry3d& world_to_camera,
                 const CameraIntrinsics& k, double margin_px) {
  const Eigen::Matrix3d r = YawMatrix(p.yaw_rad);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(i & 1 ? p.half.x() : -p.half.x(),
                                 i & 2 ? p.half.y() : -p.half.y(),
                                 i & 4 ? p.half.z() : -p.half.z());
    const Eigen::Vector3d c = world_to_camera * (p.center + r * corner);
    if (c.z() < 0.1) return false;
    const Eigen::Vector2d uv = k.Project(c);
    if (uv.x() < margin_px || uv.y() < margin_px ||
        uv.x() > k.width - 1 - margin_px || uv.y() > k.height - 1 - margin_px) {
      return false;
    }
  }
  return true;
}

constexpr std::array<Rgb8, 11> kObjectPalette = {{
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
}};
constexpr std::array<Rgb8, 3> kTablePalette = {
    {{170, 130, 90}, {150, 150, 145}, {195, 175, 145}}};
constexpr std::array<Rgb8, 3> kWallPalette = {
    {{215, 210, 200}, {180, 195, 210}, {205, 200, 170}}};
constexpr std::array<Rgb8, 3> kFloorPalette = {
    {{110, 100, 90}, {135, 135, 145}, {90, 75, 60}}};

}  // namespace

double ColorDistance(const Rgb8& a, const Rgb8& b) {
  return (Eigen::Vector3d(a.r, a.g, a.b) - Eigen::Vector3d(b.r, b.g, b.b))
      .norm();
}

// The texture's second colour: the base moved towards white or black.
Rgb8 SecondColor(const Rgb8& c, Rng& rng) {
  const double lum = 0.3 * c.r + 0.59 * c.g + 0.11 * c.b;
  const double t = rng.Uniform(0.3, 0.5);
  const double target = lum > 128 ? 0.0 : 255.0;
  auto mix = [&](uint8_t v) {
    return static_cast<uint8_t>(std::lround((1 - t) * v + t * target));
  };
  return {mix(c.r), mix(c.g), mix(c.b)};
}

namespace {

TextureKind RandomTexture(Rng& rng, bool textures) {
  if (!textures) return TextureKind::kPlain;
  const double u = rng.Uniform();
  if (u < 0.4) return TextureKind::kPlain;
  if (u < 0.6) return TextureKind::kStripes;
  if (u < 0.8) return TextureKind::kChecker;
  return TextureKind::kNoise;
}

}  // namespace

Surface RandomSurface(const Rgb8& color, Rng& rng, bool textures,
                      double scale_lo, double scale_hi,
                      std::initializer_list<TextureKind> kinds) {
  Surface s;
  s.color = color;
  s.color2 = SecondColor(color, rng);
  // Background surfaces get a gentler second colour.
  s.color2 = {static_cast<uint8_t>((s.color.r + s.color2.r) / 2),
              static_cast<uint8_t>((s.color.g + s.color2.g) / 2),
              static_cast<uint8_t>((s.color.b + s.color2.b) / 2)};
  const int pick = rng.UniformInt(0, static_cast<int>(kinds.size()) - 1);
  s.texture = textures ? *(kinds.begin() + pick) : TextureKind::kPlain;
  s.texture_scale_m = rng.Uniform(scale_lo, scale_hi);
  s.texture_seed = static_cast<uint32_t>(rng.UniformInt(0, 1 << 30));
  return s;
}

double Rad(double deg) { return deg * kPi / 180.0; }

void DrawLightAndPose(Rng& rng, const synth::CameraPoseOptions& cam, World& w,
                      CameraPose& pose) {
  // One draw per statement, so that the order does not depend on the
  // compiler's evaluation order of arguments.
  const double light_y = rng.Uniform(-0.8, -0.2);
  const double light_x = rng.Uniform(-0.6, 0.6);
  w.light_dir = Eigen::Vector3d(light_x, light_y, 1.0).normalized();
  w.ambient = rng.Uniform(0.3, 0.4);
  pose.distance_m = rng.Uniform(cam.min_distance_m, cam.max_distance_m);
  pose.pitch_rad = Rad(rng.Uniform(cam.min_pitch_deg, cam.max_pitch_deg));
  pose.azimuth_rad =
      Rad(rng.Uniform(-cam.max_azimuth_deg, cam.max_azimuth_deg));
  pose.roll_rad = Rad(rng.Uniform(-cam.max_roll_deg, cam.max_roll_deg));
  const double target_y = rng.Uniform(-1.0, 1.0);
  const double target_x = rng.Uniform(-1.0, 1.0);
  pose.target_xy =
      Eigen::Vector2d(target_x, target_y) * cam.max_target_offset_m;
}

bool PixelOnHorizontalPlane(const Eigen::Isometry3d& world_to_camera,
                            const CameraIntrinsics& k, double u, double v,
                            double z, Eigen::Vector2d* xy) {
  const Eigen::Isometry3d cam_to_world = world_to_camera.inverse();
  const Eigen::Vector3d d =
      cam_to_world.linear() * k.BackProject(Eigen::Vector2d(u, v), 1.0);
  const Eigen::Vector3d o = cam_to_world.translation();
  if (std::abs(d.z()) < 1e-12) return false;
  const double t = (z - o.z()) / d.z();
  if (t <= 0) return false;
  *xy = (o + t * d).head<2>();
  return true;
}

namespace {

// One attempt at placing every object; false when some object found no place.
bool PlaceObjects(World& w, const Eigen::Isometry3d& world_to_color,
                  const synth::SceneOptions& options, int count, Rng& rng) {
  const CameraIntrinsics& k = options.sensors.color;
  const double h = w.table_height_m;
  std::vector<int> used_colors;
  for (int i = 0; i < count; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 60 && !placed; ++attempt) {
      Primitive p;
      const double shape_u = rng.Uniform();
      p.shape = shape_u < 0.45  ? ShapeKind::kBox
                : shape_u < 0.8 ? ShapeKind::kCylinder
                                : ShapeKind::kSphere;
      p.yaw_rad = rng.Uniform(0.0, kPi);
      switch (p.shape) {
        case ShapeKind::kBox: {
          // One draw per statement: the evaluation order of a call's
          // arguments is unspecified, so draws inside one call gave other
          // scenes with clang than with g++. z, y, x is the order g++ used,
          // which keeps every scene measured so far.
          const double height_m = rng.Uniform(0.05, 0.25);
          const double depth_m = rng.Uniform(0.06, 0.18);
          const double width_m = rng.Uniform(0.07, 0.22);
          p.half = 0.5 * Eigen::Vector3d(width_m, depth_m, height_m);
          break;
        }
        case ShapeKind::kCylinder: {
          const double r = rng.Uniform(0.035, 0.07);
          p.half = Eigen::Vector3d(r, r, 0.5 * rng.Uniform(0.07, 0.24));
          break;
        }
        case ShapeKind::kSphere: {
          const double r = rng.Uniform(0.045, 0.085);
          p.half = Eigen::Vector3d(r, r, r);
          break;
        }
        default:  // GenerateScene draws only the three shapes above
          break;
      }
      // Where it goes: stacked on a box, touching an earlier object, or
      // anywhere in view on the table.
      std::vector<int> boxes_on_table, on_table;
      for (size_t j = 0; j < w.objects.size(); ++j) {
        if (w.objects[j].resting_on != 1) continue;
        on_table.push_back(static_cast<int>(j));
        if (w.objects[j].shape == ShapeKind::kBox)
          boxes_on_table.push_back(static_cast<int>(j));
      }
      const double mode_u = rng.Uniform();
      const double dir_angle = rng.Uniform(0.0, 2 * kPi);
      const double offset_u = rng.Uniform(-1.0, 1.0),
                   offset_v = rng.Uniform(-1.0, 1.0);
      const double pix_u = rng.Uniform(0.15, 0.85),
                   pix_v = rng.Uniform(0.35, 0.9);
      if (p.shape == ShapeKind::kBox && !boxes_on_table.empty() &&
          mode_u < options.stacking_probability) {
        const Primitive& base = w.objects[boxes_on_table[rng.UniformInt(
            0, static_cast<int>(boxes_on_table.size()) - 1)]];
        p.half.x() = base.half.x() * rng.Uniform(0.5, 0.85);
        p.half.y() = base.half.y() * rng.Uniform(0.5, 0.85);
        p.half.z() = 0.5 * rng.Uniform(0.04, 0.14);
        p.yaw_rad = base.yaw_rad + rng.Uniform(-0.3, 0.3);
        const Eigen::Vector2d shift =
            Eigen::Rotation2Dd(base.yaw_rad) *
            Eigen::Vector2d(offset_u * 0.15 * base.half.x(),
                            offset_v * 0.15 * base.half.y());
        p.center = Eigen::Vector3d(
            base.center.x() + shift.x(), base.center.y() + shift.y(),
            base.center.z() + base.half.z() + p.half.z());
        p.resting_on = 2 + static_cast<int>(&base - w.objects.data());
        if (!SupportedBy(p, base)) continue;
      } else {
        const double base_z = h + p.half.z();
        if (!on_table.empty() && mode_u < options.stacking_probability +
                                              options.touching_probability) {
          // Touching: the smallest centre distance along a direction at which
          // the footprints separate, by bisection, plus half a millimetre.
          const Primitive& other = w.objects[on_table[rng.UniformInt(
              0, static_cast<int>(on_table.size()) - 1)]];
          const Eigen::Vector2d dir(std::cos(dir_angle), std::sin(dir_angle));
          double lo = 0.0,
                 hi = FootprintRadius(other) + FootprintRadius(p) + 0.01;
          for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi);
            p.center =
                Eigen::Vector3d(other.center.x() + mid * dir.x(),
                                other.center.y() + mid * dir.y(), base_z);
            (FootprintsOverlap(p, other) ? lo : hi) = mid;
          }
          const double dist = hi + 0.0005;
          p.center = Eigen::Vector3d(other.center.x() + dist * dir.x(),
                                     other.center.y() + dist * dir.y(), base_z);
        } else {
          Eigen::Vector2d xy;
          if (!PixelOnHorizontalPlane(world_to_color, k, pix_u * (k.width - 1),
                                      pix_v * (k.height - 1), h, &xy)) {
            continue;
          }
          p.center = Eigen::Vector3d(xy.x(), xy.y(), base_z);
        }
        if (!FootprintInsideTable(p, w, 0.01)) continue;
      }
      bool collides = false;
      for (const Primitive& q : w.objects) collides = collides || Collide(p, q);
      if (collides || !InsideImage(p, world_to_color, k, 3.0)) continue;
      // Appearance: a palette colour not yet used that stands out from the
      // table.
      int color_index = -1;
      for (int c = 0; c < 30 && color_index < 0; ++c) {
        const int idx =
            rng.UniformInt(0, static_cast<int>(kObjectPalette.size()) - 1);
        const bool used = std::find(used_colors.begin(), used_colors.end(),
                                    idx) != used_colors.end();
        if ((!used || c > 20) &&
            ColorDistance(kObjectPalette[idx], w.table.color) > 70.0)
          color_index = idx;
      }
      if (color_index < 0) color_index = 0;
      used_colors.push_back(color_index);
      p.color = kObjectPalette[color_index];
      p.color2 = SecondColor(p.color, rng);
      p.texture = RandomTexture(rng, options.textures);
      p.texture_scale_m = rng.Uniform(0.015, 0.04);
      p.texture_seed = static_cast<uint32_t>(rng.UniformInt(0, 1 << 30));
      w.objects.push_back(p);
      placed = true;
    }
    if (!placed) return false;
  }
  return true;
}

// Renders the labels at `k` and checks every object's fairness constraints.
bool MeetsConstraints(const World& w, const Eigen::Isometry3d& world_to_color,
                      const CameraIntrinsics& k,
                      const synth::SceneOptions& options) {
  const RenderOutput r = RenderView(w, world_to_color, k, /*shade=*/false);
  const double min_pixels = options.min_object_pixels *
                            (static_cast<double>(k.width) * k.height) /
                            (640.0 * 480.0);
  for (size_t i = 0; i < w.objects.size(); ++i) {
    if (r.visible[i] < min_pixels || r.unoccluded[i] == 0) return false;
    if (r.visible[i] < options.min_visible_fraction * r.unoccluded[i])
      return false;
  }
  return true;
}

}  // namespace

Eigen::Vector4d PlaneInCamera(const Eigen::Vector3d& n_world, double d_world,
                              const Eigen::Isometry3d& world_to_cam) {
  const Eigen::Vector3d n = world_to_cam.linear() * n_world;
  double d = d_world - n.dot(world_to_cam.translation());
  Eigen::Vector4d out(n.x(), n.y(), n.z(), d);
  if (d < 0) out = -out;
  return out;
}

Eigen::Matrix3d PrimitiveRotation(const Primitive& p) {
  return p.rotated ? p.rotation : YawMatrix(p.yaw_rad);
}

int ObjectOf(const World& w, int i) {
  const int object = w.objects[i].object;
  return object < 0 ? i : object;
}

int ObjectCount(const World& w) {
  int count = 0;
  for (int i = 0; i < static_cast<int>(w.objects.size()); ++i)
    count = std::max(count, ObjectOf(w, i) + 1);
  return count;
}

Visibility RenderVisibility(const World& w,
                            const Eigen::Isometry3d& world_to_camera,
                            const CameraIntrinsics& k) {
  RenderOutput r = RenderView(w, world_to_camera, k, /*shade=*/false);
  return {std::move(r.visible), std::move(r.unoccluded)};
}

// ---------------------------------------------------------------------------------------------------------

Rng::Rng(uint64_t seed) : engine_(seed) {}

double Rng::Uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double Rng::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

int Rng::UniformInt(int lo, int hi) {
  const int n = hi - lo + 1;
  return lo + std::min(n - 1, static_cast<int>(Uniform() * n));
}

bool Rng::Bernoulli(double p) { return Uniform() < p; }

double Rng::Normal() {
  if (has_cached_normal_) {
    has_cached_normal_ = false;
    return cached_normal_;
  }
  const double u1 = 1.0 - Uniform();  // (0, 1]
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  cached_normal_ = r * std::sin(2.0 * kPi * u2);
  has_cached_normal_ = true;
  return r * std::cos(2.0 * kPi * u2);
}

double Rng::ApproxNormal() {
  const uint64_t bits = engine_();
  const double sum =
      static_cast<double>((bits & 0xFFFF) + ((bits >> 16) & 0xFFFF) +
                          ((bits >> 32) & 0xFFFF) + ((bits >> 48) & 0xFFFF)) +
      2.0;  // four uniforms on (k + 0.5) / 65536
  // Mean 2, variance 4 / 12 for four U(0, 1).
  return (sum / 65536.0 - 2.0) * std::sqrt(3.0);
}

uint64_t MixSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Eigen::Isometry3d WorldToCamera(const World& world, const CameraPose& pose) {
  const Eigen::Vector3d target(pose.target_xy.x(), pose.target_xy.y(),
                               world.table_height_m);
  const Eigen::Vector3d f0(
      std::sin(pose.azimuth_rad) * std::cos(pose.pitch_rad),
      std::cos(pose.azimuth_rad) * std::cos(pose.pitch_rad),
      -std::sin(pose.pitch_rad));
  Eigen::Vector3d centre = target - pose.distance_m * f0;
  centre.z() += pose.height_offset_m;
  const Eigen::Vector3d f = (target - centre).normalized();
  Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Vector3d down = f.cross(right);
  const Eigen::AngleAxisd roll(pose.roll_rad, f);
  right = roll * right;
  down = roll * down;
  Eigen::Isometry3d cam_to_world = Eigen::Isometry3d::Identity();
  cam_to_world.linear().col(0) = right;
  cam_to_world.linear().col(1) = down;
  cam_to_world.linear().col(2) = f;
  cam_to_world.translation() = centre;
  return cam_to_world.inverse();
}

LayoutSampler::LayoutSampler(const synth::SceneOptions& options)
    : options_(options), rng_(MixSeed(options.seed, 0)) {
  const CameraIntrinsics& k = options.sensors.color;
  // The constraints are checked first at about 320x240 (cheap), then at the
  // full size.
  check_scale_ = std::min(
      1.0,
      std::sqrt(320.0 * 240.0 / (static_cast<double>(k.width) * k.height)));
  count_ = rng_.UniformInt(options.min_objects, options.max_objects);
}

absl::StatusOr<Layout> LayoutSampler::Next(bool full_check) {
  const synth::SceneOptions& options = options_;
  Rng& rng = rng_;
  const int count = count_;
  const CameraIntrinsics& k = options.sensors.color;
  const CameraIntrinsics k_check = k.Scaled(check_scale_);
  const synth::CameraPoseOptions& cam = options.camera;
  while (attempts_ < options.max_layout_attempts) {
    ++attempts_;
    Layout layout;
    World& w = layout.world;
    w.table_half_x_m = rng.Uniform(0.5, 0.8);
    w.table_half_y_m = rng.Uniform(0.35, 0.5);
    w.table_height_m = rng.Uniform(0.72, 0.78);
    w.wall_y_m = w.table_half_y_m + rng.Uniform(0.15, 0.6);
    w.table = RandomSurface(
        kTablePalette[rng.UniformInt(0, 2)], rng, options.textures, 0.03, 0.08,
        {TextureKind::kPlain, TextureKind::kNoise, TextureKind::kChecker});
    w.wall = RandomSurface(
        kWallPalette[rng.UniformInt(0, 2)], rng, options.textures, 0.05, 0.12,
        {TextureKind::kPlain, TextureKind::kStripes, TextureKind::kNoise});
    w.floor = RandomSurface(
        kFloorPalette[rng.UniformInt(0, 2)], rng, options.textures, 0.15, 0.3,
        {TextureKind::kPlain, TextureKind::kChecker, TextureKind::kNoise});
    // One draw per statement, in the order g++ evaluated them (see above).
    CameraPose& pose = layout.pose;
    DrawLightAndPose(rng, cam, w, pose);
    const Eigen::Isometry3d world_to_color = WorldToCamera(w, pose);
    if (!PlaceObjects(w, world_to_color, options, count, rng)) continue;
    if (!MeetsConstraints(w, world_to_color, k_check, options)) continue;
    if (full_check && check_scale_ < 1.0 &&
        !MeetsConstraints(w, world_to_color, k, options))
      continue;
    return layout;
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "GenerateScene: no layout of ", count,
      " objects met min_object_pixels=", options.min_object_pixels,
      " and min_visible_fraction=", options.min_visible_fraction, " in ",
      options.max_layout_attempts, " attempts (seed ", options.seed,
      "); allow fewer objects or move the camera closer"));
}

bool MeetsConstraints(const synth::SyntheticScene& scene,
                      const synth::SceneOptions& options) {
  const CameraIntrinsics& k = scene.frame.color_intrinsics;
  const double min_pixels = options.min_object_pixels *
                            (static_cast<double>(k.width) * k.height) /
                            (640.0 * 480.0);
  for (const synth::SceneObject& o : scene.objects) {
    if (o.visible_pixel_count < min_pixels || o.unoccluded_pixel_count == 0)
      return false;
    if (o.visible_pixel_count <
        options.min_visible_fraction * o.unoccluded_pixel_count)
      return false;
  }
  return true;
}

synth::SyntheticScene RenderScene(const World& w,
                                  const Eigen::Isometry3d& world_to_color,
                                  const synth::SceneOptions& options,
                                  uint64_t noise_seed) {
  const synth::SensorRig& rig = options.sensors;
  const synth::NoiseOptions& noise = options.noise;
  synth::SyntheticScene scene;
  scene.world_to_color = world_to_color;
  scene.table_size_m =
      Eigen::Vector2d(2 * w.table_half_x_m, 2 * w.table_half_y_m);
  scene.table_height_m = w.table_height_m;
  Rng rng(noise_seed);

  // Colour camera: labels, colour, visibility.
  RenderOutput color_view =
      RenderView(w, world_to_color, rig.color, /*shade=*/true);
  scene.instance_labels = color_view.labels;
  cv::Mat rgb(rig.color.height, rig.color.width, CV_8UC3);
  for (int v = 0; v < rgb.rows; ++v) {
    const cv::Vec3f* src = color_view.shaded.ptr<cv::Vec3f>(v);
    cv::Vec3b* dst = rgb.ptr<cv::Vec3b>(v);
    for (int u = 0; u < rgb.cols; ++u) {
      for (int c = 0; c < 3; ++c) {
        double value = src[u][c];
        if (noise.enabled && noise.color_sigma > 0)
          value += noise.color_sigma * rng.ApproxNormal();
        dst[u][c] =
            static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
  }

  // Range camera: the colour view itself when registered, else its own render.
  const bool registered =
      rig.range_to_color.isApprox(Eigen::Isometry3d::Identity(), 1e-12) &&
      rig.range.width == rig.color.width &&
      rig.range.height == rig.color.height && rig.range.fx == rig.color.fx &&
      rig.range.fy == rig.color.fy && rig.range.cx == rig.color.cx &&
      rig.range.cy == rig.color.cy &&
      rig.range.distortion == rig.color.distortion;
  RenderOutput range_view_storage;
  if (!registered) {
    range_view_storage =
        RenderView(w, rig.range_to_color.inverse() * world_to_color, rig.range,
                   /*shade=*/false);
  }
  const RenderOutput& range_view = registered ? color_view : range_view_storage;
  scene.ideal_depth = range_view.depth.clone();
  cv::Mat depth = range_view.depth.clone();
  if (noise.enabled) {
    const cv::Mat& ideal = range_view.depth;
    const double cos_grazing = std::cos(Rad(noise.grazing_angle_deg));
    const double fb = noise.disparity_focal_px * noise.baseline_m;
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) {
        const double z = ideal.at<float>(v, u);
        // Draw the same number of numbers for every pixel, so that holes do not
        // shift later noise.
        const double u_edge = rng.Uniform(), u_drop = rng.Uniform(),
                     gauss = rng.Normal();
        if (z <= 0.0) continue;
        float& out = depth.at<float>(v, u);
        if (range_view.cosine.at<float>(v, u) < cos_grazing) {
          out = 0.0f;
          continue;
        }
        const double jump = noise.edge_jump_m + noise.edge_jump_relative * z;
        bool far_side = false, near_side = false;
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            const int nu = u + du, nv = v + dv;
            if ((du == 0 && dv == 0) || nu < 0 || nv < 0 || nu >= depth.cols ||
                nv >= depth.rows)
              continue;
            const double zn = ideal.at<float>(nv, nu);
            if (zn <= 0.0 || zn > z + jump) near_side = true;
            if (zn > 0.0 && zn < z - jump) far_side = true;
          }
        }
        if ((far_side && u_edge < noise.edge_hole_probability_far) ||
            (!far_side && near_side &&
             u_edge < noise.edge_hole_probability_near) ||
            u_drop < noise.dropout_probability) {
          out = 0.0f;
          continue;
        }
        double zn = z;
        if (rig.noise_model == synth::DepthNoiseModel::kKinect) {
          zn = z + noise.kinect_sigma_coeff_per_m * z * z * gauss;
          if (noise.disparity_step_px > 0 && zn > 0) {
            const double disparity = fb / zn;
            const double quantised =
                std::round(disparity / noise.disparity_step_px) *
                noise.disparity_step_px;
            zn = quantised > 0 ? fb / quantised : 0.0;
          }
        } else {
          zn = z + (noise.tof_sigma_m + noise.tof_sigma_relative * z) * gauss;
        }
        out = (zn < noise.min_range_m || zn > noise.max_range_m)
                  ? 0.0f
                  : static_cast<float>(zn);
      }
    }
  }

  RgbdFrame& frame = scene.frame;
  frame.color = rgb;
  frame.color_format = ColorFormat::kRgb8;
  frame.color_intrinsics = rig.color;
  frame.range_kind = RangeKind::kDepthImage;
  frame.depth = depth;
  frame.range_intrinsics = rig.range;
  frame.range_to_color = rig.range_to_color;

  // Ground truth: each object from its first primitive.
  const int object_count = ObjectCount(w);
  std::vector<int> first_primitive(object_count, -1);
  for (int j = static_cast<int>(w.objects.size()) - 1; j >= 0; --j)
    first_primitive[ObjectOf(w, j)] = j;
  for (int i = 0; i < object_count; ++i) {
    const Primitive& p = w.objects[first_primitive[i]];
    synth::SceneObject o;
    o.id = 2 + i;
    o.shape = p.shape;
    o.texture = p.texture;
    o.color = p.color;
    if (p.rotated) {
      Eigen::Isometry3d object_to_world = Eigen::Isometry3d::Identity();
      object_to_world.linear() = p.rotation;
      object_to_world.translation() = p.center;
      o.pose = world_to_color * object_to_world;
    } else {
      o.pose = world_to_color *
               (Eigen::Translation3d(p.center) *
                Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()));
    }
    o.wall_thickness_m = p.thickness_m;
    o.dimensions = 2.0 * p.half;
    o.resting_on = p.resting_on;
    o.visible_pixel_count = color_view.visible[i];
    o.unoccluded_pixel_count = color_view.unoccluded[i];
    o.visible_fraction = color_view.unoccluded[i] > 0
                             ? static_cast<double>(color_view.visible[i]) /
                                   color_view.unoccluded[i]
                             : 0.0;
    scene.objects.push_back(o);
  }
  std::vector<PixelBox> boxes(
      object_count, PixelBox{std::numeric_limits<int>::max(),
                             std::numeric_limits<int>::max(), -1, -1});
  for (int v = 0; v < scene.instance_labels.rows; ++v) {
    const int* row = scene.instance_labels.ptr<int>(v);
    for (int u = 0; u < scene.instance_labels.cols; ++u) {
      const int idx = row[u] - 2;
      if (idx < 0) continue;
      PixelBox& b = boxes[idx];
      b.x_min = std::min(b.x_min, u);
      b.y_min = std::min(b.y_min, v);
      b.x_max = std::max(b.x_max, u);
      b.y_max = std::max(b.y_max, v);
    }
  }
  for (size_t i = 0; i < boxes.size(); ++i) {
    scene.objects[i].box =
        scene.objects[i].visible_pixel_count > 0 ? boxes[i] : PixelBox{};
  }
  scene.planes.push_back({"table",
                          PlaneInCamera(Eigen::Vector3d::UnitZ(),
                                        -w.table_height_m, world_to_color),
                          /*label=*/1});
  scene.planes.push_back(
      {"wall",
       PlaneInCamera(-Eigen::Vector3d::UnitY(), w.wall_y_m, world_to_color),
       0});
  scene.planes.push_back(
      {"floor", PlaneInCamera(Eigen::Vector3d::UnitZ(), 0.0, world_to_color),
       0});
  return scene;
}

}  // namespace discern::synth_internal
