// Tangent-plane estimation (thesis sec. 2.3.1-2.3.2, 2.5.1, app. A) against exact answers:
// noiseless planes at random orientations, spheres, noise levels, adaptive growth, outliers,
// tiny and degenerate clouds, and the iterative eigen solver on ill-conditioned fits.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "chronoscan/cloud/normals.hpp"

namespace cc = chronoscan::cloud;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A random orthonormal frame (t1, t2, n).
void random_frame(std::mt19937_64& rng, cc::Vec3* t1, cc::Vec3* t2, cc::Vec3* n) {
  std::normal_distribution<double> g(0, 1);
  *n = cc::Vec3(g(rng), g(rng), g(rng)).normalized();
  *t1 = n->unitOrthogonal();
  *t2 = n->cross(*t1);
}

// Points on the plane through c spanned by t1, t2: uniform in [-1,1]^2, noise along n.
std::vector<cc::Vec3> plane(std::mt19937_64& rng, std::size_t count, const cc::Vec3& c,
                            const cc::Vec3& t1, const cc::Vec3& t2, const cc::Vec3& n,
                            double noise) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, noise > 0 ? noise : 1);
  std::vector<cc::Vec3> p;
  for (std::size_t i = 0; i < count; ++i)
    p.push_back(c + u(rng) * t1 + u(rng) * t2 + (noise > 0 ? g(rng) : 0.0) * n);
  return p;
}

std::vector<cc::Vec3> sphere(std::mt19937_64& rng, std::size_t count, double radius, double noise) {
  std::normal_distribution<double> g(0, 1);
  std::vector<cc::Vec3> p;
  for (std::size_t i = 0; i < count; ++i) {
    const cc::Vec3 d = cc::Vec3(g(rng), g(rng), g(rng)).normalized();
    p.push_back(d * (radius + noise * g(rng)));
  }
  return p;
}

cc::TangentPlanes fit(const std::vector<cc::Vec3>& p, const cc::NormalOptions& o) {
  const cc::KdTree tree(p);
  return cc::estimate_tangent_planes(p, tree, o);
}

void expect_sane(const cc::TangentPlanes& t, const char* what) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    ASSERT_TRUE(t.normals[i].allFinite()) << what << " point " << i;
    ASSERT_NEAR(t.normals[i].norm(), 1.0, 1e-12) << what << " point " << i;
    ASSERT_TRUE(t.centres[i].allFinite()) << what << " point " << i;
    ASSERT_TRUE(std::isfinite(t.variation[i])) << what << " point " << i;
  }
}

}  // namespace

TEST(NormalOptions, Validate) {
  cc::NormalOptions o;
  EXPECT_EQ(o.validate(), "");
  o.k = 2;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.adaptive = true;
  o.k_max = 10;
  EXPECT_NE(o.validate(), "");
  o.k_max = 60;
  o.k_step = 0;
  EXPECT_NE(o.validate(), "");
  o.k_step = 8;
  o.max_variation = 0.5;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.max_centroid_offset = 0;
  EXPECT_NE(o.validate(), "");
  std::vector<cc::Vec3> p(10, cc::Vec3::Zero());
  const cc::KdTree tree(p);
  EXPECT_THROW(cc::estimate_tangent_planes(p, tree, o), std::invalid_argument);
  std::vector<cc::Vec3> other(5, cc::Vec3::Zero());
  EXPECT_THROW(cc::estimate_tangent_planes(other, tree, cc::NormalOptions{}),
               std::invalid_argument);
}

