// Ray casting against planes, rectangles, boxes and cylinders: analytic answers, a
// brute-force ray-marching oracle, and the built-in scenes (thesis fig. 3.4).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "chronoscan/laser/scene.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kDeg = M_PI / 180.0;

Scene with_plane(const Vec3& n, double d) {
  Scene s;
  s.planes.push_back(Plane{n.normalized(), d});
  return s;
}
Scene with_box(const Box& b) {
  Scene s;
  s.boxes.push_back(b);
  return s;
}
Scene with_cylinder(const Cylinder& c) {
  Scene s;
  s.cylinders.push_back(c);
  return s;
}

bool inside_box(const Box& b, const Vec3& p) {
  const double c = std::cos(b.yaw_deg * kDeg), s = std::sin(b.yaw_deg * kDeg);
  const Vec3 r = p - b.center;
  const double x = c * r.x() + s * r.y(), y = -s * r.x() + c * r.y();
  return std::abs(x) <= b.half_size.x() && std::abs(y) <= b.half_size.y() &&
         std::abs(r.z()) <= b.half_size.z();
}
bool inside_cylinder(const Cylinder& c, const Vec3& p) {
  const double dx = p.x() - c.x, dy = p.y() - c.y;
  return dx * dx + dy * dy <= c.radius * c.radius && p.z() >= c.z_min && p.z() <= c.z_max;
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Vec3 v(g(rng), g(rng), g(rng));
  return v.normalized();
}

TEST(Raycast, PlaneAnalytic) {
  const Scene s = with_plane(Vec3(0, 0, 1), 0);  // floor
  const Vec3 o(0, 0, 0.6);
  const Vec3 d = Vec3(0, std::cos(-30 * kDeg), std::sin(-30 * kDeg));
  auto t = raycast(s, o, d, 32);
  ASSERT_TRUE(t);
  EXPECT_NEAR(*t, 1.2, 1e-12);                                            // 0.6 / sin 30
  EXPECT_FALSE(raycast(s, o, Vec3(0, 1, 0), 32));                         // parallel
  EXPECT_FALSE(raycast(s, o, Vec3(0, 0, 1), 32));                         // away from it
  EXPECT_NEAR(*raycast(s, Vec3(0, 0, -2), Vec3(0, 0, 1), 32), 2, 1e-12);  // from below
}

TEST(Raycast, IntervalIsOpenBelowClosedAbove) {
  const Scene s = with_plane(Vec3(0, 1, 0), 5);
  const Vec3 o(0, 0, 0), d(0, 1, 0);
  ASSERT_TRUE(raycast(s, o, d, 5.0));  // exactly at max_t: hit
  EXPECT_DOUBLE_EQ(*raycast(s, o, d, 5.0), 5.0);
  EXPECT_FALSE(raycast(s, o, d, std::nextafter(5.0, 0.0)));
  EXPECT_FALSE(raycast(s, o, d, 32, 5.0));  // exactly at min_t: no hit
  EXPECT_TRUE(raycast(s, o, d, 32, std::nextafter(5.0, 0.0)));
  EXPECT_FALSE(raycast(s, o, d, std::numeric_limits<double>::infinity(), 6.0));
}

TEST(Raycast, SkewedRectangle) {
  Scene s;
  // A parallelogram in the plane y = 3: corner (0,3,0), u = (2,0,0), v = (1,0,1).
  s.rectangles.push_back(Rectangle{Vec3(0, 3, 0), Vec3(2, 0, 0), Vec3(1, 0, 1)});
  const Vec3 o(0, 0, 0);
  auto aim = [&](double x, double z) { return raycast(s, o, Vec3(x, 3, z).normalized(), 32); };
  ASSERT_TRUE(aim(1.5, 0.5));  // a = 1, b = 0.5
  EXPECT_NEAR(*aim(1.5, 0.5), Vec3(1.5, 3, 0.5).norm(), 1e-12);
  EXPECT_TRUE(aim(2.9, 0.95));
  EXPECT_FALSE(aim(0.2, 0.5));   // left of the slanted edge (a < 0)
  EXPECT_FALSE(aim(2.7, 0.5));   // right of it (a > 1)
  EXPECT_FALSE(aim(1.5, 1.05));  // above (b > 1)
  EXPECT_FALSE(aim(1.0, -0.1));  // below
  // Seen from behind it is still a surface.
  EXPECT_NEAR(*raycast(s, Vec3(1.5, 6, 0.5), Vec3(0, -1, 0), 32), 3, 1e-12);
}

