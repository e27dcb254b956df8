// The kd-tree against brute force on seeded random clouds (uniform, clustered, on a
// plane, with duplicates), and the parallel loop.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <random>
#include <stdexcept>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/parallel.hpp"

namespace cc = chronoscan::cloud;

namespace {

std::vector<cc::Vec3> random_cloud(std::uint64_t seed, std::size_t n, int kind) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.01);
  std::vector<cc::Vec3> p;
  for (std::size_t i = 0; i < n; ++i) {
    if (kind == 0) p.emplace_back(u(rng), u(rng), u(rng));
    if (kind == 1) p.emplace_back(0.1 * std::floor(4 * u(rng)) + g(rng), g(rng), u(rng));
    if (kind == 2) p.emplace_back(u(rng), u(rng), 0.0);  // flat: one axis degenerate
    if (kind == 3)
      p.emplace_back(std::round(3 * u(rng)), std::round(3 * u(rng)), 0.0);  // duplicates
  }
  return p;
}

std::vector<std::pair<double, std::uint32_t>> brute(const std::vector<cc::Vec3>& p,
                                                    const cc::Vec3& q) {
  std::vector<std::pair<double, std::uint32_t>> d;
  for (std::uint32_t i = 0; i < p.size(); ++i) d.emplace_back((p[i] - q).squaredNorm(), i);
  std::sort(d.begin(), d.end());
  return d;
}

}  // namespace

TEST(KdTree, KnnAndRadiusMatchBruteForce) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const int kind = static_cast<int>(seed % 4);
    const auto pts = random_cloud(seed, 50 + 37 * seed, kind);
    cc::KdTree tree(pts, 1 + seed % 20);
    std::mt19937_64 rng(seed * 77);
    std::uniform_real_distribution<double> u(-1.2, 1.2);
    for (int q = 0; q < 20; ++q) {
      const cc::Vec3 x(u(rng), u(rng), kind >= 2 ? 0.0 : u(rng));
      const auto want = brute(pts, x);
      const std::size_t k = 1 + static_cast<std::size_t>(q) * 3;
      std::vector<std::uint32_t> idx;
      std::vector<double> d2;
      tree.knn(x, k, &idx, &d2);
      ASSERT_EQ(idx.size(), std::min(k, pts.size())) << "seed " << seed;
      std::vector<std::uint32_t> sorted_idx = idx;
      std::sort(sorted_idx.begin(), sorted_idx.end());
      ASSERT_EQ(std::adjacent_find(sorted_idx.begin(), sorted_idx.end()), sorted_idx.end());
      for (std::size_t j = 0; j < idx.size(); ++j) {
        // Distances agree exactly with brute force, rank by rank; each index has the
        // distance reported; among equal distances indices ascend. (Which of several
        // points tied at the k-th distance are returned is unspecified.)
        ASSERT_EQ(d2[j], want[j].first) << "seed " << seed << " query " << q << " rank " << j;
        ASSERT_EQ((pts[idx[j]] - x).squaredNorm(), d2[j]) << "seed " << seed << " rank " << j;
        if (j > 0 && d2[j] == d2[j - 1]) {
          ASSERT_LT(idx[j - 1], idx[j]) << "seed " << seed;
        }
        if (d2[j] < want[idx.size() - 1].first) {
          ASSERT_EQ(idx[j], want[j].second) << "seed " << seed;
        }
      }
      const double r = 0.05 + 0.02 * q;
      std::vector<std::pair<std::uint32_t, double>> in;
      tree.radius(x, r, &in);
      std::size_t expected = 0;
      for (const auto& w : want) expected += w.first <= r * r;
      ASSERT_EQ(in.size(), expected) << "seed " << seed << " query " << q;
      for (std::size_t j = 1; j < in.size(); ++j) ASSERT_LE(in[j - 1].second, in[j].second);
    }
  }
}

TEST(KdTree, GraphExcludesSelfAndMatchesQueries) {
  const auto pts = random_cloud(5, 3000, 0);
  cc::KdTree tree(pts);
  const auto g = tree.knn_graph(12, 2);
  ASSERT_EQ(g.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); i += 97) {
    const auto want = brute(pts, pts[i]);
    ASSERT_EQ(g.count[i], 12u);
    for (std::size_t j = 0; j < 12; ++j) {
      EXPECT_NE(g.neighbours(i)[j], i);
      EXPECT_FLOAT_EQ(g.distances(i)[j], static_cast<float>(want[j + 1].first)) << i;
    }
  }
}

TEST(KdTree, TinyAndEmptyClouds) {
  std::vector<cc::Vec3> none;
  cc::KdTree empty(none);
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  empty.knn(cc::Vec3::Zero(), 5, &idx, &d2);
  EXPECT_TRUE(idx.empty());
  EXPECT_THROW(empty.nearest(cc::Vec3::Zero()), std::invalid_argument);
  EXPECT_EQ(empty.knn_graph(4).size(), 0u);
  std::vector<cc::Vec3> two = {cc::Vec3(0, 0, 0), cc::Vec3(1, 0, 0)};
  cc::KdTree t(two);
  const auto g = t.knn_graph(4);
  EXPECT_EQ(g.count[0], 1u);
  EXPECT_EQ(g.neighbours(0)[0], 1u);
  EXPECT_THROW(cc::KdTree(two, 0), std::invalid_argument);
}

TEST(ParallelFor, CoversEveryIndexOnceAndPropagatesErrors) {
  for (unsigned threads : {1u, 2u, 3u}) {
    std::vector<std::atomic<int>> hits(10007);
    cc::parallel_for(
        hits.size(),
        [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) ++hits[i];
        },
        threads, 100);
    for (const auto& h : hits) ASSERT_EQ(h.load(), 1);
  }
  EXPECT_THROW(cc::parallel_for(
                   1000,
                   [](std::size_t b, std::size_t) {
                     if (b >= 500) throw std::runtime_error("x");
                   },
                   2, 10),
               std::runtime_error);
}
