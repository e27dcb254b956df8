#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/sync/error_model.hpp"
#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/weibull.hpp"

namespace cs = chronoscan::sync;

namespace {

// Table 8.1: k = 2.52, lambda = 0.00035 s, 5 Hz.
const cs::WeibullParams kTableParams{2.52, 0.00035, 0.0};
constexpr double kTablePeriod = 0.2;

}  // namespace

TEST(ErrorModel, PsiMatchesEq752) {
  // psi = 2 / (T (N - 1)) ((k + 1) / (N - 1))^(1/k), by hand for N = 11, T = 0.5, k = 2.
  EXPECT_NEAR(cs::psi(11, 0.5, 2.0), 2 / (0.5 * 10) * std::sqrt(3.0 / 10), 1e-15);
  EXPECT_NEAR(cs::psi(2, 1.0, 1.0), 2 * 2.0, 1e-15);
  // Decreasing in N.
  double previous = cs::psi(2, 0.2, 2.52);
  for (std::size_t n = 3; n < 2000; n += 7) {
    const double now = cs::psi(n, 0.2, 2.52);
    EXPECT_LT(now, previous) << "N " << n;
    previous = now;
  }
}

TEST(ErrorModel, PreconditionsThrow) {
  const cs::WeibullParams p;
  EXPECT_THROW(cs::psi(1, 0.2, 2.0), std::invalid_argument);
  EXPECT_THROW(cs::psi(0, 0.2, 2.0), std::invalid_argument);
  EXPECT_THROW(cs::psi(10, 0.0, 2.0), std::invalid_argument);
  EXPECT_THROW(cs::psi(10, -0.2, 2.0), std::invalid_argument);
  EXPECT_THROW(cs::psi(10, std::nan(""), 2.0), std::invalid_argument);
  EXPECT_THROW(cs::psi(10, 0.2, 0.0), std::invalid_argument);
  EXPECT_THROW(cs::maxsep_expected_skew_error(1, 0.2, p), std::invalid_argument);
  EXPECT_THROW(cs::maxsep_expected_skew_error(10, 0.2, cs::WeibullParams{1, -1, 0}),
               std::invalid_argument);
  EXPECT_THROW(cs::maxsep_skew_error_stddev(10, 0.0, p), std::invalid_argument);
  EXPECT_THROW(cs::moon_expected_skew_error(10, 0.2, cs::WeibullParams{0, 1, 0}),
               std::invalid_argument);
  EXPECT_THROW(cs::moon_skew_error_stddev(1, 0.2, p), std::invalid_argument);
  for (const double c : {0.0, 1.0, -0.5, 1.5, std::nan("")}) {
    EXPECT_THROW(cs::maxsep_skew_error_bound(10, 0.2, p, c), std::invalid_argument) << c;
    EXPECT_THROW(cs::required_samples_maxsep(1e-6, 0.2, p, c), std::invalid_argument) << c;
    EXPECT_THROW(cs::required_samples_moon(1e-6, 0.2, p, c), std::invalid_argument) << c;
    EXPECT_THROW(cs::min_detectable_skew_error(10, 0.2, p, c), std::invalid_argument) << c;
  }
  EXPECT_THROW(cs::required_samples_maxsep(0.0, 0.2, p, 0.9), std::invalid_argument);
  EXPECT_THROW(cs::required_samples_maxsep(1e-6, 0.0, p, 0.9), std::invalid_argument);
  EXPECT_THROW(cs::required_samples_moon(-1e-6, 0.2, p, 0.9), std::invalid_argument);
  EXPECT_THROW(cs::min_detectable_skew_error(1, 0.2, p, 0.9), std::invalid_argument);
  EXPECT_THROW(cs::offset_error_bound(-1e-6, 1, 0), std::invalid_argument);
  EXPECT_THROW(cs::offset_error_bound(1e-6, -1, 0), std::invalid_argument);
  EXPECT_THROW(cs::offset_error_bound(1e-6, 1, std::nan("")), std::invalid_argument);
  EXPECT_THROW(cs::separation_error(std::nan(""), 0, 0), std::invalid_argument);
}