TEST(Raycast, BoxAnalytic) {
  const Box b{Vec3(0, 5, 1), Vec3(1, 0.5, 1), 0};
  const Scene s = with_box(b);
  EXPECT_NEAR(*raycast(s, Vec3(0, 0, 1), Vec3(0, 1, 0), 32), 4.5, 1e-12);
  // From inside: the far face.
  EXPECT_NEAR(*raycast(s, Vec3(0, 5, 1), Vec3(0, 1, 0), 32), 0.5, 1e-12);
  EXPECT_NEAR(*raycast(s, Vec3(0, 5, 1), Vec3(0, 0, -1), 32), 1, 1e-12);
  EXPECT_FALSE(raycast(s, Vec3(0, 0, 2.5), Vec3(0, 1, 0), 32));
  EXPECT_FALSE(raycast(s, Vec3(0, 7, 1), Vec3(0, 1, 0), 32));  // behind
  // Turned by 45 degrees: a corner points at the origin.
  const Box b45{Vec3(0, 5, 0), Vec3(1, 1, 1), 45};
  EXPECT_NEAR(*raycast(with_box(b45), Vec3(0, 0, 0), Vec3(0, 1, 0), 32), 5 - std::sqrt(2.0), 1e-12);
  // Yaw 90 swaps the half sizes.
  const Box b90{Vec3(0, 5, 0), Vec3(2, 0.5, 1), 90};
  EXPECT_NEAR(*raycast(with_box(b90), Vec3(0, 0, 0), Vec3(0, 1, 0), 32), 3, 1e-12);
  EXPECT_NEAR(*raycast(with_box(b90), Vec3(3, 5, 0), Vec3(-1, 0, 0), 32), 2.5, 1e-12);
}

TEST(Raycast, CylinderAnalytic) {
  const Cylinder c{1, 4, 0.5, 0, 2};
  const Scene s = with_cylinder(c);
  EXPECT_NEAR(*raycast(s, Vec3(1, 0, 1), Vec3(0, 1, 0), 32), 3.5, 1e-12);
  EXPECT_FALSE(raycast(s, Vec3(1.6, 0, 1), Vec3(0, 1, 0), 32));
  EXPECT_FALSE(raycast(s, Vec3(1, 0, 2.1), Vec3(0, 1, 0), 32));
  // Caps, from above and below (the axis-parallel case).
  EXPECT_NEAR(*raycast(s, Vec3(1.2, 4, 5), Vec3(0, 0, -1), 32), 3, 1e-12);
  EXPECT_NEAR(*raycast(s, Vec3(1.2, 4, -1), Vec3(0, 0, 1), 32), 1, 1e-12);
  EXPECT_FALSE(raycast(s, Vec3(1.6, 4, 5), Vec3(0, 0, -1), 32));
  // From inside: the wall.
  EXPECT_NEAR(*raycast(s, Vec3(1, 4, 1), Vec3(1, 0, 0), 32), 0.5, 1e-12);
  // Tangent-ish: a slanted ray through the top cap.
  const Vec3 d = Vec3(0, 4, -1).normalized();
  // (1, 4s, 2.9 - s) passes over the wall at y = 3.5 (z = 2.025) and meets the cap at s = 0.9.
  EXPECT_NEAR(*raycast(s, Vec3(1, 0, 2.9), d, 32), 0.9 * std::sqrt(17.0), 1e-9);
}

TEST(Raycast, NearestOfManyPrimitives) {
  Scene s;
  s.planes.push_back(Plane{Vec3(0, 1, 0), 10});
  s.rectangles.push_back(Rectangle{Vec3(-1, 8, -1), Vec3(2, 0, 0), Vec3(0, 0, 2)});
  s.boxes.push_back(Box{Vec3(0, 6, 0), Vec3(0.5, 0.5, 0.5), 10});
  s.cylinders.push_back(Cylinder{0, 3, 0.2, -1, 1});
  const Vec3 o(0, 0, 0), y(0, 1, 0);
  EXPECT_NEAR(*raycast(s, o, y, 32), 2.8, 1e-12);
  EXPECT_NEAR(*raycast(s, o, y, 32, 3.3), 6 - 0.5 / std::cos(10 * kDeg), 1e-12);
  EXPECT_NEAR(*raycast(s, o, y, 32, 6.6), 8, 1e-12);
  EXPECT_NEAR(*raycast(s, o, y, 32, 8.1), 10, 1e-12);
  EXPECT_FALSE(raycast(s, o, y, 9.9, 8.1));
}

