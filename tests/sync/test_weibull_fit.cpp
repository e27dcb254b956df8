#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <stdexcept>
#include <vector>

#include "chronoscan/sync/weibull.hpp"
#include "chronoscan/sync/weibull_fit.hpp"

namespace cs = chronoscan::sync;

namespace {

struct Reference {
  double mean;
  double variance;
};

// Two-pass mean and unbiased variance in long double.
template <class It>
Reference two_pass(It begin, It end) {
  long double sum = 0;
  std::size_t n = 0;
  for (It it = begin; it != end; ++it, ++n) sum += *it;
  const long double mean = sum / n;
  long double ss = 0;
  for (It it = begin; it != end; ++it) ss += (*it - mean) * (*it - mean);
  return {static_cast<double>(mean), n < 2 ? 0.0 : static_cast<double>(ss / (n - 1))};
}

struct Sample {
  double mean = 0;
  double variance = 0;
  double minimum = std::numeric_limits<double>::infinity();
  std::size_t n = 0;
};

Sample draw(const cs::WeibullParams& p, std::size_t n, std::uint64_t seed) {
  cs::Rng rng(seed);
  cs::RunningStats stats;
  Sample s;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = rng.weibull(p);
    stats.add(x);
    s.minimum = std::min(s.minimum, x);
  }
  s.mean = stats.mean();
  s.variance = stats.variance();
  s.n = n;
  return s;
}

}  // namespace

// ---- RunningStats -----------------------------------------------------------------------

TEST(RunningStats, EmptyAndSingleSample) {
  cs::RunningStats s;
  EXPECT_EQ(s.count(), 0u);
  EXPECT_EQ(s.mean(), 0.0);
  EXPECT_EQ(s.variance(), 0.0);
  EXPECT_THROW(s.remove(1.0), std::invalid_argument);
  EXPECT_THROW(s.add(std::nan("")), std::invalid_argument);
  EXPECT_THROW(s.add(std::numeric_limits<double>::infinity()), std::invalid_argument);
  s.add(4.0);
  EXPECT_EQ(s.count(), 1u);
  EXPECT_EQ(s.mean(), 4.0);
  EXPECT_EQ(s.variance(), 0.0);
  s.add(6.0);
  EXPECT_EQ(s.mean(), 5.0);
  EXPECT_EQ(s.variance(), 2.0);
  EXPECT_DOUBLE_EQ(s.stddev(), std::sqrt(2.0));
  s.remove(6.0);
  EXPECT_EQ(s.count(), 1u);
  EXPECT_EQ(s.mean(), 4.0);
  EXPECT_EQ(s.variance(), 0.0);
  s.remove(4.0);
  EXPECT_EQ(s.count(), 0u);
  EXPECT_EQ(s.mean(), 0.0);
  s.add(1.0);
  s.clear();
  EXPECT_EQ(s.count(), 0u);
}

TEST(RunningStats, MatchesTwoPassOnSeededData) {
  const std::uint64_t seed = 31337;
  cs::Rng rng(seed);
  std::vector<double> xs;
  cs::RunningStats s;
  for (int i = 0; i < 10000; ++i) {
    xs.push_back(3.0 + 2.0 * rng.normal());
    s.add(xs.back());
    if (i % 997 == 1) {
      const Reference r = two_pass(xs.begin(), xs.end());
      ASSERT_NEAR(s.mean(), r.mean, 1e-13 * std::fabs(r.mean)) << "i " << i << " seed " << seed;
      ASSERT_NEAR(s.variance(), r.variance, 1e-12 * r.variance) << "i " << i << " seed " << seed;
    }
  }
}