TEST(ErrorModel, ExpectedErrorIsMeanOfScaledWeibull) {
  // Eq. (7.53): the anchored slope error is Weibull(psi lambda, k), so (7.56) and (7.57)
  // are its mean and standard deviation.
  for (const double k : {0.4, 1.0, 2.52, 5.0}) {
    const cs::WeibullParams p{k, 1.35e-3, 0.0};
    for (const std::size_t n : {2u, 10u, 50u, 1000u}) {
      const cs::WeibullParams scaled{k, cs::psi(n, 0.02, k) * p.scale, 0.0};
      EXPECT_NEAR(cs::maxsep_expected_skew_error(n, 0.02, p) / cs::weibull_mean(scaled), 1, 1e-14)
          << "k " << k << " N " << n;
      EXPECT_NEAR(
          cs::maxsep_skew_error_stddev(n, 0.02, p) / std::sqrt(cs::weibull_variance(scaled)), 1,
          1e-13)
          << "k " << k << " N " << n;
      // The c-bound is the c-quantile of the same distribution.
      EXPECT_NEAR(
          cs::maxsep_skew_error_bound(n, 0.02, p, 0.99) / cs::weibull_quantile(0.99, scaled), 1,
          1e-14)
          << "k " << k << " N " << n;
    }
  }
}

TEST(ErrorModel, BoundAndRequiredSamplesAreInverse) {
  // (a): maxsep_skew_error_bound (Eq. 7.52) solved back through Eq. (7.60) gives N.
  for (const double k : {0.4, 1.0, 2.52, 5.0}) {
    const cs::WeibullParams p{k, 350e-6, 0.0};
    for (const double c : {0.5, 0.9, 0.95, 0.99, 0.999}) {
      for (const std::size_t n : {2u, 3u, 10u, 20u, 100u, 1000u, 10240u}) {
        const double phi = cs::maxsep_skew_error_bound(n, 0.2, p, c);
        EXPECT_NEAR(cs::required_samples_maxsep(phi, 0.2, p, c), static_cast<double>(n), 1e-10 * n)
            << "k " << k << " c " << c << " N " << n;
        // Moon: its bound is 2^(1/k) times the MaxSep bound (Eq. 7.58's scaling), and
        // Eq. (7.61) inverts that.
        const double phi_moon = std::pow(2.0, 1 / k) * phi;
        EXPECT_NEAR(cs::required_samples_moon(phi_moon, 0.2, p, c), static_cast<double>(n),
                    1e-10 * n)
            << "k " << k << " c " << c << " N " << n;
      }
    }
  }
}

TEST(ErrorModel, MoonToMaxSepRatios) {
  // (b): Eqs. (7.58)/(7.56) and (7.59)/(7.57) = 2^(1/k); (7.61)/(7.60) = 2^(1/(k+1)) on
  // the bracket term, i.e. after removing the "+ 1".
  for (const double k : {0.4, 1.0, 2.52, 5.0}) {
    const cs::WeibullParams p{k, 1.35e-3, 0.0};
    for (const std::size_t n : {2u, 17u, 500u}) {
      EXPECT_NEAR(
          cs::moon_expected_skew_error(n, 0.02, p) / cs::maxsep_expected_skew_error(n, 0.02, p),
          std::pow(2.0, 1 / k), 1e-13)
          << "k " << k;
      EXPECT_NEAR(cs::moon_skew_error_stddev(n, 0.02, p) / cs::maxsep_skew_error_stddev(n, 0.02, p),
                  std::pow(2.0, 1 / k), 1e-13)
          << "k " << k;
    }
    for (const double eps : {1e-9, 1e-7, 1e-5}) {
      for (const double c : {0.9, 0.99}) {
        const double ms = cs::required_samples_maxsep(eps, 0.02, p, c) - 1;
        const double moon = cs::required_samples_moon(eps, 0.02, p, c) - 1;
        EXPECT_NEAR(moon / ms, std::pow(2.0, 1 / (k + 1)), 1e-13) << "k " << k << " eps " << eps;
      }
    }
  }
  // Eq. (7.60) by hand: k = 1, lambda = 1e-3, T = 0.1, eps = 1e-4, c = 1 - e^-1:
  // [2 * (2e-3 / 1e-5) * 1]^(1/2) + 1 = 21.
  EXPECT_NEAR(
      cs::required_samples_maxsep(1e-4, 0.1, cs::WeibullParams{1, 1e-3, 0}, 1 - std::exp(-1.0)),
      21.0, 1e-12);
}

