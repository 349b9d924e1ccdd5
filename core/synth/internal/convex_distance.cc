#include "core/synth/internal/convex_distance.h"

#include <array>
#include <cmath>

namespace discern::synth_internal {
namespace {

using synth::ShapeKind;

double Sign(double x) { return x < 0.0 ? -1.0 : 1.0; }

// The support point in the primitive's own frame along the local direction d.
Eigen::Vector3d LocalSupport(const Primitive& p, const Eigen::Vector3d& d) {
  const Eigen::Vector3d& h = p.half;
  const double dxy = d.head<2>().norm();
  switch (p.shape) {
    case ShapeKind::kBox:
      return Eigen::Vector3d(Sign(d.x()) * h.x(), Sign(d.y()) * h.y(),
                             Sign(d.z()) * h.z());
    case ShapeKind::kCylinder:
    case ShapeKind::kOpenCylinder: {
      Eigen::Vector3d s(0.0, 0.0, Sign(d.z()) * h.z());
      if (dxy > 1e-12) s.head<2>() = h.x() * d.head<2>() / dxy;
      return s;
    }
    case ShapeKind::kSphere:
      return h.x() * d.normalized();
    case ShapeKind::kEllipsoid: {
      const Eigen::Vector3d hd = h.cwiseProduct(d);
      return h.cwiseProduct(hd) / hd.norm();
    }
    case ShapeKind::kBowl: {
      // The solid lower hemisphere below the rim's plane z = +h.z.
      const Eigen::Vector3d centre(0.0, 0.0, h.z());
      if (d.z() <= 0.0) return centre + h.x() * d.normalized();
      Eigen::Vector3d s = centre;
      if (dxy > 1e-12) s.head<2>() = h.x() * d.head<2>() / dxy;
      return s;
    }
    case ShapeKind::kCompound:
      break;
  }
  return Eigen::Vector3d::Zero();
}

// The support point of the Minkowski difference a - b along d.
Eigen::Vector3d DifferenceSupport(const Primitive& a, const Primitive& b,
                                  const Eigen::Vector3d& d) {
  return SupportPoint(a, d) - SupportPoint(b, -d);
}

// A simplex of 1-4 points of the Minkowski difference.
struct Simplex {
  std::array<Eigen::Vector3d, 4> p;
  int n = 0;
};

// The point of triangle abc nearest the origin (Ericson, Real-Time Collision
// Detection, 5.1.5); `keep` receives the vertices (0 = a, 1 = b, 2 = c) of
// the feature it lies on.
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c,
                                  std::array<int, 3>* keep, int* kept) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const double d1 = -ab.dot(a), d2 = -ac.dot(a);
  if (d1 <= 0.0 && d2 <= 0.0) {
    *keep = {0, 0, 0};
    *kept = 1;
    return a;
  }
  const double d3 = -ab.dot(b), d4 = -ac.dot(b);
  if (d3 >= 0.0 && d4 <= d3) {
    *keep = {1, 0, 0};
    *kept = 1;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    *keep = {0, 1, 0};
    *kept = 2;
    return a + d1 / (d1 - d3) * ab;
  }
  const double d5 = -ab.dot(c), d6 = -ac.dot(c);
  if (d6 >= 0.0 && d5 <= d6) {
    *keep = {2, 0, 0};
    *kept = 1;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    *keep = {0, 2, 0};
    *kept = 2;
    return a + d2 / (d2 - d6) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    *keep = {1, 2, 0};
    *kept = 2;
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = va + vb + vc;
  *keep = {0, 1, 2};
  *kept = 3;
  if (std::abs(denom) < 1e-300) return a;
  return a + (vb / denom) * ab + (vc / denom) * ac;
}

// Replaces the simplex by the smallest sub-simplex holding its point nearest
// the origin and returns that point; zero (and n = 4) when the origin lies
// inside a tetrahedron.
Eigen::Vector3d ReduceSimplex(Simplex* s) {
  switch (s->n) {
    case 1:
      return s->p[0];
    case 2: {
      const Eigen::Vector3d a = s->p[0], ab = s->p[1] - s->p[0];
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0.0 ? -a.dot(ab) / len2 : 0.0;
      if (t <= 0.0) {
        s->n = 1;
        return a;
      }
      if (t >= 1.0) {
        s->p[0] = s->p[1];
        s->n = 1;
        return s->p[0];
      }
      return a + t * ab;
    }
    case 3: {
      std::array<int, 3> keep;
      int kept = 0;
      const Eigen::Vector3d v =
          ClosestOnTriangle(s->p[0], s->p[1], s->p[2], &keep, &kept);
      const std::array<Eigen::Vector3d, 3> old = {s->p[0], s->p[1], s->p[2]};
      for (int i = 0; i < kept; ++i) s->p[i] = old[keep[i]];
      s->n = kept;
      return v;
    }
    default: {
      // The faces the origin lies outside of (or all faces of a flat
      // tetrahedron); the nearest point over those faces.
      static constexpr int kFaces[4][4] = {
          {0, 1, 2, 3}, {0, 2, 3, 1}, {0, 3, 1, 2}, {1, 3, 2, 0}};
      double best = -1.0;
      Eigen::Vector3d best_v = Eigen::Vector3d::Zero();
      std::array<Eigen::Vector3d, 3> best_points;
      int best_kept = 0;
      for (const auto& f : kFaces) {
        const Eigen::Vector3d &a = s->p[f[0]], &b = s->p[f[1]], &c = s->p[f[2]],
                              &opposite = s->p[f[3]];
        const Eigen::Vector3d normal = (b - a).cross(c - a);
        const double side_origin = -a.dot(normal);
        const double side_opposite = (opposite - a).dot(normal);
        const bool flat = std::abs(side_opposite) < 1e-30;
        if (!flat && side_origin * side_opposite >= 0.0) continue;
        std::array<int, 3> keep;
        int kept = 0;
        const Eigen::Vector3d v = ClosestOnTriangle(a, b, c, &keep, &kept);
        if (best < 0.0 || v.squaredNorm() < best) {
          best = v.squaredNorm();
          best_v = v;
          const std::array<Eigen::Vector3d, 3> face = {a, b, c};
          for (int i = 0; i < kept; ++i) best_points[i] = face[keep[i]];
          best_kept = kept;
        }
      }
      if (best < 0.0) return Eigen::Vector3d::Zero();  // origin inside
      for (int i = 0; i < best_kept; ++i) s->p[i] = best_points[i];
      s->n = best_kept;
      return best_v;
    }
  }
}

}  // namespace

