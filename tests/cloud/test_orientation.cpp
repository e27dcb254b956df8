// Normal orientation (thesis sec. 2.3.3, eq. 2.2-2.3, app. C) on shapes with known outward
// normals (sphere, torus, cube, thin box) whose estimated normals are scrambled, and the
// spanning forest against a brute-force Kruskal on small graphs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <tuple>

#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/cloud/orientation.hpp"

namespace cc = chronoscan::cloud;

namespace {

struct Shape {
  std::vector<cc::Vec3> points;
  std::vector<cc::Vec3> truth;  // outward unit normals
};

Shape sphere(std::uint64_t seed, std::size_t n, double noise) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  Shape s;
  for (std::size_t i = 0; i < n; ++i) {
    const cc::Vec3 d = cc::Vec3(g(rng), g(rng), g(rng)).normalized();
    s.points.push_back(d * (1 + noise * g(rng)));
    s.truth.push_back(d);
  }
  return s;
}

// Torus about z: tube radius r around the circle of radius R, area-uniform.
Shape torus(std::uint64_t seed, std::size_t n, double R, double r, double noise) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI), w(0, 1);
  std::normal_distribution<double> g(0, 1);
  Shape s;
  while (s.points.size() < n) {
    const double a = u(rng), b = u(rng);
    if (w(rng) > (R + r * std::cos(b)) / (R + r)) continue;
    const cc::Vec3 c(R * std::cos(a), R * std::sin(a), 0);
    const cc::Vec3 d(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
    s.points.push_back(c + d * (r + noise * g(rng)));
    s.truth.push_back(d);
  }
  return s;
}

// Surface of the box [-h, h]^3 scaled per axis by `size`, area-uniform.
Shape box(std::uint64_t seed, std::size_t n, const cc::Vec3& size, double noise) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  std::normal_distribution<double> g(0, 1);
  const double areas[3] = {size.y() * size.z(), size.x() * size.z(), size.x() * size.y()};
  const double total = areas[0] + areas[1] + areas[2];
  Shape s;
  for (std::size_t i = 0; i < n; ++i) {
    const double pick = w(rng) * total;
    const int axis = pick < areas[0] ? 0 : pick < areas[0] + areas[1] ? 1 : 2;
    const double sign = w(rng) < 0.5 ? -1 : 1;
    cc::Vec3 p(u(rng), u(rng), u(rng));
    p[axis] = sign;
    p = p.cwiseProduct(size / 2);
    cc::Vec3 nn = cc::Vec3::Zero();
    nn[axis] = sign;
    s.points.push_back(p + noise * g(rng) * nn);
    s.truth.push_back(nn);
  }
  return s;
}

// Estimated (unoriented) planes with their signs scrambled.
cc::TangentPlanes scrambled_planes(const Shape& s, std::uint64_t seed, std::size_t k = 20) {
  const cc::KdTree tree(s.points);
  cc::NormalOptions o;
  o.k = k;
  auto t = cc::estimate_tangent_planes(s.points, tree, o);
  std::mt19937_64 rng(seed);
  for (auto& n : t.normals)
    if (rng() & 1) n = -n;
  return t;
}

// Fraction of the points whose normal agrees in sign with the truth, among those whose
// estimated normal line is within acos(min_abs_cos) of it (others have no right sign).
double consistent(const std::vector<cc::Vec3>& normals, const std::vector<cc::Vec3>& truth,
                  double min_abs_cos = 0.0) {
  std::size_t ok = 0, counted = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (std::abs(normals[i].dot(truth[i])) < min_abs_cos) continue;
    ++counted;
    ok += normals[i].dot(truth[i]) > 0;
  }
  return static_cast<double>(ok) / static_cast<double>(counted);
}

