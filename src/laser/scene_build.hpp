// Building blocks of the built-in scenes (internal to scene_builtin.cpp and scene_urban.cpp).
#pragma once

#include <initializer_list>

#include "chronoscan/laser/scene.hpp"

namespace chronoscan::laser::detail {

inline constexpr double kSceneDegToRad = M_PI / 180.0;

/// The plane n.p = d with n normalised (d scaled alike).
inline Plane plane(const Vec3& normal, double offset) {
  const double n = normal.norm();
  return Plane{normal / n, offset / n};
}

/// An axis-aligned rectangle spanning [x0, x1] x [y0, y1] x [z0, z1] with one extent zero.
inline Rectangle rect(double x0, double y0, double z0, double x1, double y1, double z1) {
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

/// A vertical wall from ground point (x0, y0) to (x1, y1), from z0 to z1 (any direction).
inline Rectangle wall(double x0, double y0, double x1, double y1, double z0, double z1) {
  return Rectangle{Vec3(x0, y0, z0), Vec3(x1 - x0, y1 - y0, 0), Vec3(0, 0, z1 - z0)};
}

inline Polygon polygon(std::initializer_list<Vec3> vertices) { return Polygon{vertices}; }

Scene room_scene();
Scene street_scene();
Scene town_scene();
Scene canyon_scene();

}  // namespace chronoscan::laser::detail