TEST(RunningStats, RemoveInvertsAddOverSlidingWindows) {
  const std::uint64_t seed = 4242;
  for (const std::size_t window : {2u, 5u, 50u, 1000u}) {
    cs::Rng rng(seed + window);
    std::deque<double> contents;
    cs::RunningStats s;
    for (int i = 0; i < 10000; ++i) {
      const double x = 1e-3 + 3.5e-4 * rng.weibull(cs::WeibullParams{2.52, 1.0, 0.0});
      if (contents.size() == window) {
        s.remove(contents.front());
        contents.pop_front();
      }
      contents.push_back(x);
      s.add(x);
      ASSERT_EQ(s.count(), contents.size());
      if (i % 101 == 0 || i == 9999) {
        const Reference r = two_pass(contents.begin(), contents.end());
        ASSERT_NEAR(s.mean(), r.mean, 1e-12 * r.mean)
            << "window " << window << " i " << i << " seed " << seed + window;
        ASSERT_NEAR(s.variance(), r.variance, 1e-8 * r.variance + 1e-30)
            << "window " << window << " i " << i << " seed " << seed + window;
      }
    }
  }
}

TEST(RunningStats, NoCatastrophicCancellationWithLargeOffset) {
  // Appendix G: the textbook formula (G.1) loses everything when the data sit on a large
  // offset. y are multiples of 2^-20 in [0, 1), so 1e9 + y is exact and the reference
  // variance can be computed from y alone.
  const std::uint64_t seed = 99;
  cs::Rng rng(seed);
  const double offset = 1e9;
  std::vector<double> ys;
  cs::RunningStats s;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 10000; ++i) {
    const double y = std::floor(rng.uniform() * 0x1.0p20) * 0x1.0p-20;
    ys.push_back(y);
    const double x = offset + y;
    s.add(x);
    sum += x;
    sum2 += x * x;
  }
  const Reference r = two_pass(ys.begin(), ys.end());
  // What is left is the resolution of the offset data: ulp(1e9) = 1.2e-7 against a spread
  // of 0.29, and ~1e-5 of accumulated rounding in the running mean (1e-14 of the offset).
  EXPECT_NEAR(s.mean() - offset, r.mean, 2e-5) << "seed " << seed;
  EXPECT_NEAR(s.variance() / r.variance, 1.0, 2e-6) << "seed " << seed;
  // The naive single-pass formula on the same data is wrong in its leading digit.
  const double n = 10000;
  const double naive = (n * sum2 - sum * sum) / (n * (n - 1));
  EXPECT_GT(std::fabs(naive / r.variance - 1), 1e-2) << "naive " << naive;

  // Sliding removal on the offset data stays accurate too.
  cs::RunningStats w;
  const std::size_t window = 100;
  for (std::size_t i = 0; i < ys.size(); ++i) {
    if (i >= window) w.remove(offset + ys[i - window]);
    w.add(offset + ys[i]);
  }
  const Reference rw = two_pass(ys.end() - window, ys.end());
  EXPECT_NEAR(w.variance() / rw.variance, 1.0, 1e-5) << "seed " << seed;
}

// ---- SlidingMinimum ---------------------------------------------------------------------

TEST(SlidingMinimum, MatchesBruteForce) {
  const std::uint64_t seed = 8080;
  for (const std::size_t window : {1u, 2u, 3u, 7u, 64u, 1000u, 20000u}) {
    for (const bool ties : {false, true}) {
      cs::Rng rng(seed + window);
      cs::SlidingMinimum sm(window);
      std::vector<double> xs;
      for (int i = 0; i < 10000; ++i) {
        double x = rng.uniform();
        if (ties) x = std::floor(x * 5);  // many equal values
        xs.push_back(x);
        sm.push(x);
        const std::size_t size = std::min<std::size_t>(xs.size(), window);
        ASSERT_EQ(sm.size(), size);
        const double brute =
            *std::min_element(xs.end() - static_cast<std::ptrdiff_t>(size), xs.end());
        ASSERT_EQ(sm.min(), brute)
            << "window " << window << " i " << i << " ties " << ties << " seed " << seed + window;
      }
    }
  }
}