// The oracle: march along the ray in small steps and find where the inside test first
// changes. The analytic hit must be a boundary crossing and no crossing may come before it.
template <typename Inside>
void check_against_marching(const Scene& scene, Inside inside, const Vec3& centre,
                            std::uint64_t seed) {
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const double step = 2e-3, max_t = 12, eps = 1e-7;
  int hits = 0, misses = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    // Origins around the solid (some inside); directions random or aimed near it.
    const Vec3 o = centre + Vec3(3 * u(rng), 3 * u(rng), 2 * u(rng));
    Vec3 d = random_unit(rng);
    if (trial % 2 == 0) d = (centre + Vec3(u(rng), u(rng), u(rng)) - o).normalized();
    const bool start_inside = inside(o + 1e-9 * d);
    double marched = -1;
    for (double t = step; t <= max_t; t += step) {
      if (inside(o + t * d) != start_inside) {
        marched = t;
        break;
      }
    }
    const auto hit = raycast(scene, o, d, max_t);
    SCOPED_TRACE("trial " + std::to_string(trial));
    if (hit) {
      ++hits;
      ASSERT_GT(*hit, 0);
      EXPECT_NE(inside(o + (*hit - eps) * d), inside(o + (*hit + eps) * d))
          << "not a boundary crossing at t = " << *hit;
      // Nothing marched before it (a sliver thinner than a step may be missed by marching).
      if (marched > 0) {
        EXPECT_GT(marched, *hit - 1e-9) << "marching crossed earlier";
      }
      if (marched > 0) {
        EXPECT_LT(marched - *hit, step + 1e-9);
      }
    } else {
      ++misses;
      EXPECT_LT(marched, 0) << "marching found a crossing at t = " << marched;
    }
  }
  EXPECT_GT(hits, 150);
  EXPECT_GT(misses, 100);
}

TEST(Raycast, BoxMatchesRayMarchingOracle) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    std::mt19937_64 rng(seed * 977);
    std::uniform_real_distribution<double> u(0.2, 1.5), yaw(-180, 180);
    const Box b{Vec3(0.3, -0.2, 0.5), Vec3(u(rng), u(rng), u(rng)), yaw(rng)};
    check_against_marching(
        with_box(b), [&](const Vec3& p) { return inside_box(b, p); }, b.center, seed);
  }
}

TEST(Raycast, CylinderMatchesRayMarchingOracle) {
  for (std::uint64_t seed : {21u, 22u, 23u}) {
    std::mt19937_64 rng(seed * 31);
    std::uniform_real_distribution<double> u(0.2, 1.5);
    const Cylinder c{0.4, -0.3, u(rng), -u(rng), u(rng)};
    check_against_marching(
        with_cylinder(c), [&](const Vec3& p) { return inside_cylinder(c, p); },
        Vec3(c.x, c.y, 0.5 * (c.z_min + c.z_max)), seed);
  }
}

TEST(Raycast, SceneIsNearestOfItsPrimitives) {
  // Brute force: the scene's answer is the minimum over one-primitive scenes.
  const Scene street = builtin_scene("street");
  std::vector<Scene> singles;
  for (const auto& p : street.planes) singles.push_back(Scene{"", {p}, {}, {}, {}});
  for (const auto& r : street.rectangles) singles.push_back(Scene{"", {}, {r}, {}, {}});
  for (const auto& b : street.boxes) singles.push_back(Scene{"", {}, {}, {b}, {}});
  for (const auto& c : street.cylinders) singles.push_back(Scene{"", {}, {}, {}, {c}});
  ASSERT_EQ(singles.size(), street.primitive_count());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 o(3 * u(rng), 20 * u(rng) + 10, 1 + 0.8 * u(rng));
    const Vec3 d = random_unit(rng);
    std::optional<double> best;
    for (const Scene& s : singles) {
      const auto t = raycast(s, o, d, 32);
      if (t && (!best || *t < *best)) best = t;
    }
    const auto got = raycast(street, o, d, 32);
    ASSERT_EQ(got.has_value(), best.has_value()) << "ray " << i;
    if (got) {
      ++hits;
      EXPECT_DOUBLE_EQ(*got, *best) << "ray " << i;
    }
  }
  EXPECT_GT(hits, 1500);
}

TEST(BuiltinScenes, NamesAndErrors) {
  const auto names = builtin_scene_names();
  ASSERT_EQ(names.size(), 4u);  // room, street, town, canyon
  for (const auto& n : names) {
    const Scene s = builtin_scene(n);
    EXPECT_EQ(s.name, n);
    EXPECT_GT(s.primitive_count(), 5u);
    for (const auto& p : s.planes) {
      EXPECT_NEAR(p.normal.norm(), 1, 1e-12);
    }
  }
  EXPECT_THROW(builtin_scene("Room"), SceneError);
  try {
    builtin_scene("garden");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("garden"), std::string::npos);
  }
}

