// The convex polygon primitive of laser::Scene (the faces of the calibration target, thesis
// fig. 4.10): ray casting against a rectangle oracle and a triangle-fan oracle, the text
// format's round trip, a table of bad polygons, and the simulator's refusal of one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {
namespace {

/// A regular n-gon of radius r about `centre` in the plane spanned by unit u, w.
Polygon regular_polygon(int n, double r, const Vec3& centre, const Vec3& u, const Vec3& w) {
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    p.vertices.push_back(centre + r * (std::cos(a) * u + std::sin(a) * w));
  }
  return p;
}

/// Independent oracle: the ray against the triangles of the polygon's fan (Moller-Trumbore).
std::optional<double> fan_oracle(const Polygon& p, const Vec3& o, const Vec3& d) {
  std::optional<double> best;
  for (std::size_t i = 1; i + 1 < p.vertices.size(); ++i) {
    const Vec3 a = p.vertices[0], e1 = p.vertices[i] - a, e2 = p.vertices[i + 1] - a;
    const Vec3 h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-14) continue;
    const Vec3 s = o - a;
    const double u = s.dot(h) / det;
    const Vec3 q = s.cross(e1);
    const double v = d.dot(q) / det;
    const double t = e2.dot(q) / det;
    if (u >= 0 && v >= 0 && u + v <= 1 && t > 1e-9 && (!best || t < *best)) best = t;
  }
  return best;
}

std::string scene_error(const std::string& body) {
  try {
    parse_scene("chronoscan-scene 1\n" + body + "\n", "p.scene");
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ScenePolygon, SquareMatchesRectangle) {
  Scene rect_scene, poly_scene;
  const Vec3 c(-0.5, 3, 0.2), u(1.2, 0.3, 0), v(0, 0, 0.9);  // a parallelogram
  rect_scene.rectangles.push_back(Rectangle{c, u, v});
  poly_scene.polygons.push_back(Polygon{{c, c + u, c + u + v, c + v}});
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0, 1);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    SCOPED_TRACE("ray " + std::to_string(i));
    const Vec3 o(0.3 * g(rng), 0.3 * g(rng), 0.3 * g(rng));
    const Vec3 d = (Vec3(0, 3.2, 0.65) + Vec3(0.6 * g(rng), 0, 0.4 * g(rng)) - o).normalized();
    const auto a = raycast(rect_scene, o, d, 30), b = raycast(poly_scene, o, d, 30);
    ASSERT_EQ(a.has_value(), b.has_value());
    if (a) {
      ++hits;
      EXPECT_NEAR(*a, *b, 1e-12);
    }
  }
  EXPECT_GT(hits, 500);
  EXPECT_LT(hits, 1900);
}

TEST(ScenePolygon, RandomConvexPolygonsMatchTriangleFan) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    const Vec3 n = Vec3(g(rng), g(rng), g(rng)).normalized();
    const Vec3 u = n.unitOrthogonal(), w = n.cross(u);
    const int sides = 3 + static_cast<int>(seed % 6);
    Polygon p = regular_polygon(sides, 1 + 0.1 * g(rng), Vec3(g(rng), 4 + g(rng), g(rng)), u, w);
    if (seed % 2) std::reverse(p.vertices.begin(), p.vertices.end());  // either winding
    ASSERT_EQ(polygon_problem(p), "");
    Scene s;
    s.polygons.push_back(p);
    for (int i = 0; i < 300; ++i) {
      const Vec3 o(g(rng), g(rng), g(rng));
      const Vec3 target = p.vertices[0] + 1.5 * (g(rng) * u + g(rng) * w);
      const Vec3 d = (target - o).normalized();
      const auto got = raycast(s, o, d, 50);
      const auto want = fan_oracle(p, o, d);
      ASSERT_EQ(got.has_value(), want.has_value()) << "ray " << i;
      if (got) {
        EXPECT_NEAR(*got, *want, 1e-9);
      }
    }
  }
}

