#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "chronoscan/sync/weibull.hpp"

namespace cs = chronoscan::sync;

namespace {

constexpr double kEulerGamma = 0.57721566490153286061;
constexpr double kPi = 3.14159265358979323846;

}  // namespace

TEST(WeibullParams, Validate) {
  EXPECT_EQ(cs::WeibullParams{}.validate(), "");
  EXPECT_EQ((cs::WeibullParams{0.4, 1.35e-3, 5e-3}.validate()), "");
  EXPECT_NE((cs::WeibullParams{0, 1, 0}.validate()), "");
  EXPECT_NE((cs::WeibullParams{-1, 1, 0}.validate()), "");
  EXPECT_NE((cs::WeibullParams{std::nan(""), 1, 0}.validate()), "");
  EXPECT_NE((cs::WeibullParams{1, 0, 0}.validate()), "");
  EXPECT_NE((cs::WeibullParams{1, std::numeric_limits<double>::infinity(), 0}.validate()), "");
  EXPECT_NE((cs::WeibullParams{1, 1, std::numeric_limits<double>::infinity()}.validate()), "");
}

TEST(Weibull, PreconditionsThrow) {
  const cs::WeibullParams bad{0, 1, 0};
  EXPECT_THROW(cs::weibull_pdf(1, bad), std::invalid_argument);
  EXPECT_THROW(cs::weibull_cdf(1, bad), std::invalid_argument);
  EXPECT_THROW(cs::weibull_quantile(0.5, bad), std::invalid_argument);
  EXPECT_THROW(cs::weibull_mean(bad), std::invalid_argument);
  EXPECT_THROW(cs::weibull_variance(bad), std::invalid_argument);
  const cs::WeibullParams p;
  EXPECT_THROW(cs::weibull_quantile(-0.1, p), std::invalid_argument);
  EXPECT_THROW(cs::weibull_quantile(1.1, p), std::invalid_argument);
  EXPECT_THROW(cs::weibull_quantile(std::nan(""), p), std::invalid_argument);
  EXPECT_THROW(cs::weibull_cdf(std::nan(""), p), std::invalid_argument);
  EXPECT_THROW(cs::weibull_pdf(std::numeric_limits<double>::infinity(), p), std::invalid_argument);
}

TEST(Weibull, CdfQuantileRoundTripAndKnownPoints) {
  for (const double k : {0.4, 1.0, 2.52, 7.0}) {
    const cs::WeibullParams p{k, 350e-6, 1e-3};
    EXPECT_EQ(cs::weibull_cdf(p.location, p), 0.0);
    EXPECT_EQ(cs::weibull_cdf(p.location - 1, p), 0.0);
    EXPECT_EQ(cs::weibull_quantile(0, p), p.location);
    EXPECT_EQ(cs::weibull_quantile(1, p), std::numeric_limits<double>::infinity());
    // Eq. (7.40) at t - rho = lambda: 1 - 1/e for every k.
    EXPECT_NEAR(cs::weibull_cdf(p.location + p.scale, p), 1 - std::exp(-1.0), 1e-15) << "k " << k;
    // With a location, x - rho carries the rounding of x (~1e-19 s here), which limits
    // the round trip in the far lower tail.
    for (double u = 0.001; u < 1; u += 0.0137) {
      EXPECT_NEAR(cs::weibull_cdf(cs::weibull_quantile(u, p), p), u, 1e-6 * u) << "k " << k;
    }
    // Without a location the round trip is accurate to rounding, in the lower tail too
    // (expm1 / log1p).
    const cs::WeibullParams p0{k, 350e-6, 0.0};
    for (double u = 0.001; u < 1; u += 0.0137) {
      const double x = cs::weibull_quantile(u, p0);
      EXPECT_NEAR(cs::weibull_cdf(x, p0), u, 1e-14) << "k " << k << " u " << u;
    }
    for (const double tiny : {1e-12, 1e-100}) {
      EXPECT_NEAR(cs::weibull_cdf(cs::weibull_quantile(tiny, p0), p0) / tiny, 1.0, 1e-12)
          << "k " << k << " u " << tiny;
    }
  }
}