// Viewpoints outside the shape: each point is given one that sees it (true normal facing
// it), chosen at random among those that do.
std::vector<cc::Vec3> assign_viewpoints(const Shape& s, const std::vector<cc::Vec3>& sensors,
                                        std::uint64_t seed, double min_cos = 0.05) {
  std::mt19937_64 rng(seed);
  std::vector<cc::Vec3> v(s.points.size(), cc::Vec3::Constant(NAN));
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    std::vector<std::size_t> seeing;
    for (std::size_t j = 0; j < sensors.size(); ++j)
      if (s.truth[i].dot((sensors[j] - s.points[i]).normalized()) > min_cos) seeing.push_back(j);
    if (!seeing.empty()) v[i] = sensors[seeing[rng() % seeing.size()]];
  }
  return v;
}

std::vector<cc::Vec3> six_sensors(double d) {
  return {cc::Vec3(d, 0.3, 0.2),  cc::Vec3(-d, -0.2, 0.4), cc::Vec3(0.1, d, -0.3),
          cc::Vec3(0.2, -d, 0.1), cc::Vec3(0.3, -0.1, d),  cc::Vec3(-0.2, 0.2, -d)};
}

// Brute-force minimum spanning forest cost: Kruskal with std::sort on doubles.
double kruskal_cost(std::size_t nodes,
                    std::vector<std::tuple<double, std::uint32_t, std::uint32_t>> e,
                    std::size_t* trees) {
  std::sort(e.begin(), e.end());
  std::vector<std::uint32_t> parent(nodes);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x];
    return x;
  };
  double total = 0;
  std::size_t merged = 0;
  for (const auto& [c, a, b] : e) {
    const auto ra = find(a), rb = find(b);
    if (ra == rb) continue;
    parent[ra] = rb;
    total += c;
    ++merged;
  }
  *trees = nodes - merged;
  return total;
}

}  // namespace

TEST(OrientOptions, ValidateAndSizes) {
  cc::OrientOptions o;
  EXPECT_EQ(o.validate(), "");
  o.k = 0;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.viewpoint_weight = -1;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.cross_edge_weight = NAN;
  EXPECT_NE(o.validate(), "");
  std::vector<cc::Vec3> c(5, cc::Vec3::Zero()), n(4, cc::Vec3::UnitZ());
  EXPECT_THROW(cc::orient_normals(c, &n, {}, cc::OrientOptions{}), std::invalid_argument);
  n.resize(5, cc::Vec3::UnitZ());
  std::vector<cc::Vec3> two_views(2, cc::Vec3::Zero());
  EXPECT_THROW(cc::orient_normals(c, &n, two_views, cc::OrientOptions{}), std::invalid_argument);
  o.mode = cc::OrientMode::kViewpoint;
  EXPECT_THROW(cc::orient_normals(c, &n, {}, o), std::invalid_argument);
  // kMstViewpoints without viewpoints falls back to kMst and says so.
  const auto s = sphere(1, 200, 0);
  auto t = scrambled_planes(s, 2);
  const auto sum = cc::orient_normals(t.centres, &t.normals, {}, cc::OrientOptions{});
  EXPECT_NE(sum.message, "");
  EXPECT_EQ(sum.seeded_arbitrarily, 1u);
  std::vector<cc::Vec3> none;
  EXPECT_EQ(cc::orient_normals(none, &none, {}, cc::OrientOptions{}).flipped, 0u);
}

TEST(OrientNormals, ViewpointFlipsTowardsTheSensor) {
  const auto s = sphere(3, 2000, 0.0);
  auto t = scrambled_planes(s, 4);
  const std::vector<cc::Vec3> views(1, cc::Vec3(0, 0, 0));  // inside: normals point inward
  cc::OrientOptions o;
  o.mode = cc::OrientMode::kViewpoint;
  const auto before = t.normals;
  const auto sum = cc::orient_normals(t.centres, &t.normals, views, o);
  EXPECT_EQ(consistent(t.normals, s.truth), 0.0);
  std::size_t changed = 0;
  for (std::size_t i = 0; i < before.size(); ++i) changed += before[i] != t.normals[i];
  EXPECT_EQ(sum.flipped, changed);
  EXPECT_EQ(sum.seeded_by_viewpoint, s.points.size());
  o.mode = cc::OrientMode::kNone;
  const auto kept = t.normals;
  EXPECT_EQ(cc::orient_normals(t.centres, &t.normals, views, o).flipped, 0u);
  EXPECT_EQ(kept, t.normals);
}