TEST(ErrorModel, TableEightOneReproduced) {
  // (c): Table 8.1, PPM, windows of 20 * 2^i samples at 5 Hz, k = 2.52, lambda = 350 us.
  // Measured deviations of min_detectable_skew_error at c = 0.95 from the printed values:
  //   20: -0.47 %, 40: -0.48 %, 80: -0.47 %, 160: -0.47 %, 320: -0.58 %, 640: -0.72 %,
  //   1280: -0.68 %, 2560: +3.1 %, 5120: -2.1 %, 10240: +11.5 %.
  // The last three rows are printed to two decimals (0.15, 0.06, 0.02 against our 0.1546,
  // 0.0587, 0.0223), so the tolerance is 1 % or half a unit in the last printed place,
  // whichever is larger; the first seven rows are within 1 % outright.
  const double printed[] = {136.39, 51.80, 19.67, 7.47, 2.84, 1.08, 0.41, 0.15, 0.06, 0.02};
  std::size_t n = 20;
  double previous = 0;
  for (int row = 0; row < 10; ++row, n *= 2) {
    const double ppm = 1e6 * cs::min_detectable_skew_error(n, kTablePeriod, kTableParams, 0.95);
    const double tolerance = std::max(0.01 * printed[row], 0.005);
    EXPECT_NEAR(ppm, printed[row], tolerance) << "N " << n << " ours " << ppm;
    if (row < 7) {
      EXPECT_NEAR(ppm / printed[row], 1, 0.01) << "N " << n << " ours " << ppm;
    }
    if (row > 0) {
      // Successive windows differ by exactly 2^((k+1)/k) (= 2.6332), as in the table.
      EXPECT_NEAR(previous / ppm, std::pow(2.0, (2.52 + 1) / 2.52), 1e-12) << "N " << n;
    }
    previous = ppm;
  }
  // The printed rows do the same to their precision (first seven rows).
  for (int row = 1; row < 7; ++row) {
    EXPECT_NEAR(printed[row - 1] / printed[row], std::pow(2.0, (2.52 + 1) / 2.52), 0.01 * 2.64)
        << "row " << row;
  }
}

TEST(ErrorModel, TableConventionDiffersFromEq760ByKnownFactor) {
  // Eq. (7.60) as printed, solved for eps, is maxsep_skew_error_bound (N - 1 form); the
  // Table 8.1 form uses N. Their ratio is (N / (N - 1))^((k+1)/k), which for N = 20 is
  // large enough that the N - 1 form misses the table's first row by ~7 %.
  const double k = kTableParams.shape;
  for (const std::size_t n : {2u, 20u, 40u, 320u, 10240u}) {
    const double table = cs::min_detectable_skew_error(n, kTablePeriod, kTableParams, 0.95);
    const double eq760 = cs::maxsep_skew_error_bound(n, kTablePeriod, kTableParams, 0.95);
    const double nd = static_cast<double>(n);
    EXPECT_NEAR(eq760 / table, std::pow(nd / (nd - 1), (k + 1) / k), 1e-12) << "N " << n;
  }
  const double first_row_760 =
      1e6 * cs::maxsep_skew_error_bound(20, kTablePeriod, kTableParams, 0.95);
  EXPECT_GT(first_row_760 / 136.39, 1.06);
}

