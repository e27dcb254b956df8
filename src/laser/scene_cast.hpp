// Ray casting against one primitive of a scene (internal to scene.cpp and scene_hit.cpp):
// each cast_* lowers `best` to the primitive's first hit in (min_t, best], if there is one.
// Inline here so that each user's loop inlines them as one tight function.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "chronoscan/laser/scene.hpp"

namespace chronoscan::laser::detail {
// Unnamed: each user gets its own copies, compiled (and inlined) exactly as one file would.
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Direction components smaller than this count as parallel to a slab or an axis.
constexpr double kParallel = 1e-15;

/// The first boundary of the solid interval [enter, exit] along the ray in (min_t, best]:
/// the entry point from outside, the exit point from inside.
inline void take_interval(double enter, double exit, double min_t, double& best) {
  if (enter > exit) return;
  if (enter > min_t) {
    if (enter <= best) best = enter;
  } else if (exit > min_t && exit <= best) {
    best = exit;
  }
}

/// Narrows [lo, hi] by the slab |o + t d| <= h; false if the ray misses it.
inline bool clip_slab(double o, double d, double h, double& lo, double& hi) {
  if (std::abs(d) < kParallel) return std::abs(o) <= h;
  const double inv = 1.0 / d;
  double t1 = (-h - o) * inv, t2 = (h - o) * inv;
  if (t1 > t2) std::swap(t1, t2);
  lo = std::max(lo, t1);
  hi = std::min(hi, t2);
  return lo <= hi;
}

void cast_plane(const Plane& p, const Vec3& o, const Vec3& d, double min_t, double& best) {
  const double denom = p.normal.dot(d);
  if (std::abs(denom) < kParallel) return;
  const double t = (p.offset - p.normal.dot(o)) / denom;
  if (t > min_t && t <= best) best = t;
}

void cast_rectangle(const Rectangle& r, const Vec3& o, const Vec3& d, double min_t, double& best) {
  const Vec3 n = r.edge_u.cross(r.edge_v);
  const double denom = n.dot(d);
  if (denom * denom < kParallel * kParallel * n.squaredNorm()) return;
  const double t = n.dot(r.corner - o) / denom;
  if (!(t > min_t && t <= best)) return;
  // Coordinates of the hit in the (possibly skewed) edge basis: the Gram system.
  const Vec3 q = o + t * d - r.corner;
  const double uu = r.edge_u.squaredNorm(), vv = r.edge_v.squaredNorm();
  const double uv = r.edge_u.dot(r.edge_v);
  const double qu = q.dot(r.edge_u), qv = q.dot(r.edge_v);
  const double det = uu * vv - uv * uv;
  if (!(det > 0)) return;
  const double a = (vv * qu - uv * qv) / det;
  const double b = (uu * qv - uv * qu) / det;
  if (a >= 0 && a <= 1 && b >= 0 && b <= 1) best = t;
}

/// Twice the area vector of a polygon (Newell's method): normal to its plane, following the
/// vertices' winding.
Vec3 newell_normal(const std::vector<Vec3>& v) {
  Vec3 n = Vec3::Zero();
  for (std::size_t i = 0; i < v.size(); ++i) n += v[i].cross(v[(i + 1) % v.size()]);
  return n;
}

void cast_polygon(const Polygon& poly, const Vec3& o, const Vec3& d, double min_t, double& best) {
  const std::vector<Vec3>& v = poly.vertices;
  if (v.size() < 3) return;
  const Vec3 n = newell_normal(v);
  const double denom = n.dot(d);
  if (denom * denom < kParallel * kParallel * n.squaredNorm()) return;
  const double t = n.dot(v[0] - o) / denom;
  if (!(t > min_t && t <= best)) return;
  // Convex: the hit is inside when it lies on the inner (left, about n) side of every edge.
  const Vec3 q = o + t * d;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec3& a = v[i];
    const Vec3& b = v[(i + 1) % v.size()];
    if (n.dot((b - a).cross(q - a)) < 0) return;
  }
  best = t;
}

// The slab test in the box's own frame (turned by yaw about +z).
/// False if the ray (unit d) surely misses the sphere |p - c| <= r within (min_t, best].
inline bool may_hit_sphere(const Vec3& c, double r2, const Vec3& o, const Vec3& d, double min_t,
                           double best) {
  const Vec3 oc = c - o;
  const double along = oc.dot(d);
  const double miss2 = oc.squaredNorm() - along * along;
  if (miss2 > r2) return false;
  const double half_chord = std::sqrt(r2 - miss2);
  return along + half_chord > min_t && along - half_chord <= best;
}

void cast_box(const Box& b, const Vec3& o, const Vec3& d, double min_t, double& best) {
  // Most rays pass far from most boxes: skip the trigonometry for them.
  if (!may_hit_sphere(b.center, 1.0001 * b.half_size.squaredNorm(), o, d, min_t, best)) return;
  const double c = std::cos(b.yaw_deg * kDegToRad), s = std::sin(b.yaw_deg * kDegToRad);
  const Vec3 rel = o - b.center;
  const double ox = c * rel.x() + s * rel.y(), oy = -s * rel.x() + c * rel.y();
  const double dx = c * d.x() + s * d.y(), dy = -s * d.x() + c * d.y();
  double lo = -kInf, hi = kInf;
  if (!clip_slab(rel.z(), d.z(), b.half_size.z(), lo, hi)) return;
  if (!clip_slab(ox, dx, b.half_size.x(), lo, hi)) return;
  if (!clip_slab(oy, dy, b.half_size.y(), lo, hi)) return;
  take_interval(lo, hi, min_t, best);
}

void cast_cylinder(const Cylinder& cy, const Vec3& o, const Vec3& d, double min_t, double& best) {
  double lo = -kInf, hi = kInf;
  const double half_h = 0.5 * (cy.z_max - cy.z_min);
  if (!(half_h >= 0)) return;
  if (!clip_slab(o.z() - 0.5 * (cy.z_min + cy.z_max), d.z(), half_h, lo, hi)) return;
  const double px = o.x() - cy.x, py = o.y() - cy.y;
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = px * px + py * py - cy.radius * cy.radius;
  if (a < kParallel * kParallel) {
    if (c > 0) return;  // parallel to the axis, outside the radius
  } else {
    const double half_b = px * d.x() + py * d.y();
    const double disc = half_b * half_b - a * c;
    if (disc < 0) return;
    // The numerically stable pair of roots.
    const double q = -(half_b + std::copysign(std::sqrt(disc), half_b));
    double t1 = q / a, t2 = q != 0 ? c / q : t1;
    if (t1 > t2) std::swap(t1, t2);
    lo = std::max(lo, t1);
    hi = std::min(hi, t2);
  }
  take_interval(lo, hi, min_t, best);
}

}  // namespace
}  // namespace chronoscan::laser::detail