TEST(OrientNormals, MstOnNoisySphereAndTorusWithHoppeSeed) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    for (int shape = 0; shape < 2; ++shape) {
      const Shape s =
          shape == 0 ? sphere(seed, 20000, 0.003) : torus(seed, 30000, 1.0, 0.35, 0.003);
      auto t = scrambled_planes(s, seed + 100);
      cc::OrientOptions o;
      o.mode = cc::OrientMode::kMst;
      const auto sum = cc::orient_normals(t.centres, &t.normals, {}, o);
      const double c = consistent(t.normals, s.truth);
      std::printf("[ mst ] %s seed %d: consistent %.5f, components %zu, tree cost %.2f\n",
                  shape == 0 ? "sphere" : "torus", static_cast<int>(seed), c, sum.components,
                  sum.tree_cost);
      // The +z seed rule gives the outward sign on a closed surface: no global flip allowed.
      EXPECT_GE(c, 0.99) << (shape == 0 ? "sphere" : "torus") << " seed " << seed;
      EXPECT_EQ(sum.seeded_arbitrarily, sum.components);
      EXPECT_EQ(sum.seeded_by_viewpoint, 0u);
    }
  }
}

TEST(OrientNormals, MstViewpointsOnSphereAndTorusIsExact) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    for (int shape = 0; shape < 2; ++shape) {
      const Shape s =
          shape == 0 ? sphere(seed, 20000, 0.003) : torus(seed, 30000, 1.0, 0.35, 0.003);
      auto t = scrambled_planes(s, seed + 200);
      const auto views = assign_viewpoints(s, six_sensors(4.0), seed);
      const auto sum = cc::orient_normals(t.centres, &t.normals, views, cc::OrientOptions{});
      const double c = consistent(t.normals, s.truth);
      std::printf("[ mst+views ] %s seed %d: consistent %.5f, via viewpoint %zu, Hoppe seeds %zu\n",
                  shape == 0 ? "sphere" : "torus", static_cast<int>(seed), c,
                  sum.seeded_by_viewpoint, sum.seeded_arbitrarily);
      EXPECT_EQ(c, 1.0) << (shape == 0 ? "sphere" : "torus") << " seed " << seed;
      EXPECT_GT(sum.seeded_by_viewpoint, 0u);
    }
  }
}

TEST(OrientNormals, ViewpointAloneFailsNearCubeEdgesWhereMstViewpointsDoesNot) {
  // Fig. 2.4: near the edges the plane fit mixes two faces; a face seen obliquely from
  // the far side then has its sensor behind the estimated plane, and eq. (2.2) flips it.
  std::size_t wrong_view = 0, wrong_mstv = 0, total = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Shape s = box(seed, 30000, cc::Vec3(2, 2, 2), 0.002);
    const std::vector<cc::Vec3> sensors = {cc::Vec3(3, 3, 4),  cc::Vec3(-3, 3, 4),
                                           cc::Vec3(3, -3, 4), cc::Vec3(-3, -3, 4),
                                           cc::Vec3(3, 3, -4), cc::Vec3(-3, -3, -4)};
    const auto views = assign_viewpoints(s, sensors, seed, 0.05);
    auto t = scrambled_planes(s, seed + 300, 30);
    auto v = t;
    cc::OrientOptions o;
    o.mode = cc::OrientMode::kViewpoint;
    cc::orient_normals(v.centres, &v.normals, views, o);
    o.mode = cc::OrientMode::kMstViewpoints;
    cc::orient_normals(t.centres, &t.normals, views, o);
    const std::size_t n = s.points.size();
    const auto wv = static_cast<std::size_t>(std::lround((1 - consistent(v.normals, s.truth)) * n));
    const auto wm = static_cast<std::size_t>(std::lround((1 - consistent(t.normals, s.truth)) * n));
    std::printf("[ cube ] seed %d: wrong with kViewpoint %zu, with kMstViewpoints %zu of %zu\n",
                static_cast<int>(seed), wv, wm, n);
    wrong_view += wv;
    wrong_mstv += wm;
    total += n;
  }
  EXPECT_GT(wrong_view, 0u);
  EXPECT_LT(wrong_mstv * 10, wrong_view);
  EXPECT_LE(wrong_mstv, total / 1000);
}

