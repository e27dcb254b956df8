// Spherical k-means (Algorithm 7, app. E): seeded von-Mises-like clusters recover their
// centres; the objective (sum of cosines) never decreases; the centres are the normalised
// means of their members (eq. E.3) and no unit vector beats them (eq. E.2).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <stdexcept>

#include "chronoscan/calib/spherical_kmeans.hpp"

namespace chronoscan::calib {
namespace {

using V3 = Eigen::Vector3d;

/// Unit vectors scattered about `centre` by an isotropic Gaussian of `spread` rad across it
/// (a von Mises-Fisher-like cluster for small spreads).
void add_cluster(const V3& centre, double spread, int n, std::mt19937_64& rng,
                 std::vector<V3>* out) {
  std::normal_distribution<double> g(0, spread);
  const V3 a = centre.unitOrthogonal(), b = centre.cross(a);
  for (int i = 0; i < n; ++i) out->push_back((centre + g(rng) * a + g(rng) * b).normalized());
}

V3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  return V3(g(rng), g(rng), g(rng)).normalized();
}

}  // namespace

TEST(SphericalKMeans, RecoversSeededClusterCentres) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    // Five directions like the target's (fig. 4.13): one ahead and four 45-55 deg around it.
    const V3 f = random_unit(rng), a = f.unitOrthogonal(), b = f.cross(a);
    const std::vector<V3> truth = {f, (f + a).normalized(), (f - a).normalized(),
                                   (f + 1.3 * b).normalized(), (f - 1.3 * b).normalized()};
    std::vector<V3> x;
    for (const V3& t : truth) add_cluster(t, 0.05, 300, rng, &x);
    // Seeds 15 deg off the truth.
    std::vector<V3> seeds;
    for (const V3& t : truth) seeds.push_back((t + 0.27 * t.unitOrthogonal()).normalized());
    const SphericalKMeansResult r = spherical_kmeans(x, seeds);
    ASSERT_TRUE(r.converged);
    ASSERT_EQ(r.centres.size(), 5u);
    for (std::size_t i = 0; i < 5; ++i)
      EXPECT_LT(std::acos(std::min(1.0, r.centres[i].dot(truth[i]))), 0.01) << "centre " << i;
    int right = 0;
    for (std::size_t j = 0; j < x.size(); ++j)
      right += r.assignment[j] == static_cast<int>(j / 300);
    EXPECT_GT(right, 0.99 * x.size());
  }
}

TEST(SphericalKMeans, ObjectiveNeverDecreasesAndCentresAreNormalisedMeans) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::vector<V3> x;
    const int clusters = 2 + static_cast<int>(seed % 5);
    for (int c = 0; c < clusters; ++c) add_cluster(random_unit(rng), 0.4, 50, rng, &x);
    for (int i = 0; i < 30; ++i) x.push_back(random_unit(rng) * (0.5 + i % 3));  // not unit
    std::vector<V3> seeds;
    for (int c = 0; c < clusters + 1; ++c) seeds.push_back(random_unit(rng));
    const SphericalKMeansResult r = spherical_kmeans(x, seeds, 200);
    ASSERT_EQ(r.objective.size(), static_cast<std::size_t>(r.iterations));
    for (std::size_t i = 1; i < r.objective.size(); ++i)
      EXPECT_GE(r.objective[i], r.objective[i - 1] - 1e-9) << "iteration " << i;
    EXPECT_TRUE(r.converged);
    // Eq. (E.3): each centre with members is the normalised mean of its (normalised) members,
    // and by eq. (E.2) no other unit vector has a larger sum of cosines to them.
    for (std::size_t i = 0; i < r.centres.size(); ++i) {
      V3 sum = V3::Zero();
      int members = 0;
      for (std::size_t j = 0; j < x.size(); ++j)
        if (r.assignment[j] == static_cast<int>(i)) sum += x[j].normalized(), ++members;
      EXPECT_NEAR(r.centres[i].norm(), 1, 1e-12);
      if (members == 0) continue;
      EXPECT_LT((r.centres[i] - sum.normalized()).norm(), 1e-12);
      for (int k = 0; k < 20; ++k)
        EXPECT_LE(sum.dot(random_unit(rng)), sum.dot(r.centres[i]) + 1e-12);
    }
    // Converged: every vector's own centre is (one of) its closest.
    for (std::size_t j = 0; j < x.size(); ++j)
      for (const V3& c : r.centres)
        EXPECT_LE(x[j].normalized().dot(c),
                  x[j].normalized().dot(r.centres[r.assignment[j]]) + 1e-12);
  }
}

TEST(SphericalKMeans, EmptyClusterKeepsItsDirectionAndLimits) {
  const std::vector<V3> x = {V3::UnitX(), V3(1, 0.1, 0).normalized()};
  const SphericalKMeansResult r = spherical_kmeans(x, {V3(1, 0, 0), V3(0, 0, -2)});
  EXPECT_EQ(r.centres[1], V3(0, 0, -1));
  EXPECT_EQ(r.assignment, (std::vector<int>{0, 0}));
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 2);  // the second pass sees the same assignment
  const SphericalKMeansResult one = spherical_kmeans(x, {V3(0, 1, 0), V3(0, 0, 1)}, 1);
  EXPECT_EQ(one.iterations, 1);
  EXPECT_FALSE(one.converged);
  EXPECT_THROW(spherical_kmeans(x, {}), std::invalid_argument);
  EXPECT_THROW(spherical_kmeans(x, {V3::UnitX()}, 0), std::invalid_argument);
  EXPECT_TRUE(spherical_kmeans({}, {V3::UnitX()}).converged);
}

}  // namespace chronoscan::calib