TEST(NormalEstimation, NoiselessPlanesAtRandomOrientationsAreExact) {
  double worst = 0, worst_var = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    std::mt19937_64 rng(seed);
    cc::Vec3 t1, t2, n;
    random_frame(rng, &t1, &t2, &n);
    std::uniform_real_distribution<double> u(-50, 50);
    const cc::Vec3 c(u(rng), u(rng), u(rng));
    const double scale = std::pow(10.0, static_cast<double>(seed % 5) - 2);  // 0.01 .. 100
    const auto p = plane(rng, 500, c, scale * t1, scale * t2, n, 0);
    cc::NormalOptions o;
    o.adaptive = seed % 2 == 0;
    const auto t = fit(p, o);
    expect_sane(t, "plane");
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double err = (t.normals[i] - (t.normals[i].dot(n) > 0 ? n : cc::Vec3(-n))).norm();
      worst = std::max(worst, err);
      worst_var = std::max(worst_var, static_cast<double>(t.variation[i]));
      ASSERT_LE(err, 1e-9) << "seed " << seed << " point " << i;
      ASSERT_EQ(t.status[i], cc::kPlaneOk) << "seed " << seed << " point " << i;
      ASSERT_EQ(t.k_used[i], 30) << "seed " << seed << " point " << i;
      // The centre lies on the plane.
      ASSERT_NEAR((t.centres[i] - c).dot(n), 0.0, 1e-9 * (1 + c.norm())) << "seed " << seed;
    }
  }
  EXPECT_LE(worst_var, 1e-12);
  std::printf("[ plane ] worst normal error %.3g, worst variation %.3g\n", worst, worst_var);
}

TEST(NormalEstimation, SphereNormalsAreRadial) {
  std::mt19937_64 rng(7);
  const auto p = sphere(rng, 20000, 2.0, 0.0);
  const auto t = fit(p, cc::NormalOptions{});
  expect_sane(t, "sphere");
  double worst = 0, mean = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    // The plane passes through the centroid o_i: its normal is radial there.
    const double c = std::abs(t.normals[i].dot(t.centres[i].normalized()));
    const double a = std::acos(std::min(1.0, c)) * 180 / kPi;
    worst = std::max(worst, a);
    mean += a / static_cast<double>(p.size());
    ASSERT_EQ(t.status[i], cc::kPlaneOk) << "point " << i;
  }
  std::printf("[ sphere ] angle to radial: mean %.4f deg, worst %.4f deg\n", mean, worst);
  EXPECT_LT(worst, 3.0);
  EXPECT_LT(mean, 0.6);
}

TEST(NormalEstimation, VariationIsZeroOnAPlaneAndGrowsWithNoise) {
  double prev = -1;
  for (double noise : {0.0, 0.005, 0.01, 0.02, 0.04}) {
    std::mt19937_64 rng(11);
    cc::Vec3 t1, t2, n;
    random_frame(rng, &t1, &t2, &n);
    const auto p = plane(rng, 2000, cc::Vec3(1, 2, 3), t1, t2, n, noise);
    const auto t = fit(p, cc::NormalOptions{});
    double mean = 0;
    for (float v : t.variation) mean += v / static_cast<double>(p.size());
    std::printf("[ variation ] noise %.3f: mean sigma_k %.5f\n", noise, mean);
    if (noise == 0) {
      EXPECT_LE(mean, 1e-14);
    }
    EXPECT_GT(mean, prev) << "noise " << noise;
    prev = mean;
  }
}