Eigen::Vector3d SupportPoint(const Primitive& p, const Eigen::Vector3d& dir) {
  const Eigen::Matrix3d r = PrimitiveRotation(p);
  return p.center + r * LocalSupport(p, r.transpose() * dir);
}

double ConvexDistance(const Primitive& a, const Primitive& b) {
  Simplex s;
  Eigen::Vector3d v = DifferenceSupport(
      a, b, a.center - b.center + Eigen::Vector3d(1e-9, 0, 0));
  s.p[0] = v;
  s.n = 1;
  for (int iteration = 0; iteration < 128; ++iteration) {
    const double v2 = v.squaredNorm();
    if (v2 < 1e-20) return 0.0;
    const Eigen::Vector3d w = DifferenceSupport(a, b, -v);
    // v . w / |v| is a lower bound on the distance, |v| an upper bound.
    if (v2 - v.dot(w) <= 1e-12 * v2 + 1e-18) return std::sqrt(v2);
    bool repeated = false;
    for (int i = 0; i < s.n; ++i)
      repeated = repeated || (s.p[i] - w).squaredNorm() < 1e-24;
    if (repeated) return std::sqrt(v2);
    s.p[s.n++] = w;
    const Eigen::Vector3d next = ReduceSimplex(&s);
    if (s.n == 4) return 0.0;
    // No progress: v is as near as the hulls get.
    if (next.squaredNorm() >= v2) return std::sqrt(v2);
    v = next;
  }
  return v.norm();
}

}  // namespace discern::synth_internal
