// Ray casting against the simulator's scenes and the built-in scenes (thesis ch. 3: the
// calibration room of fig. 3.4 and a street for the moving-platform experiments).
#include "chronoscan/laser/scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace chronoscan::laser {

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

Plane plane(const Vec3& normal, double offset) {
  const double n = normal.norm();
  return Plane{normal / n, offset / n};
}

/// An axis-aligned rectangle spanning [x0, x1] x [y0, y1] x [z0, z1] with one extent zero.
Rectangle rect(double x0, double y0, double z0, double x1, double y1, double z1) {
  Rectangle r;
  r.corner = Vec3(x0, y0, z0);
  if (x0 == x1) {
    r.edge_u = Vec3(0, y1 - y0, 0);
    r.edge_v = Vec3(0, 0, z1 - z0);
  } else if (y0 == y1) {
    r.edge_u = Vec3(x1 - x0, 0, 0);
    r.edge_v = Vec3(0, 0, z1 - z0);
  } else {
    r.edge_u = Vec3(x1 - x0, 0, 0);
    r.edge_v = Vec3(0, y1 - y0, 0);
  }
  return r;
}

// Fig. 3.4: a flat floor, a flat wall ahead (leaning 3 degrees: it need not be perpendicular
// to the floor, sec. 3.3.1) and a ceiling. The vertical stripe straight ahead (x ~ 0) sees only
// those three; the furniture and the pillar stand to the sides.
Scene room_scene() {
  Scene s;
  s.name = "room";
  const double lean = 3 * kDegToRad;
  s.planes.push_back(plane(Vec3(0, 0, 1), 0));    // floor
  s.planes.push_back(plane(Vec3(0, 0, 1), 3.2));  // ceiling
  // Front wall through y = 3 at floor level, its top leaning away: y = 3 + z tan(3 deg). A
  // near wall spans most of the nod (-11 to +41 degrees from the axis), which is what makes
  // the mechanical calibration sensitive to Delta (docs/laser.md).
  s.planes.push_back(plane(Vec3(0, std::cos(lean), -std::sin(lean)), 3 * std::cos(lean)));
  s.planes.push_back(plane(Vec3(1, 0, 0), 3.5));   // right wall
  s.planes.push_back(plane(Vec3(1, 0, 0), -3.5));  // left wall
  s.planes.push_back(plane(Vec3(0, 1, 0), -3));    // back wall
  // A tall cabinet against the right wall, a crate turned on the floor near the left wall.
  s.boxes.push_back(Box{Vec3(3.2, 1.5, 1.0), Vec3(0.3, 0.5, 1.0), 0});
  s.boxes.push_back(Box{Vec3(-2.6, 2.0, 0.4), Vec3(0.4, 0.3, 0.4), 25});
  // A pillar off to the side, out of the beams within 40 degrees of straight ahead that the
  // mechanical calibration uses (mechanical_calibration.hpp).
  s.cylinders.push_back(Cylinder{-2.8, 1.0, 0.2, 0, 3.2});
  return s;
}