TEST(NormalEstimation, AdaptiveGrowsOnNoiseAndStopsOnCurvature) {
  // A plane whose x > 0 half is noisy (noise ~ 0.6 of the point spacing of 0.02).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 0.012);
  std::vector<cc::Vec3> p;
  for (int i = 0; i < 10000; ++i) {
    const double x = u(rng), y = u(rng);
    p.emplace_back(x, y, x > 0 ? g(rng) : 0.0);
  }
  cc::NormalOptions o;
  o.adaptive = true;
  o.k = 20;
  o.k_max = 80;
  o.k_step = 10;
  o.max_variation = 0.02;
  const auto t = fit(p, o);
  expect_sane(t, "adaptive plane");
  double k_clean = 0, k_noisy = 0, n_clean = 0, n_noisy = 0, e_fixed = 0, e_adapt = 0;
  cc::NormalOptions fixed = o;
  fixed.adaptive = false;
  const auto tf = fit(p, fixed);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (std::abs(p[i].x()) < 0.15) continue;  // stay clear of the seam
    if (p[i].x() < 0) {
      k_clean += t.k_used[i];
      ++n_clean;
    } else {
      k_noisy += t.k_used[i];
      ++n_noisy;
      e_fixed += std::acos(std::min(1.0, std::abs(tf.normals[i].z())));
      e_adapt += std::acos(std::min(1.0, std::abs(t.normals[i].z())));
    }
  }
  k_clean /= n_clean;
  k_noisy /= n_noisy;
  e_fixed *= 180 / kPi / n_noisy;
  e_adapt *= 180 / kPi / n_noisy;
  std::printf(
      "[ adaptive ] mean k clean %.1f, noisy %.1f; noisy normal error fixed k %.2f deg, "
      "adaptive %.2f deg\n",
      k_clean, k_noisy, e_fixed, e_adapt);
  EXPECT_EQ(k_clean, 20.0);
  EXPECT_GT(k_noisy, 35.0);
  EXPECT_LT(e_adapt, e_fixed);

  // A noiseless, evenly sampled (Fibonacci) small sphere: sigma_k grows with k
  // (curvature), so growth stops at once and the first fit is kept, status ok.
  std::vector<cc::Vec3> s;
  for (int i = 0; i < 600; ++i) {
    const double z = 1 - (2 * i + 1) / 600.0, r = std::sqrt(1 - z * z);
    const double a = i * kPi * (3 - std::sqrt(5.0));
    s.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  o.max_variation = 1e-6;
  const auto ts = fit(s, o);
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_EQ(ts.k_used[i], 20) << "point " << i << " variation " << ts.variation[i];
    ASSERT_EQ(ts.status[i], cc::kPlaneOk) << "point " << i;
  }

  // Noise far above the target: sigma_k falls with k but stays above max_variation at
  // k_max: status 1, dropped only with drop_outliers.
  std::mt19937_64 rng3(9);
  std::normal_distribution<double> big(0, 0.05);
  std::vector<cc::Vec3> blob;
  for (int i = 0; i < 5000; ++i) blob.emplace_back(u(rng3), u(rng3), big(rng3));
  o.max_variation = 0.01;
  const auto tb = fit(blob, o);
  std::size_t needs = 0;
  for (std::size_t i = 0; i < blob.size(); ++i) {
    if (tb.status[i] != cc::kPlaneNeedsMoreK) continue;
    ++needs;
    ASSERT_LE(tb.k_used[i], o.k_max) << i;  // the k with the smallest sigma_k on the way
    ASSERT_GT(tb.variation[i], o.max_variation) << i;
  }
  // (The others stopped where sigma_k rose `patience` steps running by chance, which the
  // rule reads as curvature.)
  EXPECT_GT(needs, 100u);
  // The thesis' rule (patience 1) stops at the first chance rise: smaller neighbourhoods
  // and worse normals on the same noise than the default.
  {
    cc::NormalOptions thesis = o;
    thesis.patience = 1;
    const auto t1 = fit(blob, thesis);
    double k1 = 0, k4 = 0, e1 = 0, e4 = 0;
    for (std::size_t i = 0; i < blob.size(); ++i) {
      k1 += t1.k_used[i];
      k4 += tb.k_used[i];
      e1 += std::acos(std::min(1.0, std::abs(t1.normals[i].z())));
      e4 += std::acos(std::min(1.0, std::abs(tb.normals[i].z())));
    }
    std::printf(
        "[ adaptive ] blob: mean k patience 1 %.1f, patience %zu %.1f; mean error %.2f "
        "vs %.2f deg\n",
        k1 / blob.size(), o.patience, k4 / blob.size(), e1 * 180 / kPi / blob.size(),
        e4 * 180 / kPi / blob.size());
    EXPECT_GT(k4, k1);
    EXPECT_LT(e4, e1);
  }
  EXPECT_EQ(tb.dropped, 0u);
  o.drop_outliers = true;
  const auto tb2 = fit(blob, o);
  const auto keep = cc::keep_mask(tb2);
  EXPECT_EQ(static_cast<std::size_t>(std::count(keep.begin(), keep.end(), false)), tb2.dropped);
  EXPECT_GE(tb2.dropped, needs);
}