TEST(ScenePolygon, NearestOfSeveralAndPrimitiveCount) {
  Scene s;
  s.polygons.push_back(regular_polygon(5, 1, Vec3(0, 5, 0), Vec3::UnitX(), Vec3::UnitZ()));
  s.polygons.push_back(regular_polygon(6, 1, Vec3(0, 3, 0), Vec3::UnitX(), Vec3::UnitZ()));
  EXPECT_EQ(s.primitive_count(), 2u);
  const auto t = raycast(s, Vec3::Zero(), Vec3::UnitY(), 30);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 3, 1e-12);
  EXPECT_FALSE(raycast(s, Vec3::Zero(), Vec3::UnitY(), 2.5).has_value());  // beyond max_t
  EXPECT_FALSE(raycast(s, Vec3::Zero(), -Vec3::UnitY(), 30).has_value());  // behind
}

TEST(ScenePolygon, FormatParseRoundTrip) {
  Scene s;
  s.name = "polygons";
  s.polygons.push_back(
      regular_polygon(7, 0.37, Vec3(0.1, 2.9, 1.3), Vec3(1, 1, 0).normalized(), Vec3::UnitZ()));
  s.polygons.push_back(Polygon{{Vec3(0, 3, 1), Vec3(1, 3, 1), Vec3(1, 3, 2)}});
  s.rectangles.push_back(Rectangle{});
  const std::string text = format_scene(s);
  EXPECT_NE(text.find("\npolygon 0 3 1 1 3 1 1 3 2\n"), std::string::npos) << text;
  const Scene b = parse_scene(text, "again");
  ASSERT_EQ(b.polygons.size(), 2u);
  EXPECT_EQ(b.rectangles.size(), 1u);
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(b.polygons[i].vertices.size(), s.polygons[i].vertices.size());
    for (std::size_t k = 0; k < s.polygons[i].vertices.size(); ++k)
      EXPECT_EQ(b.polygons[i].vertices[k], s.polygons[i].vertices[k]);
  }
  // The documented example line.
  const Scene doc = parse_scene("chronoscan-scene 1\npolygon 0 3 1  1 3 1  1 3 2\n", "doc");
  ASSERT_EQ(doc.polygons.size(), 1u);
  EXPECT_EQ(doc.polygons[0].vertices[2], Vec3(1, 3, 2));
}

TEST(ScenePolygon, BadPolygonsAreRefusedWithTheLine) {
  struct Case {
    const char* body;
    const char* expect;
  };
  const Case cases[] = {
      {"polygon 0 0 0 1 0 0", "at least 3 vertices, found 6 numbers"},
      {"polygon 0 0 0 1 0 0 1 1 0 1", "found 10 numbers"},
      {"polygon 0 0 0 1 0 0 2 0 0", "degenerate"},
      {"polygon 0 0 0 1 0 0 1 1 0 0 1 0.5", "not planar"},
      {"polygon 0 0 0 2 0 0 1 0.2 0 1 2 0", "not convex"},  // a dart
      {"polygon 1 0 0 -0.809 0.588 0 0.309 -0.951 0 0.309 0.951 0 -0.809 -0.588 0",
       "not convex"},  // a pentagram
      {"polygon 0 0 0 1 0 0 nan 1 0", "is not finite"},
      {"polygon 0 0 0 1 0 0 1 x 0", "is not a number"},
      {"polygon 0 0 0 0 0 0 0 0 0", "degenerate"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.body);
    const std::string e = scene_error(c.body);
    EXPECT_EQ(e.rfind("p.scene:2: ", 0), 0u) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
}

TEST(ScenePolygon, SimulatorRefusesABadPolygonAndScansAGoodOne) {
  SimulationOptions o;
  o.seconds = 0.3;
  o.scene.polygons.push_back(Polygon{{Vec3(0, 3, 0), Vec3(1, 3, 0), Vec3(2, 3, 0)}});
  try {
    simulate_capture(o);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("scene.polygons[0]"), std::string::npos) << e.what();
  }
  // A wall-sized square ahead is seen by the simulator.
  o.scene.polygons[0] = regular_polygon(4, 3, Vec3(0, 3, 0.6), Vec3::UnitX(), Vec3::UnitZ());
  const SimulatedCapture cap = simulate_capture(o);
  std::size_t on_wall = 0;
  for (const Vec3& p : cap.points.points)
    if (std::abs(p.y() - 3) < 1e-9) ++on_wall;
  EXPECT_GT(on_wall, 1000u);
}

}  // namespace chronoscan::laser
