// The camera simulator's geometry against ground truth: exact area coverage, the centroid of a
// small polygon at its projection under distortion, analytic depth, checker squares, a
// brute-force ray caster as an independent oracle, and the sample rays against pixel_ray.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "camera/render_test_util.hpp"

namespace chronoscan::camera {
namespace {

using testing::barrel;
using testing::exact_options;
using testing::regular_polygon;
using testing::test_camera;

const Colour kWhite{255, 255, 255};
const Colour kBlack{0, 0, 0};

/// Length of [a0, a1] within [b0, b1].
double overlap(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

TEST(RenderCoverage, FrontoParallelSquareIsItsExactAreaCoverage) {
  const CameraModel camera = test_camera(64, 48, 80);
  const int ss = 8;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> pos(2, 20), size(10, 40);
    const double u0 = pos(rng), v0 = pos(rng), u1 = u0 + size(rng), v1 = v0 + 0.6 * size(rng);
    const double z = 1.7;
    const auto at = [&](double u, double v) {
      return Vec3((u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z);
    };
    RenderScene scene;
    scene.background = kBlack;
    Polygon square;
    square.vertices = {at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)};
    square.texture.colour_a = kWhite;
    scene.polygons = {square};
    const RenderResult r = render(scene, camera, Isometry3::Identity(), exact_options(ss));
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u) {
        const double fx = overlap(u - 0.5, u + 0.5, u0, u1);
        const double fy = overlap(v - 0.5, v + 0.5, v0, v1);
        // Each edge through the pixel moves its axis' sampled fraction by <= 1 / (2 ss).
        const int ex = (std::abs(u - u0) < 0.5) + (std::abs(u - u1) < 0.5);
        const int ey = (std::abs(v - v0) < 0.5) + (std::abs(v - v1) < 0.5);
        const double tolerance = 255.0 * (ex + ey) / (2.0 * ss) + 1e-3;
        for (int c = 0; c < 3; ++c)
          ASSERT_NEAR(r.image.at(u, v, c), 255.0 * fx * fy, tolerance) << u << "," << v;
      }
  }
}

TEST(RenderDistortion, CentroidOfASmallPolygonIsTheProjectionOfItsCentre) {
  const CameraModel camera = test_camera(200, 150, 160, barrel());
  ImagingOptions options = exact_options(16);
  options.blur_sigma_px = 1.0;  // symmetric: moves no centroid
  const SampleRays rays = make_sample_rays(camera, options);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> nx(-0.55, 0.55), ny(-0.4, 0.4), tilt(-0.4, 0.4);
  for (int trial = 0; trial < 10; ++trial) {
    SCOPED_TRACE("seed 42, trial " + std::to_string(trial));
    const double z = 1.2;
    const Vec3 centre(nx(rng) * z, ny(rng) * z, z);
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(tilt(rng), Vec3::UnitX()) * Eigen::AngleAxisd(tilt(rng), Vec3::UnitY()))
            .toRotationMatrix();
    RenderScene scene;
    scene.background = kBlack;
    scene.polygons = {regular_polygon(centre, R.col(0), R.col(1), 0.012, 6, kWhite)};
    const RenderResult r = render(scene, camera, Isometry3::Identity(), options, rays);
    const Vec2 truth = *project(camera, centre);
    double sum = 0, su = 0, sv = 0;
    for (int v = std::max(0, int(truth.y()) - 12); v < std::min(camera.height, int(truth.y()) + 13);
         ++v)
      for (int u = std::max(0, int(truth.x()) - 12);
           u < std::min(camera.width, int(truth.x()) + 13); ++u) {
        const double w = r.image.at(u, v, 1);
        sum += w;
        su += w * u;
        sv += w * v;
      }
    ASSERT_GT(sum, 0);
    EXPECT_NEAR(su / sum, truth.x(), 0.05);
    EXPECT_NEAR(sv / sum, truth.y(), 0.05);
  }
}

/// Where the ray through pixel (u, v) meets the polygon (camera frame = world), if it does
/// (by more than `margin` metres from every edge), by plain 3D geometry.
struct RayHit {
  bool hit = false, near_edge = false;
  double t = 0;  ///< along the unit ray
};

RayHit cast(const Vec3& ray, const Polygon& polygon, double margin) {
  const auto& p = polygon.vertices;
  const Vec3 n = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
  RayHit out;
  const double denom = n.dot(ray);
  if (std::abs(denom) < 1e-12) return out;
  out.t = n.dot(p[0]) / denom;
  if (out.t <= 0) return out;
  const Vec3 x = out.t * ray;
  bool inside = true;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 e = p[(i + 1) % p.size()] - p[i];
    const double side = n.dot(e.cross(x - p[i])) / e.norm();  // > 0 inside (CCW about n)
    if (std::abs(side) < margin) out.near_edge = true;
    inside = inside && side > 0;
  }
  out.hit = inside;
  return out;
}