TEST(SlidingMinimum, MonotoneSequencesAndClear) {
  // Increasing input keeps the whole window in the minima list; decreasing keeps one.
  cs::SlidingMinimum sm(10);
  EXPECT_EQ(sm.min(), std::numeric_limits<double>::infinity());
  for (int i = 0; i < 100; ++i) {
    sm.push(i);
    EXPECT_EQ(sm.min(), std::max(0, i - 9)) << "i " << i;
  }
  sm.clear();
  EXPECT_EQ(sm.size(), 0u);
  EXPECT_EQ(sm.min(), std::numeric_limits<double>::infinity());
  for (int i = 100; i > 0; --i) {
    sm.push(i);
    EXPECT_EQ(sm.min(), i);
  }
  EXPECT_THROW(cs::SlidingMinimum(0), std::invalid_argument);
  EXPECT_THROW(sm.push(std::nan("")), std::invalid_argument);
}

// ---- Modified moment estimator ----------------------------------------------------------

TEST(Mme, DerivativeF5MatchesNumericalDifferentiation) {
  // Eq. (F.5) as printed, against a five-point central difference of (F.2) (truncation
  // error O(h^4); the rounding of Gamma_2 - Gamma_1^2 limits it to ~1e-9 at k = 50).
  for (const double k : {0.1, 0.4, 0.8, 1.0, 1.5, 2.0, 2.52, 4.0, 10.0, 50.0}) {
    for (const std::size_t n : {2u, 5u, 10u, 200u, 20000u, 10000000u}) {
      const double h = 1e-3 * k;
      auto f = [n](double x) { return cs::mme_moment_function(x, n); };
      const double numeric = (f(k - 2 * h) - 8 * f(k - h) + 8 * f(k + h) - f(k + 2 * h)) / (12 * h);
      const double analytic = cs::mme_moment_function_derivative(k, n);
      EXPECT_NEAR(analytic, numeric, 1e-7 * std::fabs(numeric)) << "k " << k << " n " << n;
    }
  }
  EXPECT_THROW(cs::mme_moment_function(0.01, 10), std::invalid_argument);
  EXPECT_THROW(cs::mme_moment_function_derivative(2.0, 1), std::invalid_argument);
}

TEST(Mme, ExactOnPopulationMoments) {
  // Feeding the population mean, variance and expected minimum
  // (rho + lambda Gamma_1 n^(-1/k)) makes (F.2)-(F.4) hold exactly at the true parameters.
  for (const double k : {0.5, 1.0, 2.52, 4.0, 8.0}) {
    for (const std::size_t n : {10u, 200u, 100000u}) {
      const cs::WeibullParams p{k, 350e-6, 0.5e-3};
      const double g1 = std::tgamma(1 + 1 / k);
      const double expected_min =
          p.location + p.scale * g1 * std::pow(static_cast<double>(n), -1 / k);
      cs::MmeOptions o;
      o.min_shape = 0;
      const cs::MmeResult r =
          cs::fit_weibull_mme(cs::weibull_mean(p), cs::weibull_variance(p), expected_min, n, o);
      ASSERT_TRUE(r.ok) << r.message;
      EXPECT_FALSE(r.shape_clamped);
      EXPECT_NEAR(r.params.shape / k, 1, 1e-9) << "k " << k << " n " << n;
      EXPECT_NEAR(r.params.scale / p.scale, 1, 1e-9) << "k " << k << " n " << n;
      EXPECT_NEAR((r.params.location - p.location) / p.scale, 0, 1e-9) << "k " << k << " n " << n;
      EXPECT_LE(r.iterations, 20) << "k " << k << " n " << n;
    }
  }
}

