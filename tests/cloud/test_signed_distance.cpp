// Hoppe's signed distance (Eq. 2.4) against brute force over random tangent planes, its
// sign, the rho + delta cutoff of sec. 2.5, and the rho/delta estimators on a plane of known
// spacing and noise.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/signed_distance.hpp"

namespace cc = chronoscan::cloud;

namespace {

struct Planes {
  std::vector<cc::Vec3> centres, normals;
};

Planes random_planes(std::uint64_t seed, std::size_t n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 1);
  Planes p;
  for (std::size_t i = 0; i < n; ++i) {
    p.centres.emplace_back(u(rng), u(rng), u(rng));
    p.normals.push_back(cc::Vec3(g(rng), g(rng), g(rng)).normalized());
  }
  return p;
}

// The oracle: nearest centre by brute force, then Eq. (2.4) and the projection distance.
std::pair<double, double> brute(const Planes& p, const cc::Vec3& q) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < p.centres.size(); ++i)
    if ((q - p.centres[i]).squaredNorm() < (q - p.centres[best]).squaredNorm()) best = i;
  const double f = (q - p.centres[best]).dot(p.normals[best]);
  const cc::Vec3 z = q - f * p.normals[best];
  return {f, (z - p.centres[best]).norm()};
}

}  // namespace

TEST(SignedDistance, MatchesBruteForceOnRandomPlanes) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const auto p = random_planes(seed, 50 + 30 * seed);
    const double rho = 0.15, delta = 0.03;
    const cc::SignedDistance off(p.centres, p.normals, {rho, delta, false}, {});
    const cc::SignedDistance on(p.centres, p.normals, {rho, delta, true}, {});
    std::mt19937_64 rng(seed * 31);
    std::uniform_real_distribution<double> u(-1.3, 1.3);
    std::size_t undefined = 0;
    for (int k = 0; k < 400; ++k) {
      const cc::Vec3 q(u(rng), u(rng), u(rng));
      const auto [f, lateral] = brute(p, q);
      const auto a = off(q), b = on(q);
      ASSERT_TRUE(a) << "seed " << seed << " query " << k;
      ASSERT_NEAR(*a, f, 1e-12) << "seed " << seed << " query " << k;
      if (std::abs(lateral - (rho + delta)) < 1e-9) continue;  // too close to the threshold
      ASSERT_EQ(b.has_value(), lateral < rho + delta) << "seed " << seed << " query " << k;
      if (b) {
        ASSERT_NEAR(*b, f, 1e-12) << "seed " << seed;
      }
      undefined += !b;
    }
    EXPECT_GT(undefined, 0u) << "seed " << seed;
    // Batch evaluation agrees (NaN where undefined).
    std::vector<cc::Vec3> qs = {cc::Vec3(0.1, 0.2, 0.3), cc::Vec3(5, 5, 5)};
    double out[2];
    on.evaluate(qs.data(), qs.size(), out);
    EXPECT_TRUE(std::isnan(out[1]));
    if (auto v = on(qs[0])) {
      EXPECT_EQ(out[0], *v);
    }
  }
}

TEST(SignedDistance, SignInFrontAndBehindAndCutoffRadius) {
  const std::vector<cc::Vec3> c = {cc::Vec3(0, 0, 0)}, n = {cc::Vec3(0, 0, 1)};
  const cc::SignedDistance sdf(c, n, {}, {0.1, 0.02});  // rho and delta from DensityNoise
  EXPECT_DOUBLE_EQ(sdf.cutoff_radius(), 0.12);
  EXPECT_NEAR(*sdf(cc::Vec3(0.01, 0, 0.05)), 0.05, 1e-15);     // in front
  EXPECT_NEAR(*sdf(cc::Vec3(0, -0.02, -0.07)), -0.07, 1e-15);  // behind
  EXPECT_TRUE(sdf(cc::Vec3(0.119, 0, 3.0)));                   // only the lateral offset counts
  EXPECT_FALSE(sdf(cc::Vec3(0.121, 0, 0.0)));
  EXPECT_FALSE(sdf(cc::Vec3(0.1, 0.1, 0.0)));
  const cc::SignedDistance no_cutoff(c, n, {0, 0, false}, {0.1, 0.02});
  ASSERT_TRUE(no_cutoff(cc::Vec3(50, 0, 1)));
  EXPECT_NEAR(*no_cutoff(cc::Vec3(50, 0, 1)), 1, 1e-15);
  // Options override the estimates.
  const cc::SignedDistance wide(c, n, {1.0, 0.0, true}, {0.1, 0.02});
  EXPECT_DOUBLE_EQ(wide.cutoff_radius(), 1.02);
  EXPECT_TRUE(wide(cc::Vec3(0.5, 0, 0)));
  // Copies share the planes.
  const cc::SignedDistance copy = sdf;
  EXPECT_EQ(copy(cc::Vec3(0, 0, 0.03)), sdf(cc::Vec3(0, 0, 0.03)));
}

