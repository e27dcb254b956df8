// Surface comparison: identical samplings, concentric spheres of known separation, flipped
// normals, area-weighted sampling and the exact point-to-triangle distance against
// brute-force oracles.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "chronoscan/cloud/surface_metrics.hpp"

namespace cc = chronoscan::cloud;

namespace {

std::vector<cc::Vec3> sphere_points(std::size_t n, double r, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<cc::Vec3> p;
  for (std::size_t i = 0; i < n; ++i) {
    cc::Vec3 v(g(rng), g(rng), g(rng));
    p.push_back(r * v.normalized());
  }
  return p;
}

cc::TriangleMesh unit_square_xy() {
  cc::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

}  // namespace

TEST(SurfaceMetrics, IdenticalSamplingsGiveZero) {
  const auto p = sphere_points(3000, 1.0, 11);
  std::vector<cc::Vec3> n;
  for (const auto& x : p) n.push_back(x.normalized());
  const auto r = cc::compare_surfaces(p, n, p, n, 2);
  EXPECT_EQ(r.chamfer_mean, 0);
  EXPECT_EQ(r.hausdorff, 0);
  EXPECT_EQ(r.a_to_b_p95, 0);
  ASSERT_TRUE(r.normal_error_median_deg);
  EXPECT_NEAR(*r.normal_error_median_deg, 0, 1e-6);
  EXPECT_EQ(r.samples_a, 3000u);
  EXPECT_EQ(r.samples_b, 3000u);
}

TEST(SurfaceMetrics, ConcentricSpheresAreTheirSeparationApart) {
  // Dense samplings, so that the nearest sample is nearly the closest point: the distance
  // exceeds d by about spacing^2 / (2 d) on average, more at the largest gaps (Hausdorff).
  const double r = 1.0, d = 0.05;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto a = sphere_points(100000, r, seed), b = sphere_points(100000, r + d, seed + 100);
    const auto c = cc::compare_surfaces(a, {}, b, {}, 2);
    EXPECT_NEAR(c.a_to_b_mean, d, 0.05 * d);
    EXPECT_NEAR(c.chamfer_mean, d, 0.05 * d);
    EXPECT_NEAR(c.hausdorff, d, 0.3 * d);
    EXPECT_GE(c.hausdorff, d);
    EXPECT_GE(c.a_to_b_p95, d);
    EXPECT_FALSE(c.normal_error_median_deg);
  }
}

TEST(SurfaceMetrics, FlippedNormalsAre180DegreesSigned) {
  const auto p = sphere_points(2000, 1.0, 5);
  std::vector<cc::Vec3> n, flipped;
  for (const auto& x : p) {
    n.push_back(x.normalized());
    flipped.push_back(-x.normalized());
  }
  const auto c = cc::compare_surfaces(p, n, p, flipped, 1);
  ASSERT_TRUE(c.normal_error_median_deg && c.normal_error_unsigned_median_deg);
  EXPECT_NEAR(*c.normal_error_median_deg, 180.0, 1e-6);
  EXPECT_NEAR(*c.normal_error_unsigned_median_deg, 0.0, 1e-6);
}

TEST(SurfaceMetrics, SamplingIsAreaWeightedAndSeeded) {
  // Two triangles: the unit square z = 0 (area 1) and a 2 x 3 right triangle at x = 5 (area 3).
  cc::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {5, 0, 0}, {5, 2, 0}, {5, 0, 3}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}};
  std::vector<cc::Vec3> normals;
  const auto p = cc::sample_surface(m, 40000, 99, &normals);
  ASSERT_EQ(p.size(), 40000u);
  ASSERT_EQ(normals.size(), p.size());
  std::size_t on_square = 0;
  double mean_x = 0, mean_y = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i].x() < 2) {
      ++on_square;
      mean_x += p[i].x();
      mean_y += p[i].y();
      EXPECT_NEAR(p[i].z(), 0, 1e-15);
      EXPECT_NEAR(normals[i].z(), 1, 1e-12);
    } else {
      EXPECT_NEAR(normals[i].x(), 1, 1e-12);
      EXPECT_LE(p[i].y() / 2 + p[i].z() / 3, 1 + 1e-12);
    }
  }
  EXPECT_NEAR(static_cast<double>(on_square) / 40000, 0.25, 0.01);
  EXPECT_NEAR(mean_x / static_cast<double>(on_square), 0.5, 0.01);  // uniform on the square
  EXPECT_NEAR(mean_y / static_cast<double>(on_square), 0.5, 0.01);
  EXPECT_EQ(cc::sample_surface(m, 100, 99), std::vector<cc::Vec3>(p.begin(), p.begin() + 100));
  EXPECT_NE(cc::sample_surface(m, 100, 98), std::vector<cc::Vec3>(p.begin(), p.begin() + 100));
  cc::TriangleMesh empty;
  EXPECT_THROW(cc::sample_surface(empty, 1, 1), std::invalid_argument);
  EXPECT_TRUE(cc::sample_surface(empty, 0, 1).empty());
  EXPECT_THROW(cc::compare_surfaces({}, {}, p, {}), std::invalid_argument);
  EXPECT_THROW(cc::compare_surfaces(p, {cc::Vec3::UnitZ()}, p, {}), std::invalid_argument);
}

TEST(SurfaceMetrics, PointToTriangleDistanceMatchesDenseSampling) {
  const auto m = unit_square_xy();
  EXPECT_NEAR(cc::point_to_mesh_distance(cc::Vec3(0.3, 0.6, 2), m), 2, 1e-15);             // face
  EXPECT_NEAR(cc::point_to_mesh_distance(cc::Vec3(2, 0.5, 0), m), 1, 1e-15);               // edge
  EXPECT_NEAR(cc::point_to_mesh_distance(cc::Vec3(-1, -1, 1), m), std::sqrt(3.0), 1e-15);  // corner
  // Random triangles and queries against the minimum over a fine barycentric grid.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const cc::Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const cc::Vec3 q(2 * u(rng), 2 * u(rng), 2 * u(rng));
    double best = 1e9;
    const int n = 400;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double s = double(i) / n, t = double(j) / n;
        best = std::min(best, (a + s * (b - a) + t * (c - a) - q).norm());
      }
    const double d = cc::point_to_triangle_distance(q, a, b, c);
    EXPECT_LE(d, best + 1e-12) << "trial " << trial;
    EXPECT_GE(d, best - 0.01) << "trial " << trial;
  }
}