TEST(ErrorModel, OffsetErrorBound) {
  // Eq. (7.62): eps T N + eps_sep / 2.
  EXPECT_DOUBLE_EQ(cs::offset_error_bound(1e-6, 100.0, 20e-6), 1e-4 + 10e-6);
  EXPECT_DOUBLE_EQ(cs::offset_error_bound(0.0, 100.0, 20e-6), 10e-6);
  EXPECT_DOUBLE_EQ(cs::offset_error_bound(1e-6, 100.0, -5e-6), 1e-4);  // clamped
  EXPECT_DOUBLE_EQ(cs::separation_error(3e-3, -1e-3, 1.5e-3), 1e-3);
  EXPECT_DOUBLE_EQ(cs::separation_error(1e-3, -1e-3, 1.5e-3), 0.0);  // clamped
  // Chained with a slope bound over a window of N samples at T.
  const double slope = cs::maxsep_skew_error_bound(50, 0.2, kTableParams, 0.99);
  EXPECT_DOUBLE_EQ(cs::offset_error_bound(slope, 0.2 * 50, 0.0), slope * 10.0);
}

// ---- (d) Monte Carlo of the anchored estimator -------------------------------------------

namespace {

struct AnchoredSimulation {
  double p_both = 0;     ///< frequency of min(a1, a2) - alpha > phi (the event of Eq. 7.32)
  double p_either = 0;   ///< frequency of max(a1, a2) - alpha > phi
  double mean_both = 0;  ///< mean of min(a1, a2) - alpha
  double q95_both = 0;   ///< 0.95-quantile of min(a1, a2) - alpha
};

// Simulates N two-way exchanges at period T: upper bounds d_i = alpha t_i + delta + w_i and
// lower bounds q_i = alpha t_i - delta - w'_i with iid Weibull w, w' (sec. 7.4.3), and the
// two anchored lines of Fig. 7.10: a1 the steepest line through (t_mid, alpha t_mid +
// delta) below every d_i right of t_mid, a2 the steepest through (t_mid, alpha t_mid -
// delta) above every q_j left of t_mid.
AnchoredSimulation simulate_anchored(std::size_t n, double period, const cs::WeibullParams& p,
                                     double phi, int trials, std::uint64_t seed) {
  const double alpha = 37e-6;
  const double delta = 1.5e-3;
  const double t0 = 1000.0;
  const double t_mid = t0 + 0.5 * static_cast<double>(n - 1) * period;
  cs::Rng rng(seed);
  std::vector<double> both;
  both.reserve(trials);
  int count_both = 0, count_either = 0;
  double sum_both = 0;
  for (int trial = 0; trial < trials; ++trial) {
    double a1 = INFINITY, a2 = INFINITY;
    for (std::size_t i = 0; i < n; ++i) {
      const double t = t0 + static_cast<double>(i) * period;
      const double d = alpha * t + delta + rng.weibull(p);
      const double q = alpha * t - delta - rng.weibull(p);
      if (t > t_mid) a1 = std::min(a1, (d - (alpha * t_mid + delta)) / (t - t_mid));
      if (t < t_mid) a2 = std::min(a2, ((alpha * t_mid - delta) - q) / (t_mid - t));
    }
    const double e1 = a1 - alpha, e2 = a2 - alpha;
    count_both += std::min(e1, e2) > phi;
    count_either += std::max(e1, e2) > phi;
    sum_both += std::min(e1, e2);
    both.push_back(std::min(e1, e2));
  }
  std::sort(both.begin(), both.end());
  AnchoredSimulation s;
  s.p_both = static_cast<double>(count_both) / trials;
  s.p_either = static_cast<double>(count_either) / trials;
  s.mean_both = sum_both / trials;
  s.q95_both = both[static_cast<std::size_t>(0.95 * trials)];
  return s;
}

// Eq. (7.34) evaluated exactly for the simulated geometry: the product over the points of
// one half of P(w > phi |t - t_mid|), i.e. exp(-(phi |t - t_mid| / lambda)^k).
double one_side_exact(std::size_t n, double period, const cs::WeibullParams& p, double phi) {
  double log_p = 0;
  const double mid = 0.5 * static_cast<double>(n - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const double dist = static_cast<double>(i) - mid;
    if (dist > 0) log_p -= std::pow(phi * dist * period / p.scale, p.shape);
  }
  return std::exp(log_p);
}

}  // namespace

