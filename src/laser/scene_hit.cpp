// The surface normal where a ray meets a scene (raycast_hit, scene.hpp): raycast()'s loop,
// noting which primitive the hit belongs to, then that primitive's normal at the hit.
#include "chronoscan/laser/scene.hpp"
#include "scene_cast.hpp"

namespace chronoscan::laser {
namespace {

using detail::cast_box;
using detail::cast_cylinder;
using detail::cast_plane;
using detail::cast_polygon;
using detail::cast_rectangle;
using detail::kDegToRad;
using detail::kInf;
using detail::newell_normal;

/// Which primitive the winning hit belongs to.
struct HitSource {
  enum Kind { kNone, kPlane, kRectangle, kPolygon, kBox, kCylinder } kind = kNone;
  std::size_t index = 0;
};

/// The first hit in (min_t, max_t] (or a value > max_t) and whose it is: raycast()'s loop,
/// noting the primitive each time the best hit changes. Hits are accepted at t <= best;
/// starting just above max_t keeps a hit exactly at max_t and nothing beyond it.
double cast_tracking(const Scene& scene, const Vec3& o, const Vec3& d, double max_t, double min_t,
                     HitSource& source) {
  double best = std::nextafter(max_t, kInf);
  auto note = [&](double before, HitSource::Kind kind, std::size_t i) {
    if (best != before) source = {kind, i};
  };
  for (std::size_t i = 0; i < scene.planes.size(); ++i) {
    const double before = best;
    cast_plane(scene.planes[i], o, d, min_t, best);
    note(before, HitSource::kPlane, i);
  }
  for (std::size_t i = 0; i < scene.rectangles.size(); ++i) {
    const double before = best;
    cast_rectangle(scene.rectangles[i], o, d, min_t, best);
    note(before, HitSource::kRectangle, i);
  }
  for (std::size_t i = 0; i < scene.polygons.size(); ++i) {
    const double before = best;
    cast_polygon(scene.polygons[i], o, d, min_t, best);
    note(before, HitSource::kPolygon, i);
  }
  for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
    const double before = best;
    cast_box(scene.boxes[i], o, d, min_t, best);
    note(before, HitSource::kBox, i);
  }
  for (std::size_t i = 0; i < scene.cylinders.size(); ++i) {
    const double before = best;
    cast_cylinder(scene.cylinders[i], o, d, min_t, best);
    note(before, HitSource::kCylinder, i);
  }
  return best;
}

/// The box face nearest to the hit point q (world frame): its outward normal.
Vec3 box_normal(const Box& b, const Vec3& q) {
  const double c = std::cos(b.yaw_deg * kDegToRad), s = std::sin(b.yaw_deg * kDegToRad);
  const Vec3 rel = q - b.center;
  const Vec3 local(c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y(), rel.z());
  int axis = 0;
  double nearest = kInf;
  for (int a = 0; a < 3; ++a) {
    const double gap = std::abs(std::abs(local[a]) - b.half_size[a]);
    if (gap < nearest) {
      nearest = gap;
      axis = a;
    }
  }
  Vec3 n = Vec3::Zero();
  n[axis] = local[axis] < 0 ? -1 : 1;
  return Vec3(c * n.x() - s * n.y(), s * n.x() + c * n.y(), n.z());
}

/// The cylinder's cap or side nearest to the hit point q: its outward normal.
Vec3 cylinder_normal(const Cylinder& cy, const Vec3& q) {
  const double zc = 0.5 * (cy.z_min + cy.z_max), half_h = 0.5 * (cy.z_max - cy.z_min);
  const double px = q.x() - cy.x, py = q.y() - cy.y, radial = std::hypot(px, py);
  const double cap_gap = std::abs(std::abs(q.z() - zc) - half_h);
  if (cap_gap <= std::abs(radial - cy.radius) || !(radial > 0))
    return Vec3(0, 0, q.z() < zc ? -1 : 1);
  return Vec3(px / radial, py / radial, 0);
}

Vec3 source_normal(const Scene& scene, const HitSource& h, const Vec3& q) {
  switch (h.kind) {
    case HitSource::kPlane:
      return scene.planes[h.index].normal.normalized();
    case HitSource::kRectangle: {
      const Rectangle& r = scene.rectangles[h.index];
      return r.edge_u.cross(r.edge_v).normalized();
    }
    case HitSource::kPolygon:
      return newell_normal(scene.polygons[h.index].vertices).normalized();
    case HitSource::kBox:
      return box_normal(scene.boxes[h.index], q);
    case HitSource::kCylinder:
      return cylinder_normal(scene.cylinders[h.index], q);
    case HitSource::kNone:
      break;
  }
  return Vec3(0, 0, 1);
}

}  // namespace

std::optional<RayHit> raycast_hit(const Scene& scene, const Vec3& origin, const Vec3& direction,
                                  double max_t, double min_t) {
  HitSource source;
  const double best = cast_tracking(scene, origin, direction, max_t, min_t, source);
  if (!(best <= max_t) || std::isinf(best)) return std::nullopt;
  RayHit hit;
  hit.t = best;
  hit.normal = source_normal(scene, source, origin + best * direction);
  if (hit.normal.dot(direction) > 0) hit.normal = -hit.normal;
  return hit;
}

}  // namespace chronoscan::laser