// Fig. 3.4: the mid-beam stripe from the nod axis sees only the floor, the wall ahead and
// the ceiling, at every elevation of the nod and for the beams either side of 90 degrees.
TEST(BuiltinScenes, RoomStripeSeesFloorWallCeilingOnly) {
  const Scene room = builtin_scene("room");
  const Plane& wall = room.planes[2];
  const Vec3 axis(0, 0, 0.6);
  int floor = 0, front = 0, ceiling = 0;
  for (double theta_deg : {89.25, 89.5, 89.75, 90.0, 90.25, 90.5, 90.75}) {
    for (double g = -30; g <= 48; g += 0.05) {
      const double th = theta_deg * kDeg, gr = g * kDeg;
      const Vec3 d(std::cos(th), std::sin(th) * std::cos(gr), std::sin(th) * std::sin(gr));
      const auto t = raycast(room, axis, d, 32);
      ASSERT_TRUE(t) << g;
      const Vec3 p = axis + *t * d;
      const bool on_floor = std::abs(p.z()) < 1e-9;
      const bool on_ceiling = std::abs(p.z() - 3.2) < 1e-9;
      const bool on_wall = std::abs(wall.normal.dot(p) - wall.offset) < 1e-9;
      ASSERT_TRUE(on_floor || on_ceiling || on_wall) << "theta " << theta_deg << " gamma " << g;
      floor += on_floor;
      front += on_wall;
      ceiling += on_ceiling;
    }
  }
  EXPECT_GT(floor, 100);
  EXPECT_GT(front, 100);
  EXPECT_GT(ceiling, 100);
  // The wall is not perpendicular to the floor (sec. 3.3.1), but nearly.
  const double tilt = std::acos(std::abs(wall.normal.z())) / kDeg;
  EXPECT_GT(90 - tilt, 1);
  EXPECT_LT(90 - tilt, 10);
  // Straight ahead at the nod axis height: the wall at about 3 m.
  EXPECT_NEAR(*raycast(room, axis, Vec3(0, 1, 0), 32), 3 + 0.6 * std::tan(3 * kDeg), 1e-9);
}

TEST(BuiltinScenes, RoomIsClosedAndHasDepthSteps) {
  const Scene room = builtin_scene("room");
  std::mt19937_64 rng(3);
  const Vec3 axis(0, 0, 0.6);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 d = random_unit(rng);
    const auto t = raycast(room, axis, d, 32);
    ASSERT_TRUE(t) << "ray escapes the room";
    EXPECT_LT(*t, 10);
  }
  // The scanner's horizontal fan crosses the pillar and the cabinet: depth steps.
  int steps = 0;
  double prev = -1;
  for (double th = 0; th <= 180; th += 0.25) {
    const Vec3 d(std::cos(th * kDeg), std::sin(th * kDeg), 0);
    const double r = *raycast(room, axis, d, 32);
    if (prev > 0 && std::abs(r - prev) > 0.3) ++steps;
    prev = r;
  }
  EXPECT_GE(steps, 2);
}

TEST(BuiltinScenes, StreetLayout) {
  const Scene street = builtin_scene("street");
  const Vec3 axis(0, 0, 0.6);
  // Down to the road ahead, up to the sky.
  EXPECT_NEAR(*raycast(street, axis, Vec3(0, 1, -1).normalized(), 32), 0.6 * std::sqrt(2.0), 1e-9);
  EXPECT_FALSE(raycast(street, axis, Vec3(0, 0.2, 1).normalized(), 32));
  // The building front on the right at x = 7 and the far end wall at y = 60.
  EXPECT_NEAR(*raycast(street, Vec3(0, -5, 3), Vec3(1, 0, 0), 32), 7, 1e-9);
  EXPECT_NEAR(*raycast(street, Vec3(0, 50, 2), Vec3(0, 1, 0), 32), 10, 1e-9);
  // A parked car is about 1.5 m tall, a lamp post 8 cm in radius.
  EXPECT_NEAR(*raycast(street, Vec3(3.0, 8, 5), Vec3(0, 0, -1), 32), 3.5, 1e-9);
  EXPECT_NEAR(*raycast(street, Vec3(0, 15, 2), Vec3(1, 0, 0), 32), 4.6 - 0.08, 1e-9);
  EXPECT_GE(street.boxes.size(), 3u);
  EXPECT_GE(street.cylinders.size(), 4u);
  EXPECT_LE(street.primitive_count(), 60u);
}

}  // namespace
}  // namespace chronoscan::laser