TEST(Mme, RecoversParametersFromLargeSamples) {
  // Spread of the estimates over 200-400 seeds (relative sd of k, lambda; sd of rho in
  // units of lambda), which set the sample sizes here to keep every tolerance >= 4 sd:
  //   k = 1.5,  n = 2e4: 0.58 %, 0.50 %, 0.08 %
  //   k = 2.52, n = 2e4: 1.16 %, 0.96 %, 0.82 %   (so rho within 2 % of lambda is only
  //   k = 2.52, n = 1e5: 0.55 %, 0.44 %, 0.40 %    2.4 sd at n = 2e4: 1e5 is used)
  //   k = 4,    n = 1e6: 1.30 %, 1.09 %, 1.06 %   (the minimum converges like n^(-1/k))
  //   k = 0.8,  n = 2e4: 0.85 %, 0.98 %, ~0
  struct Case {
    double k;
    std::size_t n;
    double tol_k, tol_lambda, tol_rho;
  };
  const Case cases[] = {
      {1.5, 20000, 0.05, 0.05, 0.02},    {2.5, 100000, 0.05, 0.05, 0.02},
      {2.52, 20000, 0.05, 0.05, 0.035},  {2.52, 100000, 0.05, 0.05, 0.02},
      {4.0, 1000000, 0.06, 0.05, 0.045}, {0.8, 20000, 0.05, 0.05, 0.02},
  };
  std::uint64_t seed = 5150;
  for (const auto& c : cases) {
    ++seed;
    const cs::WeibullParams truth{c.k, 350e-6, 0.5e-3};
    const Sample s = draw(truth, c.n, seed);
    cs::MmeOptions o;
    o.min_shape = 0;
    const cs::MmeResult r = cs::fit_weibull_mme(s.mean, s.variance, s.minimum, s.n, o);
    ASSERT_TRUE(r.ok) << r.message << " seed " << seed;
    EXPECT_FALSE(r.shape_clamped);
    EXPECT_NEAR(r.params.shape / c.k, 1, c.tol_k)
        << "k " << c.k << " n " << c.n << " seed " << seed;
    EXPECT_NEAR(r.params.scale / truth.scale, 1, c.tol_lambda)
        << "k " << c.k << " n " << c.n << " seed " << seed;
    EXPECT_NEAR((r.params.location - truth.location) / truth.scale, 0, c.tol_rho)
        << "k " << c.k << " n " << c.n << " seed " << seed;
    // The unclamped MME places rho below the sample minimum.
    EXPECT_LT(r.params.location, s.minimum) << "seed " << seed;
  }
}

TEST(Mme, ClampsShapeAtMinimum) {
  // Data with k = 0.8 and the k > 2 rule of sec. 8.1.2: k = 2 exactly, lambda and rho
  // from (F.3) and (F.4) with that k.
  const std::uint64_t seed = 808;
  const cs::WeibullParams truth{0.8, 350e-6, 0.5e-3};
  const Sample s = draw(truth, 20000, seed);
  const cs::MmeResult r = cs::fit_weibull_mme(s.mean, s.variance, s.minimum, s.n, {});
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(r.shape_clamped);
  EXPECT_EQ(r.params.shape, 2.0);
  EXPECT_EQ(r.iterations, 0);
  const double g1 = std::tgamma(1.5), g2 = std::tgamma(2.0);
  const double lambda = std::sqrt(s.variance) / std::sqrt(g2 - g1 * g1);
  EXPECT_NEAR(r.params.scale / lambda, 1, 1e-14) << "seed " << seed;
  EXPECT_NEAR(r.params.location, s.mean - lambda * g1, 1e-15) << "seed " << seed;
  // The clamped fit is conservative at the front: its CDF lags the data near rho.
  EXPECT_LT(r.params.location, s.minimum);

  // Without the restriction the same data give k ~ 0.8, unclamped.
  cs::MmeOptions free;
  free.min_shape = 0;
  const cs::MmeResult u = cs::fit_weibull_mme(s.mean, s.variance, s.minimum, s.n, free);
  ASSERT_TRUE(u.ok) << u.message;
  EXPECT_FALSE(u.shape_clamped);
  EXPECT_NEAR(u.params.shape, 0.8, 0.04) << "seed " << seed;

  // Data with k = 2.52 are not clamped by min_shape = 2.
  const Sample t = draw(cs::WeibullParams{2.52, 350e-6, 0.5e-3}, 20000, seed + 1);
  const cs::MmeResult v = cs::fit_weibull_mme(t.mean, t.variance, t.minimum, t.n, {});
  ASSERT_TRUE(v.ok);
  EXPECT_FALSE(v.shape_clamped);
  EXPECT_GT(v.params.shape, 2.0);
}

