// The camera simulator against a brute-force ray caster written independently here: every
// sample's ray from camera::pixel_ray, intersected in 3D with every polygon (plane hit, then
// inside every edge), nearest hit wins, checker colour from the world-frame hit point. Seeded
// random scenes of overlapping, tilted polygons, one reaching behind the camera.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "camera/render_test_util.hpp"

namespace chronoscan::camera {
namespace {

using testing::barrel;
using testing::exact_options;
using testing::test_camera;

/// Distance along the unit ray (camera frame) to the polygon (camera-frame vertices), or
/// +infinity for a miss.
double hit_distance(const Vec3& ray, const std::vector<Vec3>& p) {
  Vec3 n = Vec3::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) n += p[i].cross(p[(i + 1) % p.size()]);
  const double denom = n.dot(ray);
  const double inf = std::numeric_limits<double>::infinity();
  if (std::abs(denom) < 1e-15) return inf;
  const double t = n.dot(p[0]) / denom;
  if (t <= 0) return inf;
  const Vec3 x = t * ray;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (n.dot((p[(i + 1) % p.size()] - p[i]).cross(x - p[i])) < 0) return inf;
  return t;
}

Colour oracle_colour(const Polygon& polygon, const Vec3& x_world) {
  const Texture& t = polygon.texture;
  if (t.kind == Texture::Kind::kSolid) return t.colour_a;
  const double s = (x_world - t.origin).dot(t.u_axis) / t.square_m;
  const double r = (x_world - t.origin).dot(t.v_axis) / t.square_m;
  const long parity = static_cast<long>(std::floor(s)) + static_cast<long>(std::floor(r));
  return parity % 2 == 0 ? t.colour_a : t.colour_b;
}

/// A random convex polygon: n points on an ellipse, in a random plane near `centre`.
Polygon random_polygon(std::mt19937_64& rng, const Vec3& centre, double radius) {
  std::uniform_real_distribution<double> uni(-1, 1);
  const Vec3 axis = Vec3(uni(rng), uni(rng), uni(rng)).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.2 * uni(rng), axis).toRotationMatrix();
  const int n = 3 + static_cast<int>(rng() % 4);
  const double squash = 0.5 + 0.5 * std::abs(uni(rng)), phase = 3 * uni(rng);
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const double phi = phase + 2 * M_PI * i / n;
    p.vertices.push_back(centre +
                         radius * (std::cos(phi) * R.col(0) + squash * std::sin(phi) * R.col(1)));
  }
  p.texture.colour_a = {float(rng() % 256), float(rng() % 256), float(rng() % 256)};
  if (rng() % 2 == 0) {
    p.texture.kind = Texture::Kind::kChecker;
    p.texture.colour_b = {float(rng() % 256), float(rng() % 256), float(rng() % 256)};
    p.texture.origin = centre;
    p.texture.u_axis = R.col(0);
    p.texture.v_axis = R.col(1);
    p.texture.square_m = 0.03 + 0.05 * std::abs(uni(rng));
  }
  return p;
}

TEST(RenderOracle, MatchesABruteForceRayCaster) {
  const CameraModel camera = test_camera(48, 36, 45, barrel());
  const int ss = 3;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(-1, 1);
    RenderScene scene;
    scene.background = {10, 20, 30};
    for (int i = 0; i < 5; ++i)
      scene.polygons.push_back(
          random_polygon(rng, Vec3(0.3 * uni(rng), 0.25 * uni(rng), 1 + 0.3 * uni(rng)), 0.3));
    Polygon floor;  // reaches behind the camera: no bounding-box culling for it
    floor.vertices = {Vec3(-3, 0.3, -2), Vec3(3, 0.3, -2), Vec3(3, 0.4, 6), Vec3(-3, 0.4, 6)};
    floor.texture.colour_a = {90, 140, 60};
    scene.polygons.push_back(floor);
    Isometry3 T_camera_world = Isometry3::Identity();
    T_camera_world.linear() = Eigen::AngleAxisd(0.05 * uni(rng), Vec3::UnitY()).toRotationMatrix();
    T_camera_world.translation() = Vec3(0.02 * uni(rng), 0.02 * uni(rng), 0);
    const RenderResult r = render(scene, camera, T_camera_world, exact_options(ss));

    std::vector<std::vector<Vec3>> in_camera;
    for (const Polygon& p : scene.polygons) {
      in_camera.emplace_back();
      for (const Vec3& v : p.vertices) in_camera.back().push_back(T_camera_world * v);
    }
    int covered = 0;
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        double sum[3] = {0, 0, 0};
        for (int j = 0; j < ss; ++j)
          for (int i = 0; i < ss; ++i) {
            const Vec3 ray =
                pixel_ray(camera, Vec2(u + (i + 0.5) / ss - 0.5, v + (j + 0.5) / ss - 0.5));
            double best = std::numeric_limits<double>::infinity();
            Colour c = scene.background;
            for (std::size_t k = 0; k < in_camera.size(); ++k) {
              const double t = hit_distance(ray, in_camera[k]);
              if (t < best) {
                best = t;
                c = oracle_colour(scene.polygons[k], T_camera_world.inverse() * (t * ray));
              }
            }
            for (int ch = 0; ch < 3; ++ch) sum[ch] += c[ch];
          }
        for (int ch = 0; ch < 3; ++ch)
          ASSERT_NEAR(r.image.at(u, v, ch), sum[ch] / (ss * ss), 1e-3)
              << u << "," << v << " ch " << ch;
        covered += !std::isnan(r.depth.at(u, v));
      }
    EXPECT_GT(covered, camera.width * camera.height / 2);
  }
}

}  // namespace
}  // namespace chronoscan::camera
