// Scenes for the simulator: planes, rectangles, convex polygons, boxes and vertical
// cylinders, in the world frame (z up), with ray casting. Built-ins: "room" (the calibration room
// of thesis fig. 3.4: floor, a flat wall ahead and a ceiling, side walls), "street" (road,
// pavements, building fronts, parked cars, lamp posts), "town" (an urban square for the
// moving-platform experiments of sec. 4.1: facades on four sides, kerbs, poles, cars, a kiosk
// and non-vertical clutter around a free area |x|, |y| < 12 m) and "canyon" (a corridor along
// y whose only vertical surfaces are its two walls at x = +-6 m: one wall direction, sec.
// 4.1.1). Text format: docs/laser-formats.md, "Scene files".
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::laser {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The infinite plane n.p = d (n unit; stored normalised).
struct Plane {
  Vec3 normal{0, 0, 1};
  double offset = 0;  ///< d, metres
};
/// The parallelogram corner + a*edge_u + b*edge_v, a, b in [0, 1].
struct Rectangle {
  Vec3 corner{0, 0, 0};
  Vec3 edge_u{1, 0, 0};
  Vec3 edge_v{0, 1, 0};
};
/// A convex planar polygon (a face of the calibration target, thesis fig. 4.10): at least 3
/// vertices in order around its boundary (either way round), all in one plane, convex.
struct Polygon {
  std::vector<Vec3> vertices;
};
/// Empty if `polygon` is usable (>= 3 finite vertices, not degenerate, planar and convex to
/// 1e-9 of its size); else a message saying what is wrong.
std::string polygon_problem(const Polygon& polygon);

/// A solid box: centre, half sizes along its own axes, turned by yaw about +z.
struct Box {
  Vec3 center{0, 0, 0};
  Vec3 half_size{0.5, 0.5, 0.5};
  double yaw_deg = 0;
};
/// A solid vertical cylinder (with caps) from z_min to z_max.
struct Cylinder {
  double x = 0, y = 0;  ///< axis position, metres
  double radius = 0.1;
  double z_min = 0, z_max = 1;
};

struct Scene {
  std::string name;
  std::vector<Plane> planes;
  std::vector<Rectangle> rectangles;
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  std::vector<Polygon> polygons{};  ///< last, so that older aggregate initialisers still hold

  std::size_t primitive_count() const {
    return planes.size() + rectangles.size() + polygons.size() + boxes.size() + cylinders.size();
  }
};

/// Distance along the unit `direction` from `origin` to the first surface hit in (min_t,
/// max_t], or nullopt. Solids are hit from outside only (a ray starting inside a box or
/// cylinder sees its inner faces).
std::optional<double> raycast(const Scene& scene, const Vec3& origin, const Vec3& direction,
                              double max_t, double min_t = 1e-9);

/// Where a ray meets the scene: the distance along it and the unit surface normal there,
/// turned to face the ray's origin (n . direction <= 0).
struct RayHit {
  double t = 0;  ///< metres along the unit direction
  Vec3 normal{0, 0, 1};
};
/// raycast() with the surface normal at the hit (same t; for a box or cylinder the face or
/// cap nearest the hit point).
std::optional<RayHit> raycast_hit(const Scene& scene, const Vec3& origin, const Vec3& direction,
                                  double max_t, double min_t = 1e-9);

/// One of builtin_scene_names() (case-sensitive); throws SceneError naming the unknown name.
Scene builtin_scene(std::string_view name);
/// The names builtin_scene() knows: room, street, town, canyon.
std::vector<std::string> builtin_scene_names();

/// Parses the text format; errors (SceneError) name `source_name` and the line.
Scene parse_scene(std::string_view text, std::string_view source_name);
Scene read_scene(const std::string& path);
/// The text form of a scene; parse_scene(format_scene(s)) == s up to rounding at 17 digits.
std::string format_scene(const Scene& scene);

}  // namespace chronoscan::laser