TEST(SignedDistance, RejectsViolatedPreconditions) {
  const std::vector<cc::Vec3> c = {cc::Vec3(0, 0, 0)}, n = {cc::Vec3(0, 0, 1)};
  EXPECT_THROW(cc::SignedDistance({}, {}, {}, {0.1, 0}), std::invalid_argument);
  EXPECT_THROW(cc::SignedDistance(c, {}, {}, {0.1, 0}), std::invalid_argument);
  EXPECT_THROW(cc::SignedDistance(c, {cc::Vec3(0, 0, 2)}, {}, {0.1, 0}), std::invalid_argument);
  EXPECT_THROW(cc::SignedDistance({cc::Vec3(NAN, 0, 0)}, n, {}, {0.1, 0}), std::invalid_argument);
  EXPECT_THROW(cc::SignedDistance(c, n, {}, {0, 0}), std::invalid_argument);  // cutoff needs rho
  EXPECT_NO_THROW(cc::SignedDistance(c, n, {0, 0, false}, {0, 0}));
  EXPECT_THROW(cc::SignedDistance(c, n, {-1, 0, true}, {}), std::invalid_argument);
  EXPECT_NE((cc::SdfOptions{0, NAN, true}).validate(), "");
  EXPECT_EQ(cc::SdfOptions{}.validate(), "");
  const cc::KdTree tree(c);
  EXPECT_THROW(cc::estimate_density_noise(c, {}, {}, tree), std::invalid_argument);
  EXPECT_THROW(cc::estimate_density_noise({}, {}, {}, tree), std::invalid_argument);
}

TEST(SdfEstimate, DensityAndNoiseOfANoisyPlaneWithinAFactorOfTwo) {
  // A square lattice of spacing s on z = 0 with Gaussian noise sigma along z, tangent planes
  // as centroids of 8-neighbourhoods with the true normal. Truths (sec. 2.5): the covering
  // radius s / sqrt(2) for rho, the 95 % bound 1.96 sigma of |e| for delta.
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (double sigma : {0.0, 0.001, 0.004}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " sigma " + std::to_string(sigma));
      const double s = 0.01;
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> g(0, sigma > 0 ? sigma : 1);
      std::vector<cc::Vec3> pts;
      for (int i = 0; i < 120; ++i)
        for (int j = 0; j < 120; ++j) pts.emplace_back(i * s, j * s, sigma > 0 ? g(rng) : 0.0);
      const cc::KdTree raw(pts);
      std::vector<cc::Vec3> centres, normals;
      std::vector<std::uint32_t> idx;
      std::vector<double> d2;
      for (const auto& p : pts) {
        raw.knn(p, 8, &idx, &d2);
        cc::Vec3 m = cc::Vec3::Zero();
        for (auto k : idx) m += pts[k];
        centres.push_back(m / static_cast<double>(idx.size()));
        normals.emplace_back(0, 0, 1);
      }
      const cc::KdTree tree(centres);
      const auto dn = cc::estimate_density_noise(centres, normals, pts, tree, 2);
      const double rho_true = s / std::sqrt(2.0), delta_true = 1.96 * sigma;
      std::printf(
          "[ estimate ] seed %llu sigma %.3f: rho %.5f (truth %.5f), delta %.5f (truth %.5f)\n",
          static_cast<unsigned long long>(seed), sigma, dn.rho, rho_true, dn.delta, delta_true);
      EXPECT_GE(dn.rho, rho_true / 2);
      EXPECT_LE(dn.rho, rho_true * 2);
      if (sigma > 0) {
        EXPECT_GE(dn.delta, delta_true / 2);
        EXPECT_LE(dn.delta, delta_true * 2);
      } else {
        EXPECT_LT(dn.delta, 1e-12);
      }
    }
  }
}