TEST(Weibull, PdfIsDerivativeOfCdfAndIntegratesToOne) {
  for (const double k : {0.7, 1.0, 1.5, 2.52, 5.0}) {
    const cs::WeibullParams p{k, 2.0, 0.5};
    for (double x = 0.6; x < 8; x += 0.37) {
      const double h = 1e-6;
      const double numeric = (cs::weibull_cdf(x + h, p) - cs::weibull_cdf(x - h, p)) / (2 * h);
      EXPECT_NEAR(cs::weibull_pdf(x, p), numeric, 1e-7) << "k " << k << " x " << x;
    }
    if (k == 1 || k >= 2) {  // smooth enough at rho for Simpson's rule
      // Simpson's rule over [rho, rho + 40 lambda] (the tail beyond is < e^-40).
      const int n = 40000;
      const double a = p.location;
      const double h = 40 * p.scale / n;
      double sum = cs::weibull_pdf(a, p) + cs::weibull_pdf(a + n * h, p);
      for (int i = 1; i < n; ++i) sum += (i % 2 ? 4 : 2) * cs::weibull_pdf(a + i * h, p);
      EXPECT_NEAR(sum * h / 3, 1.0, 1e-6) << "k " << k;
    }
  }
  const cs::WeibullParams exp1{1.0, 2.0, 0.0};
  EXPECT_DOUBLE_EQ(cs::weibull_pdf(0, exp1), 0.5);
  EXPECT_EQ(cs::weibull_pdf(0, cs::WeibullParams{2.0, 1.0, 0.0}), 0.0);
  EXPECT_EQ(cs::weibull_pdf(0, cs::WeibullParams{0.5, 1.0, 0.0}),
            std::numeric_limits<double>::infinity());
  EXPECT_EQ(cs::weibull_pdf(-1, exp1), 0.0);
}

TEST(Weibull, MeanAndVarianceClosedForms) {
  // k = 1: exponential; k = 2: Rayleigh with sigma = lambda / sqrt(2).
  const double lambda = 350e-6;
  EXPECT_NEAR(cs::weibull_mean({1.0, lambda, 0.0}), lambda, 1e-18);
  EXPECT_NEAR(cs::weibull_variance({1.0, lambda, 0.0}), lambda * lambda, 1e-22);
  EXPECT_NEAR(cs::weibull_mean({2.0, lambda, 1e-3}), 1e-3 + lambda * std::sqrt(kPi) / 2, 1e-18);
  EXPECT_NEAR(cs::weibull_variance({2.0, lambda, 1e-3}), lambda * lambda * (1 - kPi / 4), 1e-22);
}

TEST(Digamma, KnownValues) {
  struct Case {
    double x;
    double psi;
  };
  const Case cases[] = {
      {1.0, -kEulerGamma},
      {0.5, -kEulerGamma - 2 * std::log(2.0)},
      {0.25, -kEulerGamma - kPi / 2 - 3 * std::log(2.0)},
      {1.0 / 3, -kEulerGamma - kPi / (2 * std::sqrt(3.0)) - 1.5 * std::log(3.0)},
      {1.5, 2 - kEulerGamma - 2 * std::log(2.0)},
  };
  for (const auto& c : cases) {
    EXPECT_NEAR(cs::digamma(c.x), c.psi, 2e-15 * std::max(1.0, std::fabs(c.psi))) << "x " << c.x;
  }
  // psi(n) = H_(n-1) - gamma.
  double harmonic = 0;
  for (int n = 1; n <= 60; ++n) {
    const double expected = harmonic - kEulerGamma;
    EXPECT_NEAR(cs::digamma(n), expected, 4e-15 * std::max(1.0, std::fabs(expected))) << "n " << n;
    harmonic += 1.0 / n;
  }
  // Near the positive root x0 = 1.4616321449683623 (absolute accuracy).
  EXPECT_NEAR(cs::digamma(1.4616321449683623), 0.0, 1e-15);
  // Small and large arguments against their expansions.
  const double s = 1e-8;
  EXPECT_NEAR(cs::digamma(s), -1 / s - kEulerGamma + kPi * kPi / 6 * s, 1e-7);
  const double big = 1e6;
  EXPECT_NEAR(cs::digamma(big), std::log(big) - 0.5 / big - 1 / (12 * big * big), 1e-15);
}

TEST(Digamma, ReflectionAndRecurrenceIdentities) {
  // psi(1 - x) - psi(x) = pi cot(pi x) and psi(x + 1) = psi(x) + 1/x on a grid.
  for (double x = 0.013; x < 1; x += 0.0191) {
    const double lhs = cs::digamma(1 - x) - cs::digamma(x);
    const double rhs = kPi / std::tan(kPi * x);
    EXPECT_NEAR(lhs, rhs, 1e-13 * std::max(1.0, std::fabs(rhs))) << "x " << x;
  }
  for (double x = 0.05; x < 40; x *= 1.173) {
    const double lhs = cs::digamma(x + 1);
    const double rhs = cs::digamma(x) + 1 / x;
    EXPECT_NEAR(lhs, rhs, 1e-14 * std::max(1.0, std::fabs(rhs))) << "x " << x;
  }
  // Against a central difference of lgamma (accurate to ~1e-8).
  for (double x = 0.3; x < 30; x *= 1.31) {
    const double h = 1e-5 * x;
    const double numeric = (std::lgamma(x + h) - std::lgamma(x - h)) / (2 * h);
    EXPECT_NEAR(cs::digamma(x), numeric, 1e-7 * std::max(1.0, std::fabs(numeric))) << "x " << x;
  }
}