TEST(Mme, WarmStartConvergesInFewIterations) {
  const std::uint64_t seed = 2718;
  const cs::WeibullParams truth{2.52, 350e-6, 0.5e-3};
  cs::MmeOptions o;
  o.min_shape = 0;
  const Sample a = draw(truth, 5000, seed);
  const Sample b = draw(truth, 5000, seed + 1);
  const cs::MmeResult first = cs::fit_weibull_mme(a.mean, a.variance, a.minimum, a.n, o);
  ASSERT_TRUE(first.ok);
  // Refit on slightly different statistics, started from the previous k.
  o.initial_shape = first.params.shape;
  const double mixed_mean = 0.999 * a.mean + 0.001 * b.mean;
  const double mixed_var = 0.999 * a.variance + 0.001 * b.variance;
  const cs::MmeResult warm = cs::fit_weibull_mme(mixed_mean, mixed_var, a.minimum, a.n, o);
  ASSERT_TRUE(warm.ok);
  EXPECT_LE(warm.iterations, 3) << "seed " << seed;
  // Same answer from cold starts anywhere in (and beyond) the bracket.
  for (const double start : {0.05, 0.5, 2.5, 20.0, 100.0, 500.0}) {
    o.initial_shape = start;
    const cs::MmeResult cold = cs::fit_weibull_mme(mixed_mean, mixed_var, a.minimum, a.n, o);
    ASSERT_TRUE(cold.ok) << "start " << start;
    EXPECT_NEAR(cold.params.shape, warm.params.shape, 1e-9 * warm.params.shape)
        << "start " << start;
    EXPECT_LE(cold.iterations, 50) << "start " << start;
  }
}

TEST(Mme, DegenerateDataAndPreconditions) {
  const cs::MmeOptions o;
  cs::MmeResult r = cs::fit_weibull_mme(1e-3, 0.0, 0.9e-3, 100, o);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty());
  r = cs::fit_weibull_mme(1e-3, 1e-8, 1e-3, 100, o);  // mean == minimum
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty());
  // W far below (F.2)'s range: a shape beyond max_shape.
  r = cs::fit_weibull_mme(1.0, 1e-12, 0.5, 100, o);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty());
  // W huge without the shape restriction: a shape below the bracket.
  cs::MmeOptions free;
  free.min_shape = 0;
  r = cs::fit_weibull_mme(1.0, 1e40, 0.5, 100, free);
  EXPECT_FALSE(r.ok);
  // ... and with it, a clamp.
  r = cs::fit_weibull_mme(1.0, 1e40, 0.5, 100, o);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.shape_clamped);

  EXPECT_THROW(cs::fit_weibull_mme(1, 1, 0, 1, o), std::invalid_argument);
  EXPECT_THROW(cs::fit_weibull_mme(1, -1, 0, 10, o), std::invalid_argument);
  EXPECT_THROW(cs::fit_weibull_mme(std::nan(""), 1, 0, 10, o), std::invalid_argument);
  cs::MmeOptions bad;
  bad.max_iterations = 0;
  EXPECT_NE(bad.validate(), "");
  EXPECT_THROW(cs::fit_weibull_mme(1, 1, 0, 10, bad), std::invalid_argument);
  bad = {};
  bad.min_shape = -1;
  EXPECT_NE(bad.validate(), "");
  bad = {};
  bad.max_shape = 1.0;  // below min_shape
  EXPECT_NE(bad.validate(), "");
  bad = {};
  bad.tolerance = 0;
  EXPECT_NE(bad.validate(), "");
  EXPECT_EQ(cs::MmeOptions{}.validate(), "");
}