TEST(NormalEstimation, AdaptivePrefixFitEqualsFixedFitAtTheSameK) {
  // Adaptive mode reuses prefixes of one k_max query: its fit at k_used must equal a plain
  // fit with k = k_used.
  std::mt19937_64 rng(21);
  auto p = sphere(rng, 3000, 1.0, 0.01);
  cc::NormalOptions o;
  o.adaptive = true;
  o.k = 10;
  o.k_max = 50;
  o.k_step = 8;
  o.max_variation = 0.01;
  const auto t = fit(p, o);
  for (std::size_t k = 10; k <= 50; k += 8) {
    cc::NormalOptions f;
    f.k = k;
    const auto tf = fit(p, f);
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (t.k_used[i] != k) continue;
      ASSERT_LE((t.centres[i] - tf.centres[i]).norm(), 1e-12) << "k " << k << " point " << i;
      ASSERT_GE(std::abs(t.normals[i].dot(tf.normals[i])), 1 - 1e-12) << "k " << k;
    }
  }
}

TEST(NormalEstimation, IsolatedPointsOffAPlaneAreFlaggedAsOutliers) {
  std::mt19937_64 rng(13);
  cc::Vec3 t1, t2, n;
  random_frame(rng, &t1, &t2, &n);
  auto p = plane(rng, 3000, cc::Vec3::Zero(), t1, t2, n, 0.002);
  const std::size_t first = p.size();
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 8; ++i) p.push_back(u(rng) * t1 + u(rng) * t2 + (i % 2 ? 0.5 : -0.4) * n);
  cc::NormalOptions o;
  o.drop_outliers = true;
  const auto t = fit(p, o);
  expect_sane(t, "outliers");
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i >= first) {
      EXPECT_EQ(t.status[i], cc::kPlaneOutlier) << "outlier " << i;
    } else {
      ASSERT_EQ(t.status[i], cc::kPlaneOk) << "plane point " << i;
    }
  }
  EXPECT_EQ(t.dropped, 8u);
  const auto keep = cc::keep_mask(t);
  for (std::size_t i = 0; i < p.size(); ++i) ASSERT_EQ(keep[i], i < first) << i;
  // Without drop_outliers they stay flagged but are kept.
  o.drop_outliers = false;
  const auto t2b = fit(p, o);
  EXPECT_EQ(t2b.dropped, 0u);
  EXPECT_EQ(t2b.status[first], cc::kPlaneOutlier);
  const auto keep2 = cc::keep_mask(t2b);
  EXPECT_EQ(std::count(keep2.begin(), keep2.end(), false), 0);
}

TEST(NormalEstimation, MoreNeighboursThanPointsAndTinyClouds) {
  std::mt19937_64 rng(17);
  cc::Vec3 t1, t2, n;
  random_frame(rng, &t1, &t2, &n);
  const auto p = plane(rng, 10, cc::Vec3(1, 1, 1), t1, t2, n, 0);
  for (bool adaptive : {false, true}) {
    cc::NormalOptions o;
    o.adaptive = adaptive;
    const auto t = fit(p, o);
    expect_sane(t, "k > n");
    for (std::size_t i = 0; i < p.size(); ++i) {
      EXPECT_EQ(t.k_used[i], 10);
      EXPECT_EQ(t.status[i], cc::kPlaneOk);
      EXPECT_GE(std::abs(t.normals[i].dot(n)), 1 - 1e-12);
    }
  }
  const std::vector<cc::Vec3> two = {cc::Vec3(0, 0, 0), cc::Vec3(1, 0, 0)};
  const auto tt = fit(two, cc::NormalOptions{});
  expect_sane(tt, "two points");
  EXPECT_EQ(tt.status[0], cc::kPlaneDegenerate);
  EXPECT_EQ(tt.status[1], cc::kPlaneDegenerate);
  EXPECT_EQ(tt.dropped, 2u);
  const auto t0 = fit({}, cc::NormalOptions{});
  EXPECT_EQ(t0.size(), 0u);
}