TEST(OrientNormals, ThinPlatesSeenFromBothSides) {
  // Two parallel square plates 0.04 apart (a thin box without its rim), the top seen from
  // above and the bottom from below, with plane-fit neighbourhoods (k = 60) wider than the
  // gap: both sides get the same tangent plane. Hoppe's cost is zero between the sides, so
  // plain MST propagates straight through and one plate ends up reversed.
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.002);
  Shape s;
  for (int i = 0; i < 16000; ++i) {
    const bool top = i % 2 == 0;
    s.points.emplace_back(u(rng), u(rng), (top ? 0.02 : -0.02) + g(rng));
    s.truth.emplace_back(0, 0, top ? 1 : -1);
  }
  std::vector<cc::Vec3> views;
  for (const auto& n : s.truth) views.emplace_back(0.3, -0.2, 3 * n.z());
  const auto planes = scrambled_planes(s, 32, 60);

  auto run = [&](cc::OrientMode mode, double weight) {
    auto t = planes;
    cc::OrientOptions o;
    o.mode = mode;
    o.cross_edge_weight = weight;
    o.conflict_weight = weight;
    cc::orient_normals(t.centres, &t.normals,
                       mode == cc::OrientMode::kMst ? std::vector<cc::Vec3>{} : views, o);
    return consistent(t.normals, s.truth);
  };
  const double mst = run(cc::OrientMode::kMst, 0.0);
  const double thesis = run(cc::OrientMode::kMstViewpoints, 0.0);
  const double improved = run(cc::OrientMode::kMstViewpoints, 1.0);
  std::printf(
      "[ thin plates ] consistent: kMst %.4f, pseudo-nodes (Hoppe cost) %.4f, "
      "pseudo-nodes + improved cost %.4f\n",
      mst, thesis, improved);
  EXPECT_LT(mst, 0.75);
  EXPECT_GT(thesis, mst);
  EXPECT_EQ(improved, 1.0);
  EXPECT_GE(improved, thesis);
}

TEST(OrientNormals, ThinClosedBoxWithoutViewpointsGoesRoundTheRim) {
  // The cross-edge cost alone (no viewpoints): a closed thin box (3 point spacings thick)
  // is oriented by going round its rim instead of straight through; with Hoppe's cost it
  // is not. Counted where the normal is within 25 deg of the face's (not on the rim).
  const Shape s = box(41, 40000, cc::Vec3(2, 2, 0.03), 0.001);
  const auto planes = scrambled_planes(s, 42, 12);
  double c[2];
  for (int cross = 0; cross < 2; ++cross) {
    auto t = planes;
    cc::OrientOptions o;
    o.mode = cc::OrientMode::kMst;
    o.cross_edge_weight = cross;
    cc::orient_normals(t.centres, &t.normals, {}, o);
    c[cross] = consistent(t.normals, s.truth, 0.9);
  }
  std::printf("[ thin box ] kMst consistent: Hoppe cost %.4f, with cross-edge cost %.4f\n", c[0],
              c[1]);
  EXPECT_GE(c[1], 0.99);
  EXPECT_GT(c[1], c[0]);
}