// ---- OnlineWeibullFitter ----------------------------------------------------------------

TEST(OnlineWeibullFitter, OptionsValidate) {
  using Mode = cs::OnlineWeibullOptions::Mode;
  EXPECT_EQ(cs::OnlineWeibullOptions{}.validate(), "");
  cs::OnlineWeibullOptions o;
  o.window = 1;
  EXPECT_NE(o.validate(), "");
  EXPECT_THROW(cs::OnlineWeibullFitter{o}, std::invalid_argument);
  o = {};
  o.min_samples = 1;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.mode = Mode::kSlidingWindow;
  o.window = 5;
  EXPECT_NE(o.validate(), "");  // min_samples 10 > window
  o.mode = Mode::kCumulative;
  EXPECT_EQ(o.validate(), "");  // the window is unused
  o = {};
  o.gate_sigma = -1;
  EXPECT_NE(o.validate(), "");
  o = {};
  o.mme.initial_shape = 0;
  EXPECT_NE(o.validate(), "");
}

TEST(OnlineWeibullFitter, CumulativeFitGatesInjectedOutliers) {
  const std::uint64_t seed = 1234;
  const cs::WeibullParams truth{2.52, 350e-6, 0.5e-3};
  cs::Rng rng(seed);
  cs::OnlineWeibullFitter fitter;  // cumulative, 5-sigma gate after 20 samples
  cs::OnlineWeibullOptions ungated_options;
  ungated_options.gate_sigma = 0;
  cs::OnlineWeibullFitter ungated(ungated_options);
  EXPECT_THROW(fitter.add(std::nan("")), std::invalid_argument);

  std::size_t injected = 0, regular_rejected = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double x = rng.weibull(truth);
    const bool outlier = i >= 50 && i % 100 == 0;
    if (outlier) {
      x *= 100;  // a packet held up for 100 times its delay
      ++injected;
    }
    const bool accepted = fitter.add(x);
    ungated.add(x);
    if (outlier) {
      EXPECT_FALSE(accepted) << "i " << i << " seed " << seed;
    } else if (!accepted) {
      ++regular_rejected;
    }
    if (i + 1 < 10) {
      EXPECT_FALSE(fitter.params().has_value()) << "i " << i;
    } else {
      EXPECT_TRUE(fitter.params().has_value()) << "i " << i;
    }
  }
  EXPECT_EQ(fitter.outliers(), injected + regular_rejected);
  // Regular samples beyond 5 sd are rare (at most 2 per run over 100 seeds, early on).
  EXPECT_LE(regular_rejected, 5u) << "seed " << seed;
  EXPECT_EQ(fitter.count(), n - fitter.outliers());
  EXPECT_EQ(ungated.outliers(), 0u);

  const auto p = fitter.params();
  ASSERT_TRUE(p.has_value());
  // ~4 sd of the n = 2e4 MME (worst over 100 seeds: 4.4 %, 3.2 %, 3.4 %).
  EXPECT_NEAR(p->shape / truth.shape, 1, 0.06) << "seed " << seed;
  EXPECT_NEAR(p->scale / truth.scale, 1, 0.05) << "seed " << seed;
  EXPECT_NEAR((p->location - truth.location) / truth.scale, 0, 0.045) << "seed " << seed;
  // Warm-started refits take a few iterations once settled.
  EXPECT_TRUE(fitter.last_fit().ok);
  EXPECT_LE(fitter.last_fit().iterations, 3);
  // Without the gate the 1 % of outliers wreck the fit.
  const auto q = ungated.params();
  ASSERT_TRUE(q.has_value());
  EXPECT_GT(std::fabs(q->scale / truth.scale - 1), 0.5) << "ungated " << q->scale;

  fitter.reset();
  EXPECT_EQ(fitter.count(), 0u);
  EXPECT_EQ(fitter.outliers(), 0u);
  EXPECT_FALSE(fitter.params().has_value());
  EXPECT_FALSE(fitter.last_fit().ok);
}