TEST(NormalEstimation, DegenerateNeighbourhoodsAreFlaggedNeverNaN) {
  // Collinear points.
  std::vector<cc::Vec3> line;
  const cc::Vec3 dir = cc::Vec3(1, 2, -0.5).normalized();
  for (int i = 0; i < 200; ++i) line.push_back(cc::Vec3(3, -1, 2) + 0.01 * i * dir);
  const auto tl = fit(line, cc::NormalOptions{});
  expect_sane(tl, "line");
  for (std::size_t i = 0; i < line.size(); ++i) {
    EXPECT_EQ(tl.status[i], cc::kPlaneDegenerate) << i;
    EXPECT_NEAR(tl.normals[i].dot(dir), 0.0, 1e-9) << i;
  }
  // Coincident points.
  const std::vector<cc::Vec3> same(50, cc::Vec3(0.5, 0.5, 0.5));
  for (bool adaptive : {false, true}) {
    cc::NormalOptions o;
    o.adaptive = adaptive;
    const auto ts = fit(same, o);
    expect_sane(ts, "coincident");
    for (std::size_t i = 0; i < same.size(); ++i) {
      EXPECT_EQ(ts.status[i], cc::kPlaneDegenerate);
      EXPECT_FLOAT_EQ(ts.variation[i], 1.0f / 3.0f);
    }
    EXPECT_EQ(ts.dropped, same.size());
  }
  // Mixture of duplicates, lines and planes: no NaN anywhere.
  std::mt19937_64 rng(19);
  std::uniform_int_distribution<int> d(0, 3);
  std::vector<cc::Vec3> mix;
  for (int i = 0; i < 3000; ++i) mix.emplace_back(d(rng), d(rng) * (i % 3 == 0), 0.0);
  cc::NormalOptions o;
  o.adaptive = true;
  expect_sane(fit(mix, o), "mixture");
}

TEST(NormalEstimation, IllConditionedFitsMatchTheIterativeSolver) {
  // Thin strips (l1 << l2) and nearly isotropic blobs: the closed-form solve must agree
  // with Eigen's iterative one where the normal is well defined.
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    cc::Vec3 t1, t2, n;
    random_frame(rng, &t1, &t2, &n);
    const double width = std::pow(10.0, -1.0 - static_cast<double>(seed % 4));  // 1e-1..1e-4
    const auto p = plane(rng, 300, cc::Vec3(1, -2, 5), t1, width * t2, n, 0);
    const auto t = fit(p, cc::NormalOptions{});
    expect_sane(t, "strip");
    for (std::size_t i = 0; i < p.size(); ++i) {
      ASSERT_GE(std::abs(t.normals[i].dot(n)), 1 - 1e-8) << "seed " << seed << " width " << width;
    }
  }
  // Random covariances with two nearly equal small eigenvalues: the normal is then
  // any unit vector in their plane; check it is an eigenvector to working accuracy.
  std::mt19937_64 rng(77);
  std::normal_distribution<double> g(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    cc::Vec3 t1, t2, n;
    random_frame(rng, &t1, &t2, &n);
    std::vector<cc::Vec3> p;
    const double eps = std::pow(10.0, -3 - trial % 6);
    for (int i = 0; i < 40; ++i)
      p.push_back(g(rng) * t1 + 0.01 * g(rng) * t2 + 0.01 * (1 + eps) * g(rng) * n);
    cc::NormalOptions o;
    o.k = 40;
    const auto t = fit(p, o);
    expect_sane(t, "near-repeated");
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    const cc::Vec3 m = t.centres[0];
    for (const auto& x : p) c += (x - m) * (x - m).transpose() / 40.0;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
    const cc::Vec3 r = c * t.normals[0] - es.eigenvalues()[0] * t.normals[0];
    // Residual within the spread of the two small eigenvalues.
    EXPECT_LE(r.norm(), 1e-9 + 2 * (es.eigenvalues()[1] - es.eigenvalues()[0]))
        << "trial " << trial;
    EXPECT_LE(t.normals[0].dot(es.eigenvectors().col(2)), 1e-6) << "trial " << trial;
  }
}

TEST(NormalEstimation, SameResultOnOneOrTwoThreads) {
  std::mt19937_64 rng(23);
  const auto p = sphere(rng, 5000, 1.0, 0.02);
  cc::NormalOptions o;
  o.adaptive = true;
  o.threads = 1;
  const auto a = fit(p, o);
  o.threads = 2;
  const auto b = fit(p, o);
  for (std::size_t i = 0; i < p.size(); ++i) {
    ASSERT_EQ(a.normals[i], b.normals[i]) << i;
    ASSERT_EQ(a.centres[i], b.centres[i]) << i;
    ASSERT_EQ(a.k_used[i], b.k_used[i]) << i;
  }
}