TEST(ErrorModel, AnchoredEstimatorMonteCarloMatchesProductFormula) {
  // (d): the frequency of the anchored event equals the product (7.34); the closed form
  // (7.51)/(7.52) is an upper bound on that product here, and a tight one:
  //   odd N (m = (N-1)/2, distances 1..m):       1 <= ln P_exact / ln P_752 <= ((m+1)/m)^(k+1)
  //   even N (m = N/2, distances 1/2 .. m-1/2):  1 <= ln P_exact / ln P_752 <= (m/(m-1/2))^(k+1)
  const cs::WeibullParams p = kTableParams;
  const double period = kTablePeriod;
  const int trials = 40000;
  std::uint64_t seed = 20240601;
  for (const std::size_t n : {40u, 41u, 120u}) {
    for (const double closed_target : {0.5, 0.2, 0.05}) {
      ++seed;
      // phi at which Eq. (7.52) gives P(eps > phi) = closed_target.
      const double phi =
          cs::psi(n, period, p.shape) * p.scale * std::pow(-std::log(closed_target), 1 / p.shape);
      const double closed = std::exp(-std::pow(phi / (cs::psi(n, period, p.shape) * p.scale),
                                               p.shape));  // Eq. (7.52)
      const double side = one_side_exact(n, period, p, phi);
      const double exact = side * side;  // Eq. (7.34)
      const AnchoredSimulation sim = simulate_anchored(n, period, p, phi, trials, seed);

      const double se = std::sqrt(exact * (1 - exact) / trials);
      EXPECT_NEAR(sim.p_both, exact, 5 * se)
          << "N " << n << " target " << closed_target << " seed " << seed;

      const double log_ratio = std::log(exact) / std::log(closed);
      const double half = 0.5 * static_cast<double>(n);
      const double m = std::floor(half);
      const double upper =
          n % 2 ? std::pow((m + 1) / m, p.shape + 1) : std::pow(half / (half - 0.5), p.shape + 1);
      EXPECT_GE(log_ratio, 1.0) << "N " << n << " target " << closed_target;
      EXPECT_LE(log_ratio, upper) << "N " << n << " target " << closed_target;

      // The max of the two lines (the anchored estimator of Theorem 7.4.7) exceeds phi
      // when either does; the halves are independent.
      const double either = 1 - (1 - side) * (1 - side);
      EXPECT_NEAR(sim.p_either, either, 5 * std::sqrt(either * (1 - either) / trials))
          << "N " << n << " target " << closed_target << " seed " << seed;
    }
  }
}

TEST(ErrorModel, AnchoredEstimatorMonteCarloRespectsExpectedErrorAndBound) {
  // The simulated min(a1, a2) - alpha, whose survival function is the product (7.34) and
  // hence below the closed form, has mean below Eq. (7.56) and 0.95-quantile below the
  // c = 0.95 bound, and both are close to them (within 5 % for these N).
  const cs::WeibullParams p = kTableParams;
  const int trials = 40000;
  std::uint64_t seed = 777;
  for (const std::size_t n : {40u, 41u, 120u}) {
    ++seed;
    const AnchoredSimulation sim = simulate_anchored(n, kTablePeriod, p, 0.0, trials, seed);
    const double expected = cs::maxsep_expected_skew_error(n, kTablePeriod, p);
    const double se = cs::maxsep_skew_error_stddev(n, kTablePeriod, p) / std::sqrt(trials);
    EXPECT_LT(sim.mean_both, expected + 5 * se) << "N " << n << " seed " << seed;
    EXPECT_GT(sim.mean_both, 0.95 * expected) << "N " << n << " seed " << seed;
    const double bound = cs::maxsep_skew_error_bound(n, kTablePeriod, p, 0.95);
    EXPECT_LT(sim.q95_both, bound) << "N " << n << " seed " << seed;
    EXPECT_GT(sim.q95_both, 0.95 * bound) << "N " << n << " seed " << seed;
  }
}