// A straight street along +y: road, kerbs and pavements, building fronts with a recess and
// an alley, parked cars, lamp posts and a wall closing the far end.
Scene street_scene() {
  Scene s;
  s.name = "street";
  const double y0 = -20, y1 = 60, kerb = 0.12;
  s.rectangles.push_back(rect(-4, y0, 0, 4, y1, 0));         // road
  s.rectangles.push_back(rect(4, y0, kerb, 7, y1, kerb));    // right pavement
  s.rectangles.push_back(rect(-7, y0, kerb, -4, y1, kerb));  // left pavement
  s.rectangles.push_back(rect(4, y0, 0, 4, y1, kerb));       // right kerb face
  s.rectangles.push_back(rect(-4, y0, 0, -4, y1, kerb));     // left kerb face
  // Right side: fronts of different heights, a recessed entrance for y in [18, 24].
  s.rectangles.push_back(rect(7, y0, kerb, 7, 6, 9));
  s.rectangles.push_back(rect(7, 6, kerb, 7, 18, 12));
  s.rectangles.push_back(rect(11, 18, kerb, 11, 24, 12));  // recess back
  s.rectangles.push_back(rect(7, 18, kerb, 11, 18, 12));   // recess sides
  s.rectangles.push_back(rect(7, 24, kerb, 11, 24, 12));
  s.rectangles.push_back(rect(7, 18, kerb, 11, 24, kerb));  // recess floor
  s.rectangles.push_back(rect(7, 24, kerb, 7, 42, 10.5));
  s.rectangles.push_back(rect(7, 42, kerb, 7, y1, 8));
  // Left side: an alley for y in [30, 34] opening onto a yard with a wall at x = -25.
  s.rectangles.push_back(rect(-7, y0, kerb, -7, 10, 11));
  s.rectangles.push_back(rect(-7, 10, kerb, -7, 30, 7.5));
  s.rectangles.push_back(rect(-7, 34, kerb, -7, y1, 12));
  s.rectangles.push_back(rect(-25, 30, kerb, -7, 34, kerb));  // alley ground
  s.rectangles.push_back(rect(-25, 30, kerb, -7, 30, 7.5));   // alley sides
  s.rectangles.push_back(rect(-25, 34, kerb, -7, 34, 12));
  s.rectangles.push_back(rect(-25, 30, kerb, -25, 34, 6));  // yard wall
  s.rectangles.push_back(rect(-7, y1, 0, 7, y1, 15));       // far end
  // Parked cars (4.2 x 1.8 x 1.5 m) by the kerbs.
  const Vec3 car(0.9, 2.1, 0.75);
  s.boxes.push_back(Box{Vec3(3.0, 8, 0.75), car, 0});
  s.boxes.push_back(Box{Vec3(3.0, 13.5, 0.75), car, 2});
  s.boxes.push_back(Box{Vec3(-3.0, 17, 0.75), car, -3});
  s.boxes.push_back(Box{Vec3(3.0, 31, 0.75), car, 0});
  s.boxes.push_back(Box{Vec3(-3.0, 44, 0.75), car, 4});
  // Lamp posts on the pavements.
  for (double y : {0.0, 15.0, 30.0, 45.0}) {
    s.cylinders.push_back(Cylinder{4.6, y, 0.08, kerb, kerb + 5});
    s.cylinders.push_back(Cylinder{-4.6, y + 7.5, 0.08, kerb, kerb + 5});
  }
  return s;
}

}  // namespace

std::optional<double> raycast(const Scene& scene, const Vec3& origin, const Vec3& direction,
                              double max_t, double min_t) {
  // Hits are accepted at t <= best; starting just above max_t keeps a hit exactly at max_t
  // (the interval is (min_t, max_t]) and nothing beyond it.
  double best = std::nextafter(max_t, kInf);
  for (const Plane& p : scene.planes) cast_plane(p, origin, direction, min_t, best);
  for (const Rectangle& r : scene.rectangles) cast_rectangle(r, origin, direction, min_t, best);
  for (const Polygon& p : scene.polygons) cast_polygon(p, origin, direction, min_t, best);
  for (const Box& b : scene.boxes) cast_box(b, origin, direction, min_t, best);
  for (const Cylinder& c : scene.cylinders) cast_cylinder(c, origin, direction, min_t, best);
  if (!(best <= max_t) || std::isinf(best)) return std::nullopt;
  return best;
}

std::string polygon_problem(const Polygon& polygon) {
  const std::vector<Vec3>& v = polygon.vertices;
  if (v.size() < 3) return "a polygon needs at least 3 vertices, found " + std::to_string(v.size());
  for (const Vec3& p : v)
    if (!p.allFinite()) return "a polygon vertex is not finite";
  Vec3 lo = v[0], hi = v[0];
  for (const Vec3& p : v) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double size = (hi - lo).norm();
  const Vec3 area2 = newell_normal(v);
  if (!(size > 0) || !std::isfinite(size) || !(area2.norm() > 1e-12 * size * size))
    return "the polygon is degenerate (zero area)";
  const Vec3 n = area2.normalized();
  const double tol = 1e-9 * size;
  for (const Vec3& p : v)
    if (std::abs(n.dot(p - v[0])) > tol) return "the polygon is not planar";
  // Convex (and simple): every vertex on the inner side of every edge.
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec3 e = v[(i + 1) % v.size()] - v[i];
    for (const Vec3& p : v)
      if (n.dot(e.cross(p - v[i])) < -tol * size) return "the polygon is not convex";
  }
  return {};
}

Scene builtin_scene(std::string_view name) {
  if (name == "room") return room_scene();
  if (name == "street") return street_scene();
  throw SceneError("unknown built-in scene '" + std::string(name) + "' (known: room, street)");
}

std::vector<std::string> builtin_scene_names() { return {"room", "street"}; }

}  // namespace chronoscan::laser