TEST(Digamma, RejectsNonPositive) {
  EXPECT_THROW(cs::digamma(0), std::invalid_argument);
  EXPECT_THROW(cs::digamma(-1.5), std::invalid_argument);
  EXPECT_THROW(cs::digamma(std::nan("")), std::invalid_argument);
  EXPECT_THROW(cs::digamma(std::numeric_limits<double>::infinity()), std::invalid_argument);
}

TEST(Rng, GoldenSequence) {
  // xoshiro256++ seeded by splitmix64, reference values computed independently. These
  // pin the stream: a change here changes every seeded simulation in the project.
  struct Case {
    std::uint64_t seed;
    std::uint64_t first[4];
  };
  const Case cases[] = {
      {0,
       {0x53175d61490b23dfULL, 0x61da6f3dc380d507ULL, 0x5c0fdf91ec9a7bfcULL,
        0x02eebf8c3bbe5e1aULL}},
      {42,
       {0xd0764d4f4476689fULL, 0x519e4174576f3791ULL, 0xfbe07cfb0c24ed8cULL,
        0xb37d9f600cd835b8ULL}},
      {0xDEADBEEF,
       {0x0c520eb8fea98edeULL, 0x2b74a6338b80e0e2ULL, 0xbe238770c3795322ULL,
        0x5f235f98a244ea97ULL}},
  };
  for (const auto& c : cases) {
    cs::Rng rng(c.seed);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(rng.next_u64(), c.first[i]) << "seed " << c.seed;
  }
  cs::Rng rng(42);
  EXPECT_EQ(rng.uniform(), 0.8143051451229099);
  EXPECT_EQ(rng.uniform(), 0.31882104006166123);
  EXPECT_EQ(rng.uniform(), 0.9838941681774888);
}

TEST(Rng, SameSeedSameStreamDifferentSeedDifferentStream) {
  cs::Rng a(7), b(7), c(8);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    differs = differs || x != c.next_u64();
  }
  EXPECT_TRUE(differs);
}

TEST(Rng, UniformIsOpenIntervalOnAGrid) {
  const std::uint64_t seed = 12345;
  cs::Rng rng(seed);
  double sum = 0, sum2 = 0;
  const int n = 1000000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GT(u, 0.0) << "seed " << seed;
    ASSERT_LT(u, 1.0) << "seed " << seed;
    // u = (j + 1/2) / 2^52 exactly.
    const double j = u * 0x1.0p52 - 0.5;
    ASSERT_EQ(j, std::floor(j)) << "seed " << seed;
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n;
  const double var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12 / n)) << "seed " << seed;
  EXPECT_NEAR(var, 1.0 / 12, 5 * std::sqrt(1.0 / 180 / n)) << "seed " << seed;
}

TEST(Rng, NormalMoments) {
  const std::uint64_t seed = 2024;
  cs::Rng rng(seed);
  const int n = 1000000;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    s1 += z;
    s2 += z * z;
    s3 += z * z * z;
    s4 += z * z * z * z;
  }
  // Standard errors of the sample moments of N(0, 1): sqrt(1/n), sqrt(2/n), sqrt(15/n),
  // sqrt(96/n).
  EXPECT_NEAR(s1 / n, 0.0, 5 * std::sqrt(1.0 / n)) << "seed " << seed;
  EXPECT_NEAR(s2 / n, 1.0, 5 * std::sqrt(2.0 / n)) << "seed " << seed;
  EXPECT_NEAR(s3 / n, 0.0, 5 * std::sqrt(15.0 / n)) << "seed " << seed;
  EXPECT_NEAR(s4 / n, 3.0, 5 * std::sqrt(96.0 / n)) << "seed " << seed;
}

TEST(Rng, WeibullDrawsPassKolmogorovSmirnovAndMoments) {
  for (const double k : {0.4, 1.0, 2.52, 6.0}) {
    const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(k * 100);
    const cs::WeibullParams p{k, 350e-6, 0.5e-3};
    cs::Rng rng(seed);
    const int n = 100000;
    std::vector<double> xs(n);
    double sum = 0;
    for (auto& x : xs) {
      x = rng.weibull(p);
      ASSERT_GE(x, p.location) << "seed " << seed;
      sum += x;
    }
    std::sort(xs.begin(), xs.end());
    double d = 0;
    for (int i = 0; i < n; ++i) {
      const double f = cs::weibull_cdf(xs[i], p);
      d = std::max({d, f - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - f});
    }
    // Critical value of the KS statistic at the 0.1 % level: 1.95 / sqrt(n).
    EXPECT_LT(d, 1.95 / std::sqrt(n)) << "k " << k << " seed " << seed;
    const double sd = std::sqrt(cs::weibull_variance(p));
    EXPECT_NEAR(sum / n, cs::weibull_mean(p), 5 * sd / std::sqrt(n))
        << "k " << k << " seed " << seed;
  }
}
