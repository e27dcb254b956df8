// The urban built-in scenes ("town", "canyon") and raycast_hit's surface normals, against
// brute-force oracles on single primitives.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/laser/scene.hpp"

using namespace chronoscan::laser;

namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

Vec3 rectangle_normal(const Rectangle& r) { return r.edge_u.cross(r.edge_v).normalized(); }

/// Oracle for a box: its six faces as rectangles, nearest hit by brute force.
struct FaceHit {
  double t = 0;
  Vec3 normal;
};
std::optional<FaceHit> box_by_faces(const Box& b, const Vec3& o, const Vec3& d) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw_deg * kPi / 180, Vec3::UnitZ()).matrix();
  std::optional<FaceHit> best;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      Vec3 n = Vec3::Zero();
      n[axis] = sign;
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Vec3 eu = Vec3::Zero(), ev = Vec3::Zero();
      eu[u] = 2 * b.half_size[u];
      ev[v] = 2 * b.half_size[v];
      const Vec3 corner = b.half_size[axis] * n - 0.5 * eu - 0.5 * ev;
      Scene one;
      one.rectangles.push_back(Rectangle{b.center + R * corner, R * eu, R * ev});
      const std::optional<double> t = raycast(one, o, d, 100);
      if (t && (!best || *t < best->t)) best = FaceHit{*t, R * n};
    }
  }
  return best;
}

}  // namespace

TEST(RaycastHit, BoxNormalsAreTheFacesNormals) {
  const Box box{Vec3(1, 2, 0.5), Vec3(0.7, 0.4, 0.5), 33};
  Scene s;
  s.boxes.push_back(box);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0, inside = 0;
  for (int i = 0; i < 3000; ++i) {
    SCOPED_TRACE("ray " + std::to_string(i));
    // Rays from outside aimed near the box, and a few from inside it.
    const bool from_inside = i % 10 == 0;
    const Vec3 o = from_inside ? Vec3(box.center + 0.3 * Vec3(u(rng), u(rng), u(rng)))
                               : Vec3(box.center + 3 * random_unit(rng));
    const Vec3 d = from_inside
                       ? random_unit(rng)
                       : Vec3((box.center + 0.8 * Vec3(u(rng), u(rng), u(rng)) - o).normalized());
    const std::optional<RayHit> hit = raycast_hit(s, o, d, 100);
    const std::optional<double> t = raycast(s, o, d, 100);
    ASSERT_EQ(hit.has_value(), t.has_value());
    if (!hit) continue;
    ++hits;
    inside += from_inside;
    EXPECT_EQ(hit->t, *t);
    const std::optional<FaceHit> oracle = box_by_faces(box, o, d);
    ASSERT_TRUE(oracle);
    EXPECT_NEAR(hit->t, oracle->t, 1e-9);
    const Vec3 facing = oracle->normal.dot(d) > 0 ? Vec3(-oracle->normal) : oracle->normal;
    // Away from edges the face is unambiguous.
    const Vec3 q = o + hit->t * d;
    const Vec3 local =
        Eigen::AngleAxisd(-box.yaw_deg * kPi / 180, Vec3::UnitZ()) * (q - box.center);
    int on_faces = 0;
    for (int a = 0; a < 3; ++a) on_faces += std::abs(std::abs(local[a]) - box.half_size[a]) < 1e-6;
    if (on_faces == 1) {
      EXPECT_NEAR((hit->normal - facing).norm(), 0, 1e-9);
    }
    EXPECT_NEAR(hit->normal.norm(), 1, 1e-12);
    EXPECT_LE(hit->normal.dot(d), 0);
  }
  EXPECT_GT(hits, 1500);
  EXPECT_GT(inside, 200);
}

TEST(RaycastHit, PlaneCylinderPolygonRectangleNormals) {
  Scene s;
  s.planes.push_back(Plane{Vec3(0, 0.6, 0.8), -2});
  s.cylinders.push_back(Cylinder{2, -1, 0.5, 0, 1.5});
  // A convex quadrilateral in the plane through (-2, 0, 0) spanned by a and b.
  const Vec3 p0(-2, 0, 0), a(1, 0, 1), b(0, 1, 2);
  s.polygons.push_back(Polygon{{p0, p0 + a, p0 + 0.5 * a + b, p0 - 0.3 * a + 0.6 * b}});
  ASSERT_EQ(polygon_problem(s.polygons[0]), "");
  s.rectangles.push_back(Rectangle{Vec3(0, 3, 0), Vec3(1, 0.2, 0), Vec3(0, 0.3, 1)});
  const Vec3 polygon_n = (s.polygons[0].vertices[1] - s.polygons[0].vertices[0])
                             .cross(s.polygons[0].vertices[2] - s.polygons[0].vertices[0])
                             .normalized();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int counts[4] = {0, 0, 0, 0};
  for (int i = 0; i < 8000; ++i) {
    SCOPED_TRACE("ray " + std::to_string(i));
    const Vec3 o(4 * u(rng), 4 * u(rng), 1 + 2 * u(rng));
    const Vec3 d = random_unit(rng);
    const std::optional<RayHit> hit = raycast_hit(s, o, d, 50);
    const std::optional<double> t = raycast(s, o, d, 50);
    ASSERT_EQ(hit.has_value(), t.has_value());
    if (!hit) continue;
    EXPECT_EQ(hit->t, *t);
    EXPECT_LE(hit->normal.dot(d), 0);
    const Vec3 q = o + hit->t * d;
    // Which primitive: the one the hit point lies on, the expected normal up to sign.
    Vec3 expected;
    const double rad = std::hypot(q.x() - 2, q.y() + 1);
    if (std::abs(s.planes[0].normal.dot(q) + 2) < 1e-9) {
      expected = s.planes[0].normal;
      ++counts[0];
    } else if (std::abs(rad - 0.5) < 1e-9 && q.z() > 1e-6 && q.z() < 1.5 - 1e-6) {
      expected = Vec3(q.x() - 2, q.y() + 1, 0) / rad;
      ++counts[1];
    } else if (rad < 0.5 && (std::abs(q.z()) < 1e-9 || std::abs(q.z() - 1.5) < 1e-9)) {
      expected = Vec3::UnitZ();
      ++counts[1];
    } else if (std::abs(polygon_n.dot(q - s.polygons[0].vertices[0])) < 1e-9) {
      expected = polygon_n;
      ++counts[2];
    } else {
      const Rectangle& r = s.rectangles[0];
      ASSERT_LT(std::abs(rectangle_normal(r).dot(q - r.corner)), 1e-9);
      expected = rectangle_normal(r);
      ++counts[3];
    }
    EXPECT_NEAR(std::abs(hit->normal.dot(expected)), 1, 1e-9);
  }
  for (int c : counts) EXPECT_GT(c, 20);
}

