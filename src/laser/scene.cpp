// Ray casting against the simulator's scenes (thesis ch. 3). The surface normal at the hit
// is in scene_hit.cpp, the built-in scenes in scene_builtin.cpp and scene_urban.cpp.
#include "chronoscan/laser/scene.hpp"

#include "scene_cast.hpp"

namespace chronoscan::laser {

using detail::cast_box;
using detail::cast_cylinder;
using detail::cast_plane;
using detail::cast_polygon;
using detail::cast_rectangle;
using detail::kInf;
using detail::newell_normal;

std::optional<double> raycast(const Scene& scene, const Vec3& origin, const Vec3& direction,
                              double max_t, double min_t) {
  // Hits are accepted at t <= best; starting just above max_t keeps a hit exactly at max_t
  // (the interval is (min_t, max_t]) and nothing beyond it. raycast_hit's loop (scene_hit.cpp)
  // is the same, noting the winner: kept apart, this one stays as lean as it was.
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

}  // namespace chronoscan::laser