TEST(NormalEstimation, SightDirectionsKeepTheTwoSidesOfAThinPartApart) {
  // A thin, bent sheet z = 0.3 x^2 of thickness 0.02 (a tenth of the neighbourhood radius)
  // scanned from above (top side) and below (bottom side). On positions alone every
  // neighbourhood holds both sides and its centre lies between them; with the sensor
  // positions each side is fitted alone.
  for (const std::uint64_t seed : {5u, 6u, 7u}) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<cc::Vec3> p, v;
    std::vector<int> side;
    const double t = 0.02;
    for (int i = 0; i < 8000; ++i) {
      const double x = u(rng), y = u(rng);
      const int s = i % 2;
      const cc::Vec3 n = cc::Vec3(-0.6 * x, 0, 1).normalized();
      p.push_back(cc::Vec3(x, y, 0.3 * x * x) + (s ? t / 2 : -t / 2) * n);
      v.emplace_back(x, y, s ? 10.0 : -10.0);
      side.push_back(s);
    }
    const cc::KdTree tree(p);
    cc::NormalOptions o;
    o.k = 30;
    const auto plain = cc::estimate_tangent_planes(p, tree, o);
    const auto seen = cc::estimate_tangent_planes(p, tree, o, v);
    double off_plain = 0, off_seen = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (std::abs(p[i].x()) > 0.8 || std::abs(p[i].y()) > 0.8) continue;
      const cc::Vec3 n = cc::Vec3(-0.6 * p[i].x(), 0, 1).normalized();
      const double mid = (p[i] - cc::Vec3(p[i].x(), p[i].y(), 0.3 * p[i].x() * p[i].x())).dot(n);
      // Signed offset of the fit centre from the mid-surface, towards the point's side.
      const double sign = side[i] ? 1 : -1;
      const cc::Vec3 c0 = plain.centres[i], c1 = seen.centres[i];
      off_plain += sign * (c0 - p[i]).dot(n) + mid * sign;
      off_seen += sign * (c1 - p[i]).dot(n) + mid * sign;
      ++count;
      ASSERT_GT(std::abs(seen.normals[i].dot(n)), 0.95) << "seed " << seed << " point " << i;
    }
    off_plain /= count;
    off_seen /= count;
    std::printf(
        "[ sight ] seed %llu: centre offset towards own side, positions only %.4f, with "
        "sight %.4f (half thickness %.3f)\n",
        static_cast<unsigned long long>(seed), off_plain, off_seen, t / 2);
    // Half the thickness is t/2 = 0.01: the plain centres sit near the middle (~0), the
    // sight-aware ones on their own side (~0.01, less the curvature of the fit).
    EXPECT_LT(off_plain, 0.002) << "seed " << seed;
    EXPECT_GT(off_seen, 0.008) << "seed " << seed;
    // min_sight_cos = -1 turns the test off: exactly the positions-only fit.
    o.min_sight_cos = -1;
    const auto off = cc::estimate_tangent_planes(p, tree, o, v);
    for (std::size_t i = 0; i < p.size(); ++i) ASSERT_EQ(off.centres[i], plain.centres[i]) << i;
  }
  // One viewpoint for all is accepted; any other count is a programming error.
  std::vector<cc::Vec3> p{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const cc::KdTree tree(p);
  cc::NormalOptions o;
  o.k = 4;
  EXPECT_NO_THROW(cc::estimate_tangent_planes(p, tree, o, {cc::Vec3(0, 0, 5)}));
  EXPECT_THROW(cc::estimate_tangent_planes(p, tree, o, {cc::Vec3(0, 0, 5), cc::Vec3(0, 0, 5)}),
               std::invalid_argument);
  o.min_sight_cos = 2;
  EXPECT_THROW(cc::estimate_tangent_planes(p, tree, o, {}), std::invalid_argument);
}