TEST(OnlineWeibullFitter, GatesOnlyTheUpperTail) {
  using Mode = cs::OnlineWeibullOptions::Mode;
  const std::uint64_t seed = 99991;
  const cs::WeibullParams truth{2.52, 350e-6, 10e-3};
  const double mean = cs::weibull_mean(truth);
  const double sd = std::sqrt(cs::weibull_variance(truth));
  for (const Mode mode : {Mode::kCumulative, Mode::kPeriodic, Mode::kSlidingWindow}) {
    cs::OnlineWeibullOptions o;
    o.mode = mode;
    cs::OnlineWeibullFitter fitter(o);
    cs::Rng rng(seed);
    // Before the warm-up any value is taken.
    for (int i = 0; i < 19; ++i) fitter.add(rng.weibull(truth));
    EXPECT_TRUE(fitter.add(mean + 3 * sd)) << "mode " << static_cast<int>(mode);
    for (int i = 0; i < 480; ++i) fitter.add(rng.weibull(truth));
    // 500 samples in: periodic mode is 100 samples into its third block, sliding mode
    // has a full window.
    EXPECT_TRUE(fitter.add(mean - 10 * sd)) << "mode " << static_cast<int>(mode);
    EXPECT_FALSE(fitter.add(mean + 10 * sd)) << "mode " << static_cast<int>(mode);
    EXPECT_TRUE(fitter.add(mean + 2 * sd)) << "mode " << static_cast<int>(mode);
    EXPECT_EQ(fitter.outliers(), 1u) << "mode " << static_cast<int>(mode) << " seed " << seed;
  }
  // Periodic mode gates the start of a new block with the previous block's statistics.
  cs::OnlineWeibullOptions o;
  o.mode = Mode::kPeriodic;
  cs::OnlineWeibullFitter fitter(o);
  cs::Rng rng(seed);
  for (int i = 0; i < 200; ++i) fitter.add(rng.weibull(truth));
  EXPECT_EQ(fitter.fit_samples(), 0u);
  EXPECT_FALSE(fitter.add(mean + 10 * sd));
  EXPECT_EQ(fitter.outliers(), 1u);
}

TEST(OnlineWeibullFitter, PeriodicModeRefitsPerBlock) {
  const std::uint64_t seed = 777;
  cs::OnlineWeibullOptions o;
  o.mode = cs::OnlineWeibullOptions::Mode::kPeriodic;
  o.window = 200;
  cs::OnlineWeibullFitter fitter(o);
  cs::Rng rng(seed);
  const cs::WeibullParams truth{2.52, 350e-6, 0.5e-3};
  std::vector<double> block;
  std::optional<cs::WeibullParams> previous;
  std::size_t changes = 0;
  for (int i = 1; i <= 1000; ++i) {
    const double x = rng.weibull(truth);
    ASSERT_TRUE(fitter.add(x)) << "i " << i << " seed " << seed;
    block.push_back(x);
    const auto p = fitter.params();
    if (i < 10) {
      EXPECT_FALSE(p.has_value()) << "i " << i;
    } else {
      ASSERT_TRUE(p.has_value()) << "i " << i;
    }
    const bool changed = p.has_value() && (!previous || p->scale != previous->scale);
    const bool expected_change = i == 10 || i % 200 == 0;
    EXPECT_EQ(changed, expected_change) << "i " << i << " seed " << seed;
    changes += changed;
    if (i % 200 == 0) {
      // The fit is the MME of this block alone.
      const Reference r = two_pass(block.begin(), block.end());
      cs::MmeOptions mme = o.mme;
      mme.initial_shape = previous->shape;
      const cs::MmeResult direct = cs::fit_weibull_mme(
          r.mean, r.variance, *std::min_element(block.begin(), block.end()), block.size(), mme);
      ASSERT_TRUE(direct.ok);
      EXPECT_NEAR(p->shape, direct.params.shape, 1e-8 * direct.params.shape) << "i " << i;
      EXPECT_NEAR(p->scale, direct.params.scale, 1e-8 * direct.params.scale) << "i " << i;
      block.clear();
    }
    previous = p;
  }
  EXPECT_EQ(changes, 6u);
}