TEST(RenderDepth, DepthIsTheAnalyticZOfATiltedPlane) {
  const CameraModel camera = test_camera(120, 90, 100, barrel());
  RenderScene scene;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.5, Vec3::UnitY()) * Eigen::AngleAxisd(-0.3, Vec3::UnitX()))
          .toRotationMatrix();
  scene.polygons = {regular_polygon(Vec3(0.1, -0.05, 2.0), R.col(0), R.col(1), 0.9, 5, kWhite)};
  const RenderResult r = render(scene, camera, Isometry3::Identity(), exact_options(2));
  int hits = 0, misses = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Vec3 ray = pixel_ray(camera, Vec2(u, v));
      const RayHit h = cast(ray, scene.polygons[0], 1e-6);
      if (h.near_edge) continue;
      const float z = r.depth.at(u, v);
      if (h.hit) {
        ++hits;
        ASSERT_NEAR(z, h.t * ray.z(), 1e-6 * h.t) << u << "," << v;
      } else {
        ++misses;
        ASSERT_TRUE(std::isnan(z)) << u << "," << v;
      }
    }
  EXPECT_GT(hits, 1000);
  EXPECT_GT(misses, 1000);
}

/// A chessboard of cols x rows squares of `square` metres, corner at the origin of the
/// board frame (x along cols, y along rows), at pose T_world_board.
Polygon chessboard(const Isometry3& T_world_board, int cols, int rows, double square) {
  Polygon p;
  for (const auto& c : {Vec3(0, 0, 0), Vec3(cols * square, 0, 0),
                        Vec3(cols * square, rows * square, 0), Vec3(0, rows * square, 0)})
    p.vertices.push_back(T_world_board * c);
  p.texture.kind = Texture::Kind::kChecker;
  p.texture.colour_a = {250, 240, 230};
  p.texture.colour_b = {15, 20, 25};
  p.texture.origin = T_world_board.translation();
  p.texture.u_axis = T_world_board.linear().col(0);
  p.texture.v_axis = T_world_board.linear().col(1);
  p.texture.square_m = square;
  return p;
}

TEST(RenderChecker, EverySquareCentreHasItsSquaresColour) {
  const CameraModel camera = test_camera(240, 180, 220, barrel());
  Isometry3 T_world_board = Isometry3::Identity();
  T_world_board.linear() =
      (Eigen::AngleAxisd(0.35, Vec3::UnitY()) * Eigen::AngleAxisd(0.2, Vec3::UnitX()))
          .toRotationMatrix();
  T_world_board.translation() = Vec3(-0.2, -0.15, 0.9);
  Isometry3 T_camera_world = Isometry3::Identity();
  T_camera_world.translation() = Vec3(0.02, 0.01, 0.05);
  RenderScene scene;
  scene.polygons = {chessboard(T_world_board, 9, 7, 0.045)};
  const RenderResult r = render(scene, camera, T_camera_world, exact_options(4));
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 9; ++i) {
      SCOPED_TRACE("square " + std::to_string(i) + "," + std::to_string(j));
      const Vec3 centre = T_world_board * Vec3((i + 0.5) * 0.045, (j + 0.5) * 0.045, 0);
      const Vec2 px = *project(camera, T_camera_world * centre);
      const Colour& want = (i + j) % 2 == 0 ? scene.polygons[0].texture.colour_a
                                            : scene.polygons[0].texture.colour_b;
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(r.image.at(int(std::lround(px.x())), int(std::lround(px.y())), c), want[c],
                    1e-3);
    }
}

TEST(SampleRays, InterpolatedSamplesFollowPixelRay) {
  const CameraModel camera = test_camera(160, 120, 110, barrel());
  ImagingOptions options = exact_options(4);
  const SampleRays rays = make_sample_rays(camera, options);
  double worst_px = 0;
  std::vector<double> xy(2 * 16);
  for (int v = 0; v < camera.height; v += 7)
    for (int u = 0; u < camera.width; u += 5) {
      rays.samples(u, v, xy.data());
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
          const Vec3 ray =
              pixel_ray(camera, Vec2(u + (i + 0.5) / 4 - 0.5, v + (j + 0.5) / 4 - 0.5));
          const double ex = (xy[2 * (j * 4 + i)] - ray.x() / ray.z()) * camera.fx;
          const double ey = (xy[2 * (j * 4 + i) + 1] - ray.y() / ray.z()) * camera.fy;
          worst_px = std::max(worst_px, std::hypot(ex, ey));
        }
    }
  EXPECT_LT(worst_px, 1e-5);  // 3e-6 px measured at the corners of this wide-angle lens
  EXPECT_GT(worst_px, 0);     // the interpolation is doing something: the camera is distorted
}

}  // namespace
}  // namespace chronoscan::camera
