// Nelder-Mead: Rosenbrock, seeded random positive-definite quadratics in 1-5 dimensions
// with known minima, non-finite values, the convergence flags and validate().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/common/nelder_mead.hpp"

namespace cc = chronoscan::common;

namespace {

using Vec = std::vector<double>;

double rosenbrock(const Vec& x) {
  return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2);
}

// f(x) = (x - m)^T A (x - m) + c with A = Q^T Q + 0.1 I (positive definite).
struct Quadratic {
  std::vector<Vec> a;
  Vec m;
  double c = 0;
  double operator()(const Vec& x) const {
    double s = c;
    for (std::size_t i = 0; i < m.size(); ++i) {
      for (std::size_t j = 0; j < m.size(); ++j) s += (x[i] - m[i]) * a[i][j] * (x[j] - m[j]);
    }
    return s;
  }
};

Quadratic random_quadratic(std::size_t n, std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  std::vector<Vec> q(n, Vec(n));
  for (auto& row : q) {
    for (double& v : row) v = g(rng);
  }
  Quadratic f;
  f.a.assign(n, Vec(n, 0));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      for (std::size_t k = 0; k < n; ++k) f.a[i][j] += q[k][i] * q[k][j];
    }
    f.a[i][i] += 0.1;
  }
  for (std::size_t i = 0; i < n; ++i) f.m.push_back(2 * g(rng));
  f.c = g(rng);
  return f;
}

}  // namespace

TEST(NelderMead, FindsRosenbrockMinimum) {
  cc::NelderMeadOptions options;
  options.max_iterations = 2000;
  options.initial_step = 0.1;
  const auto r = cc::nelder_mead(rosenbrock, {-1.2, 1.0}, options);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.x[0], 1.0, 1e-6);
  EXPECT_NEAR(r.x[1], 1.0, 1e-6);
  EXPECT_LT(r.value, 1e-12);
  EXPECT_LT(r.iterations, options.max_iterations);
  EXPECT_GE(r.evaluations, r.iterations + 3);
}

TEST(NelderMead, FindsMinimaOfRandomQuadratics) {
  for (std::size_t n = 1; n <= 5; ++n) {
    for (unsigned seed = 1; seed <= 10; ++seed) {
      SCOPED_TRACE("n " + std::to_string(n) + " seed " + std::to_string(seed));
      std::mt19937 rng(seed * 100 + static_cast<unsigned>(n));
      const Quadratic f = random_quadratic(n, rng);
      cc::NelderMeadOptions options;
      options.max_iterations = 5000;
      options.initial_step = 0.5;
      const auto r = cc::nelder_mead(f, Vec(n, 0.0), options);
      ASSERT_TRUE(r.converged);
      ASSERT_EQ(r.x.size(), n);
      for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(r.x[i], f.m[i], 1e-4);
      EXPECT_NEAR(r.value, f.c, 1e-9);
    }
  }
}

TEST(NelderMead, IsDeterministic) {
  std::mt19937 rng(7);
  const Quadratic f = random_quadratic(3, rng);
  const auto a = cc::nelder_mead(f, {0.3, -0.2, 0.1});
  const auto b = cc::nelder_mead(f, {0.3, -0.2, 0.1});
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

TEST(NelderMead, TreatsNonFiniteValuesAsInfinity) {
  // NaN left of 0.5 and +inf right of 3; the minimum (x = 1) lies between.
  const auto f = [](const Vec& x) {
    if (x[0] < 0.5) return std::numeric_limits<double>::quiet_NaN();
    if (x[0] > 3) return std::numeric_limits<double>::infinity();
    return (x[0] - 1) * (x[0] - 1);
  };
  cc::NelderMeadOptions options;
  options.initial_step = 2;  // the second vertex (x = 4) starts at +inf
  const auto r = cc::nelder_mead(f, {2.0}, options);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.x[0], 1.0, 1e-6);
  EXPECT_TRUE(std::isfinite(r.value));
}

TEST(NelderMead, AllNonFiniteIsNotConverged) {
  const auto f = [](const Vec&) { return std::numeric_limits<double>::quiet_NaN(); };
  const auto r = cc::nelder_mead(f, {0.0, 0.0});
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(std::isinf(r.value));
  EXPECT_EQ(r.x.size(), 2u);
}

TEST(NelderMead, StopsAtMaxIterationsUnconverged) {
  cc::NelderMeadOptions options;
  options.max_iterations = 3;
  const auto r = cc::nelder_mead(rosenbrock, {-1.2, 1.0}, options);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 3u);
  EXPECT_LT(r.value, rosenbrock({-1.2, 1.0}));  // still never worse than the start
}

TEST(NelderMead, ConvergedAtOnceWithLooseTolerances) {
  cc::NelderMeadOptions options;
  options.x_tolerance = 1;
  options.f_tolerance = 1e9;
  const auto r = cc::nelder_mead(rosenbrock, {0.0, 0.0}, options);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0u);
  EXPECT_EQ(r.evaluations, 3u);
}

TEST(NelderMead, RejectsBadOptionsAndStart) {
  const auto message = [](const cc::NelderMeadOptions& o) { return o.validate(); };
  EXPECT_EQ(message({}), "");
  cc::NelderMeadOptions o;
  o.max_iterations = 0;
  EXPECT_NE(message(o).find("max_iterations"), std::string::npos);
  o = {};
  o.initial_step = 0;
  EXPECT_NE(message(o).find("initial_step"), std::string::npos);
  o.initial_step = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(o).find("initial_step"), std::string::npos);
  o = {};
  o.x_tolerance = -1;
  EXPECT_NE(message(o).find("x_tolerance"), std::string::npos);
  o = {};
  o.f_tolerance = std::numeric_limits<double>::infinity();
  EXPECT_NE(message(o).find("f_tolerance"), std::string::npos);
  EXPECT_THROW(cc::nelder_mead(rosenbrock, {0.0, 0.0}, o), std::invalid_argument);
  EXPECT_THROW(cc::nelder_mead(rosenbrock, {}), std::invalid_argument);
  EXPECT_THROW(cc::nelder_mead(rosenbrock, {0.0, std::nan("")}), std::invalid_argument);
}