TEST(OnlineWeibullFitter, SlidingWindowEqualsBatchFitOfWindow) {
  const std::uint64_t seed = 31;
  cs::OnlineWeibullOptions o;
  o.mode = cs::OnlineWeibullOptions::Mode::kSlidingWindow;
  o.window = 100;
  o.mme.min_shape = 0;
  cs::OnlineWeibullFitter fitter(o);
  cs::Rng rng(seed);
  const cs::WeibullParams truth{2.52, 350e-6, 0.5e-3};
  std::deque<double> window;
  // Long enough to pass the periodic re-accumulation of the window statistics.
  for (int i = 0; i < 8000; ++i) {
    double x = rng.weibull(truth);
    if (i % 500 == 499) x *= 100;
    if (!fitter.add(x)) continue;
    window.push_back(x);
    if (window.size() > o.window) window.pop_front();
    ASSERT_EQ(fitter.fit_samples(), window.size());
    if (i % 37 == 0 && window.size() >= o.min_samples) {
      const Reference r = two_pass(window.begin(), window.end());
      const double mn = *std::min_element(window.begin(), window.end());
      const cs::MmeResult direct =
          cs::fit_weibull_mme(r.mean, r.variance, mn, window.size(), o.mme);
      ASSERT_EQ(direct.ok, fitter.last_fit().ok) << "i " << i;
      if (!direct.ok) continue;
      const auto p = fitter.params();
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->shape, direct.params.shape, 1e-7 * direct.params.shape)
          << "i " << i << " seed " << seed;
      EXPECT_NEAR(p->scale, direct.params.scale, 1e-7 * direct.params.scale)
          << "i " << i << " seed " << seed;
      EXPECT_NEAR(p->location, direct.params.location, 1e-7 * direct.params.scale)
          << "i " << i << " seed " << seed;
    }
  }
  EXPECT_EQ(fitter.outliers(), 16u) << "seed " << seed;
}

TEST(OnlineWeibullFitter, SlidingWindowTracksScaleChange) {
  const std::uint64_t seed = 6502;
  cs::OnlineWeibullOptions o;
  o.mode = cs::OnlineWeibullOptions::Mode::kSlidingWindow;
  o.window = 2000;  // lambda sd ~3 % at n = 2000
  cs::OnlineWeibullFitter sliding(o);
  cs::OnlineWeibullFitter cumulative;
  cs::Rng rng(seed);
  const cs::WeibullParams before{2.52, 350e-6, 0.5e-3};
  const cs::WeibullParams after{2.52, 700e-6, 0.5e-3};
  for (int i = 0; i < 6000; ++i) {
    const double x = rng.weibull(before);
    sliding.add(x);
    cumulative.add(x);
  }
  ASSERT_TRUE(sliding.params().has_value());
  EXPECT_NEAR(sliding.params()->scale / before.scale, 1, 0.15) << "seed " << seed;
  for (int i = 0; i < 6000; ++i) {
    const double x = rng.weibull(after);
    sliding.add(x);
    cumulative.add(x);
  }
  EXPECT_NEAR(sliding.params()->scale / after.scale, 1, 0.15)
      << "seed " << seed << " outliers " << sliding.outliers();
  // The cumulative fit lags: its scale sits well below the new one.
  EXPECT_LT(cumulative.params()->scale, 0.85 * after.scale) << "seed " << seed;
}