TEST(TownScene, OnlyTheRoadWithinTheArena) {
  const Scene town = builtin_scene("town");
  EXPECT_EQ(town.name, "town");
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vec3 o(12 * u(rng), 12 * u(rng), 1 + 0.7 * u(rng));
    const Vec3 d = random_unit(rng);
    const std::optional<RayHit> hit = raycast_hit(town, o, d, 32);
    if (!hit) continue;
    ++hits;
    const Vec3 q = o + hit->t * d;
    if (std::abs(q.x()) < 12 && std::abs(q.y()) < 12) {
      ASSERT_NEAR(q.z(), 0, 1e-9) << "ray " << i;
      ASSERT_NEAR(hit->normal.z(), 1, 1e-12) << "ray " << i;
    }
  }
  EXPECT_GT(hits, 2500);
}

TEST(TownScene, FacadesAllRoundWithObliqueAndNonVerticalSurfaces) {
  const Scene town = builtin_scene("town");
  // Horizontal rays from the centre, above the cars, meet a facade (or an entrance's back
  // wall) 16-23 m away in each direction, facing the square.
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE("azimuth " + std::to_string(90 * k));
    const Vec3 d(std::cos(k * kPi / 2), std::sin(k * kPi / 2), 0);
    const std::optional<RayHit> hit = raycast_hit(town, Vec3(0.2, -0.3, 2.5), d, 32);
    ASSERT_TRUE(hit);
    EXPECT_GT(hit->t, 15);
    EXPECT_LT(hit->t, 24);
    EXPECT_NEAR(hit->normal.dot(-d), 1, 1e-12);
  }
  int oblique = 0, sloped = 0, facing_x = 0, facing_y = 0;
  for (const Rectangle& r : town.rectangles) {
    const Vec3 n = rectangle_normal(r);
    if (std::abs(n.z()) < 1e-12) {
      const double a = std::fmod(std::abs(std::atan2(n.y(), n.x())) * 180 / kPi, 90.0);
      oblique += a > 25 && a < 65;
      facing_x += std::abs(n.x()) > 0.999;
      facing_y += std::abs(n.y()) > 0.999;
    } else if (std::abs(n.z()) < 0.97) {
      ++sloped;  // ramp, awning, roofs, solar panel, billboard
    }
  }
  EXPECT_GE(oblique, 2);
  EXPECT_GE(sloped, 5);
  EXPECT_GE(facing_x, 6);
  EXPECT_GE(facing_y, 6);
  EXPECT_GE(town.cylinders.size(), 6u);
  EXPECT_GE(town.boxes.size(), 5u);
  EXPECT_GE(town.polygons.size(), 3u);
}

TEST(CanyonScene, OnlyWallsFacingX) {
  const Scene canyon = builtin_scene("canyon");
  EXPECT_EQ(canyon.name, "canyon");
  for (const Rectangle& r : canyon.rectangles)
    EXPECT_NEAR(std::abs(rectangle_normal(r).x()), 1, 1e-12);
  for (const Plane& p : canyon.planes) EXPECT_NEAR(p.normal.z(), 1, 1e-12);
  EXPECT_TRUE(canyon.boxes.empty() && canyon.cylinders.empty() && canyon.polygons.empty());
  // 30 s at 1 m/s either way stays between the walls.
  for (double y : {-30.0, 0.0, 30.0}) {
    for (double dx : {-1.0, 1.0}) {
      const std::optional<RayHit> hit = raycast_hit(canyon, Vec3(0, y, 1), Vec3(dx, 0, 0), 32);
      ASSERT_TRUE(hit);
      EXPECT_NEAR(hit->t, 6, 1e-12);
      EXPECT_NEAR(hit->normal.x(), -dx, 1e-12);
    }
  }
  EXPECT_FALSE(raycast(canyon, Vec3(0, 0, 1), Vec3(0, 1, 0), 32));
}

TEST(BuiltinScenes, UrbanNamesListed) {
  const auto names = builtin_scene_names();
  for (const char* n : {"town", "canyon"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  try {
    builtin_scene("village");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("town, canyon"), std::string::npos) << e.what();
  }
}