TEST(ErrorModel, ClosedFormDoesNotBoundTheMaxOfTheAnchoredLines) {
  // Documents a limitation (see error_model.hpp): Eqs. (7.32)-(7.35) give the probability
  // that *both* anchored lines exceed alpha + phi, while Theorem 7.4.7 bounds the MaxSep
  // slope by the *steeper* of them. At the c = 0.95 bound the steeper line exceeds phi
  // far more often than 5 % (about 35 % for N = 41).
  const cs::WeibullParams p = kTableParams;
  const std::size_t n = 41;
  const std::uint64_t seed = 4141;
  const double phi = cs::maxsep_skew_error_bound(n, kTablePeriod, p, 0.95);
  const AnchoredSimulation sim = simulate_anchored(n, kTablePeriod, p, phi, 50000, seed);
  EXPECT_LT(sim.p_both, 0.05) << "seed " << seed;
  EXPECT_GT(sim.p_either, 0.25) << "seed " << seed;
}

// The two-sided union bound must hold for the real MaxSep estimator: simulate it. The
// thesis's one-sided figure (7.52) holds for k = 2.52 but not for the heavy-tailed
// k = 0.4 of sec. 7.6, where it is exceeded about 10 % of the time at c = 0.95.
TEST(ErrorModel, TwoSidedBoundCoversTheMaxSepEstimator) {
  struct Case {
    double k, lambda;
    bool thesis_holds;
  };
  for (const Case c : {Case{2.52, 350e-6, true}, Case{0.4, 1.35e-3, false}}) {
    const chronoscan::sync::WeibullParams w{c.k, c.lambda, 0};
    for (std::size_t n : {20u, 50u, 200u}) {
      int exceed = 0, exceed_thesis = 0;
      const int runs = 2000;
      for (int r = 0; r < runs; ++r) {
        chronoscan::sync::Rng rng(1000 + static_cast<std::uint64_t>(r) * 7919 + n);
        chronoscan::sync::MaxSepSolver s;
        const double alpha = 1e-4;
        const auto ns = [](double x) { return static_cast<std::int64_t>(std::llround(x * 1e9)); };
        for (std::size_t i = 0; i < n; ++i) {
          const double t0 = 0.1 * static_cast<double>(i);
          const double up = 5e-3 + rng.weibull(w), down = 5e-3 + rng.weibull(w);
          const double t1 = t0 + up, t2 = t1 + 20e-6;  // server times; client = s + alpha s
          s.add_lower({ns(t1), ns(alpha * t1 - up)});
          s.add_upper({ns(t2), ns(alpha * t2 + down)});
        }
        const double err = std::fabs(s.solution().slope - alpha);
        exceed += err > chronoscan::sync::maxsep_skew_error_bound_two_sided(n, 0.1, w, 0.95);
        exceed_thesis += err > chronoscan::sync::maxsep_skew_error_bound(n, 0.1, w, 0.95);
      }
      const std::string ctx =
          "k " + std::to_string(c.k) + " N " + std::to_string(n) + " (seeds 1000 + 7919 r + N)";
      EXPECT_LE(exceed, runs * 5 / 100) << ctx;
      if (c.thesis_holds) {
        EXPECT_LE(exceed_thesis, runs * 5 / 100) << ctx;
      } else {
        EXPECT_GT(exceed_thesis, runs * 5 / 100) << ctx;
      }
      RecordProperty("thesis_exceeded_k" + std::to_string(c.k) + "_N" + std::to_string(n),
                     exceed_thesis);
      RecordProperty("two_sided_exceeded_k" + std::to_string(c.k) + "_N" + std::to_string(n),
                     exceed);
    }
  }
}