TEST(OrientNormals, SpanningForestHasMinimumCost) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<double> g(0, 1);
    // Several separate clusters with random normals: several components.
    std::vector<cc::Vec3> c, n, views;
    const int clusters = 1 + static_cast<int>(seed % 4);
    for (int i = 0; i < 60 + static_cast<int>(seed) * 7; ++i) {
      const double off = 10.0 * (i % clusters);
      c.emplace_back(off + u(rng), u(rng), u(rng));
      n.push_back(cc::Vec3(g(rng), g(rng), g(rng)).normalized());
      views.emplace_back(u(rng) * 5, u(rng) * 5, 6);
    }
    if (seed % 5 == 0) views[3] = cc::Vec3::Constant(NAN);  // one point without viewpoint
    for (int with_views = 0; with_views < 2; ++with_views) {
      cc::OrientOptions o;
      o.mode = with_views ? cc::OrientMode::kMstViewpoints : cc::OrientMode::kMst;
      o.k = 1 + seed % 8;
      o.cross_edge_weight = (seed % 3) * 0.5;
      o.conflict_weight = ((seed / 3) % 3) * 0.5;
      o.viewpoint_weight = 0.5 + (seed % 2);
      const cc::KdTree tree(c);
      const auto graph = tree.knn_graph(o.k);
      std::vector<std::tuple<double, std::uint32_t, std::uint32_t>> edges;
      for (std::uint32_t i = 0; i < c.size(); ++i) {
        for (std::uint32_t m = 0; m < graph.count[i]; ++m) {
          const auto j = graph.neighbours(i)[m];
          edges.emplace_back(
              with_views ? cc::riemannian_edge_cost(c[i], n[i], c[j], n[j], o, &views[i], &views[j])
                         : cc::riemannian_edge_cost(c[i], n[i], c[j], n[j], o),
              std::min(i, j), std::max(i, j));
        }
        if (with_views) {
          const double vc = cc::viewpoint_edge_cost(c[i], n[i], views[i], o.viewpoint_weight);
          if (vc >= 0) edges.emplace_back(vc, i, static_cast<std::uint32_t>(c.size()));
        }
      }
      std::size_t trees = 0;
      const double want = kruskal_cost(c.size() + 1, edges, &trees);
      auto nn = n;
      const auto sum =
          cc::orient_normals(c, &nn, with_views ? views : std::vector<cc::Vec3>{}, o, &graph);
      ASSERT_NEAR(sum.tree_cost, want, 1e-6 * (1 + want))
          << "seed " << seed << " views " << with_views;
      // The Kruskal forest counts the root as a tree of its own when it has no edges.
      ASSERT_EQ(sum.components, trees - (with_views ? 0 : 1)) << "seed " << seed;
      // Every normal keeps its line; only signs change.
      for (std::size_t i = 0; i < n.size(); ++i) ASSERT_NEAR(std::abs(nn[i].dot(n[i])), 1.0, 1e-15);
      // The result does not depend on the thread count.
      auto n1 = n;
      o.threads = 1;
      cc::orient_normals(c, &n1, with_views ? views : std::vector<cc::Vec3>{}, o, &graph);
      ASSERT_EQ(n1, nn) << "seed " << seed;
    }
  }
}

TEST(OrientNormals, RepeatedOrientationIsStable) {
  // Orienting an already oriented cloud flips nothing.
  const auto s = torus(5, 10000, 1.0, 0.35, 0.002);
  auto t = scrambled_planes(s, 6);
  const auto views = assign_viewpoints(s, six_sensors(4.0), 7);
  cc::orient_normals(t.centres, &t.normals, views, cc::OrientOptions{});
  const auto again = cc::orient_normals(t.centres, &t.normals, views, cc::OrientOptions{});
  EXPECT_EQ(again.flipped, 0u);
}

TEST(OrientModeNames, RoundTripAndRejectUnknown) {
  using chronoscan::cloud::OrientMode;
  for (auto m :
       {OrientMode::kNone, OrientMode::kViewpoint, OrientMode::kMst, OrientMode::kMstViewpoints}) {
    const auto back = chronoscan::cloud::parse_orient_mode(chronoscan::cloud::orient_mode_name(m));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, m);
  }
  EXPECT_FALSE(chronoscan::cloud::parse_orient_mode("auto").has_value());  // the CLI's choice
  EXPECT_FALSE(chronoscan::cloud::parse_orient_mode("MST").has_value());
  EXPECT_FALSE(chronoscan::cloud::parse_orient_mode("").has_value());
}
