// The camera simulator's scene: polygons checked and moved into the camera frame as linear
// functions of a ray's normalised coordinates, and their textures.
#include <cmath>
#include <stdexcept>
#include <string>

#include "render_internal.hpp"

namespace chronoscan::camera::detail {

namespace {

constexpr double kMaxPlaneDistance_m = 1e-6;

std::uint64_t mix64(std::uint64_t x) {  // splitmix64's finaliser
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::string name(std::size_t i) { return "RenderScene.polygons[" + std::to_string(i) + "]"; }

/// Newell's normal (unnormalised; its length is twice the area), winding-oriented.
Vec3 newell_normal(const std::vector<Vec3>& v) {
  Vec3 n = Vec3::Zero();
  for (std::size_t i = 0; i < v.size(); ++i) n += v[i].cross(v[(i + 1) % v.size()]);
  return n;
}

/// Throws unless the polygon has >= 3 finite vertices, is planar to 1e-6 m and convex.
void check_polygon(const Polygon& polygon, std::size_t index) {
  const auto& v = polygon.vertices;
  if (v.size() < 3)
    throw std::invalid_argument(name(index) + " has " + std::to_string(v.size()) +
                                " vertices (needs >= 3)");
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : v) {
    if (!p.allFinite()) throw std::invalid_argument(name(index) + " has a non-finite vertex");
    centroid += p;
  }
  centroid /= static_cast<double>(v.size());
  const Vec3 n2 = newell_normal(v);
  const double scale = std::max(1.0, (v[0] - centroid).norm());
  if (n2.norm() < 1e-12 * scale * scale)
    throw std::invalid_argument(name(index) + " is degenerate (zero area)");
  const Vec3 n = n2.normalized();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double off = std::abs(n.dot(v[i] - centroid));
    if (off > kMaxPlaneDistance_m)
      throw std::invalid_argument(name(index) + " is not planar (vertex " + std::to_string(i) +
                                  " is " + std::to_string(off) + " m off its plane; at most 1e-6)");
    const Vec3 e0 = v[(i + 1) % v.size()] - v[i];
    const Vec3 e1 = v[(i + 2) % v.size()] - v[(i + 1) % v.size()];
    if (n.dot(e0.cross(e1)) < -1e-9 * e0.norm() * e1.norm())
      throw std::invalid_argument(name(index) + " is not convex (at vertex " +
                                  std::to_string((i + 1) % v.size()) + ")");
  }
  const Texture& t = polygon.texture;
  if (t.kind != Texture::Kind::kSolid && !(t.square_m > 0 && std::isfinite(t.square_m)))
    throw std::invalid_argument(name(index) + ".texture.square_m must be > 0");
}

std::array<double, 3> to_array(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

void set_texture(ScenePolygon& out, const Texture& t, const Isometry3& T_camera_world) {
  out.kind = t.kind;
  out.colour_a = t.colour_a;
  out.colour_b = t.colour_b;
  out.seed = t.seed;
  if (t.kind == Texture::Kind::kSolid) return;
  const Vec3 u = T_camera_world.linear() * t.u_axis;
  const Vec3 v = T_camera_world.linear() * t.v_axis;
  const Vec3 o = T_camera_world * t.origin;
  out.u_axis = to_array(u);
  out.v_axis = to_array(v);
  out.u_origin = u.dot(o);
  out.v_origin = v.dot(o);
  out.inv_square = 1.0 / t.square_m;
}

}  // namespace

std::vector<ScenePolygon> prepare_scene(const RenderScene& scene, const Isometry3& T_camera_world) {
  std::vector<ScenePolygon> out;
  for (std::size_t index = 0; index < scene.polygons.size(); ++index) {
    const Polygon& polygon = scene.polygons[index];
    check_polygon(polygon, index);
    std::vector<Vec3> p;  // camera frame
    Vec3 centroid = Vec3::Zero();
    for (const Vec3& v : polygon.vertices) {
      p.push_back(T_camera_world * v);
      centroid += p.back();
    }
    centroid /= static_cast<double>(p.size());
    bool in_front = false;
    for (const Vec3& v : p) in_front = in_front || v.z() > 0;
    if (!in_front) continue;  // wholly behind the camera: no forward ray meets it
    const Vec3 n = newell_normal(p).normalized();
    const double d = n.dot(centroid);   // plane n . X = d
    if (std::abs(d) < 1e-12) continue;  // edge-on: covers no ray's neighbourhood
    ScenePolygon s;
    s.wa = n.x() / d;
    s.wb = n.y() / d;
    s.wc = n.z() / d;
    for (std::size_t i = 0; i < p.size(); ++i) {
      Vec3 m = p[i].cross(p[(i + 1) % p.size()]);
      if (m.norm() == 0) continue;  // a repeated vertex
      m.normalize();
      if (m.dot(centroid) < 0) m = -m;
      s.edges.push_back(to_array(m));
    }
    s.has_bbox = true;
    for (const Vec3& v : p) s.has_bbox = s.has_bbox && v.z() > 1e-9;
    if (s.has_bbox) {
      s.bbox[0] = s.bbox[2] = INFINITY;
      s.bbox[1] = s.bbox[3] = -INFINITY;
      for (const Vec3& v : p) {
        s.bbox[0] = std::min(s.bbox[0], v.x() / v.z());
        s.bbox[1] = std::max(s.bbox[1], v.x() / v.z());
        s.bbox[2] = std::min(s.bbox[2], v.y() / v.z());
        s.bbox[3] = std::max(s.bbox[3], v.y() / v.z());
      }
    }
    set_texture(s, polygon.texture, T_camera_world);
    out.push_back(std::move(s));
  }
  return out;
}

double value_noise(const ScenePolygon& polygon, double s, double t, NoiseCell& cell) {
  const double fs = std::floor(s), ft = std::floor(t);
  const auto i = static_cast<std::int64_t>(fs), j = static_cast<std::int64_t>(ft);
  if (cell.polygon != &polygon || cell.i != i || cell.j != j) {
    const std::uint64_t seed = polygon.seed;
    const auto lattice = [seed](std::int64_t a, std::int64_t b) {
      const std::uint64_t h =
          mix64(seed ^ mix64(static_cast<std::uint64_t>(a) * 0x9E3779B97F4A7C15ULL ^
                             static_cast<std::uint64_t>(b)));
      return static_cast<double>(h >> 11) * 0x1.0p-53;
    };
    cell = {&polygon,
            i,
            j,
            {lattice(i, j), lattice(i + 1, j), lattice(i, j + 1), lattice(i + 1, j + 1)}};
  }
  const double a = s - fs, b = t - ft;
  const double sa = a * a * (3 - 2 * a), sb = b * b * (3 - 2 * b);  // smoothstep
  const double top = cell.value[0] + sa * (cell.value[1] - cell.value[0]);
  const double bottom = cell.value[2] + sa * (cell.value[3] - cell.value[2]);
  return top + sb * (bottom - top);
}

Colour texture_colour(const ScenePolygon& poly, double x, double y, NoiseCell& cell) {
  if (poly.kind == Texture::Kind::kSolid) return poly.colour_a;
  double s, t;
  poly.texture_coords(x, y, s, t);
  if (poly.kind == Texture::Kind::kChecker) {
    const auto parity =
        static_cast<std::int64_t>(std::floor(s)) + static_cast<std::int64_t>(std::floor(t));
    return (parity & 1) == 0 ? poly.colour_a : poly.colour_b;
  }
  const auto f = static_cast<float>(value_noise(poly, s, t, cell));
  Colour c;
  for (int k = 0; k < 3; ++k) c[k] = poly.colour_a[k] + f * (poly.colour_b[k] - poly.colour_a[k]);
  return c;
}

}  // namespace chronoscan::camera::detail
