// Smoothing of the corrections over time (thesis sec. 4.1.3): exact reproduction of
// polynomials, derivatives against numerical differentiation, the sinusoid a degree-4
// polynomial cannot follow, weights, GCV, degenerate inputs and validate().
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/laser/smoothing.hpp"

namespace cl = chronoscan::laser;

namespace {

using Vec = std::vector<double>;

double poly(const Vec& c, double t) {
  double v = 0;
  for (std::size_t i = c.size(); i-- > 0;) v = v * t + c[i];
  return v;
}
double poly_derivative(const Vec& c, double t) {
  double v = 0;
  for (std::size_t i = c.size(); i-- > 1;) v = v * t + static_cast<double>(i) * c[i];
  return v;
}

cl::SmoothingOptions options(cl::SmoothingMethod method, double lambda = -1) {
  cl::SmoothingOptions o;
  o.method = method;
  o.lambda = lambda;
  return o;
}

// Uneven times over [3, 17] s and random weights in [0.5, 2].
void random_samples(std::mt19937& rng, std::size_t n, Vec& t, Vec& w) {
  std::uniform_real_distribution<double> jitter(-0.2, 0.2), weight(0.5, 2);
  t.clear(), w.clear();
  for (std::size_t i = 0; i < n; ++i) {
    t.push_back(3 + 14.0 * static_cast<double>(i) / static_cast<double>(n - 1) +
                (i > 0 && i + 1 < n ? jitter(rng) : 0));
    w.push_back(weight(rng));
  }
}

struct SineCase {
  Vec t, y, truth;
};

// sin at 0.1 Hz sampled every 0.6 s over 30 s, plus Gaussian noise of sigma.
SineCase sine_case(double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  SineCase c;
  for (int i = 0; i <= 50; ++i) {
    c.t.push_back(0.6 * i);
    c.truth.push_back(std::sin(2 * M_PI * 0.1 * c.t.back()));
    c.y.push_back(c.truth.back() + noise(rng));
  }
  return c;
}

double rms_error(const cl::SmoothSeries& f) {
  double s = 0;
  int n = 0;
  for (double t = 0; t <= 30; t += 0.05, ++n) s += std::pow(f(t) - std::sin(2 * M_PI * 0.1 * t), 2);
  return std::sqrt(s / n);
}

}  // namespace

TEST(Smoothing, MethodNamesRoundTrip) {
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    EXPECT_EQ(cl::parse_smoothing_method(cl::smoothing_method_name(m)), m);
  }
  EXPECT_STREQ(cl::smoothing_method_name(cl::SmoothingMethod::kPolynomial), "polynomial");
  EXPECT_FALSE(cl::parse_smoothing_method("Spline").has_value());
  EXPECT_FALSE(cl::parse_smoothing_method("").has_value());
}

TEST(Smoothing, PolynomialReproducesDegreeFourExactly) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 1);
    const Vec c = {g(rng), g(rng), 0.1 * g(rng), 0.01 * g(rng), 0.001 * g(rng)};
    Vec t, w, y;
    random_samples(rng, 12, t, w);
    for (const double ti : t) y.push_back(poly(c, ti));
    const auto f = cl::smooth_series(t, y, w, options(cl::SmoothingMethod::kPolynomial));
    EXPECT_EQ(f.coefficients.size(), 5u);
    EXPECT_EQ(f.lambda(), 0);
    for (double ti = 3; ti <= 17; ti += 0.25) {
      EXPECT_NEAR(f(ti), poly(c, ti), 1e-9 * (1 + std::abs(poly(c, ti))));
      EXPECT_NEAR(f.derivative(ti), poly_derivative(c, ti), 1e-8);
    }
  }
}

TEST(Smoothing, SplineWithoutPenaltyReproducesCubics) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, 1);
    const Vec c = {g(rng), g(rng), 0.1 * g(rng), 0.01 * g(rng)};
    Vec t, w, y;
    random_samples(rng, 40, t, w);
    for (const double ti : t) y.push_back(poly(c, ti));
    const auto f = cl::smooth_series(t, y, w, options(cl::SmoothingMethod::kSpline, 0));
    EXPECT_EQ(f.coefficients.size(), static_cast<std::size_t>(f.knots_ + 2));
    EXPECT_LE(f.knot_spacing_, 1.5);
    for (double ti = 3; ti <= 17; ti += 0.1) {
      EXPECT_NEAR(f(ti), poly(c, ti), 1e-6 * (1 + std::abs(poly(c, ti))));
      EXPECT_NEAR(f.derivative(ti), poly_derivative(c, ti), 1e-5);
    }
  }
}

TEST(Smoothing, DerivativeMatchesNumericalDifferentiation) {
  const SineCase s = sine_case(0.2, 3);
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    SCOPED_TRACE(cl::smoothing_method_name(m));
    const auto f = cl::smooth_series(s.t, s.y, {}, options(m));
    const double h = 1e-5;
    for (double t = 0.013; t < 30; t += 0.37) {
      EXPECT_NEAR(f.derivative(t), (f(t + h) - f(t - h)) / (2 * h), 1e-5);
    }
  }
}

TEST(Smoothing, SplineFollowsSinusoidPolynomialCannot) {
  // 0.1 Hz over 30 s is three periods: more than a degree-4 polynomial can bend.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SineCase s = sine_case(0.2, seed);
    const auto spline = cl::smooth_series(s.t, s.y, {}, options(cl::SmoothingMethod::kSpline));
    const auto poly4 = cl::smooth_series(s.t, s.y, {}, options(cl::SmoothingMethod::kPolynomial));
    const double e_spline = rms_error(spline), e_poly = rms_error(poly4);
    EXPECT_LT(e_spline, 0.15);  // noise 0.2 per sample
    EXPECT_GT(e_poly, 0.4);
    EXPECT_LT(e_spline, 0.25 * e_poly);
  }
}

TEST(Smoothing, ZeroWeightsIgnoreOutliers) {
  const SineCase s = sine_case(0.1, 8);
  Vec t = s.t, y = s.y, w(s.t.size(), 1.0);
  for (const double bad : {7.3, 15.1, 31.0}) {  // 31 s: beyond the span, too
    t.push_back(bad), y.push_back(50), w.push_back(0);
  }
  Vec y_finite = y, w_all(t.size(), 1.0);
  t.push_back(12), y.push_back(std::nan("")), w.push_back(0);  // not even finite
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    SCOPED_TRACE(cl::smoothing_method_name(m));
    const auto clean = cl::smooth_series(s.t, s.y, {}, options(m));
    const auto f = cl::smooth_series(t, y, w, options(m));
    EXPECT_EQ(f.t_max(), 30);
    ASSERT_EQ(f.coefficients.size(), clean.coefficients.size());
    for (std::size_t i = 0; i < f.coefficients.size(); ++i) {
      EXPECT_NEAR(f.coefficients[i], clean.coefficients[i], 1e-9);
    }
    // Weighted in, the outliers do move it.
    const auto moved = cl::smooth_series(Vec(t.begin(), t.end() - 1), y_finite, w_all, options(m));
    EXPECT_GT(std::abs(moved(7.3) - clean(7.3)), 0.5);
  }
}

TEST(Smoothing, EmptyOrWeightlessInputGivesZero) {
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    const auto empty = cl::smooth_series({}, {}, {}, options(m));
    const auto weightless = cl::smooth_series({1, 2, 3}, {4, 5, 6}, {0, 0, 0}, options(m));
    for (const auto* f : {&empty, &weightless}) {
      EXPECT_EQ((*f)(0), 0);
      EXPECT_EQ((*f)(2.5), 0);
      EXPECT_EQ(f->derivative(2.5), 0);
    }
  }
}

TEST(Smoothing, FewSamplesLowerTheModel) {
  const Vec t = {1, 2, 4}, y = {1, 4, 16};  // y = t^2 through three points
  const auto p = cl::smooth_series(t, y, {}, options(cl::SmoothingMethod::kPolynomial));
  EXPECT_EQ(p.coefficients.size(), 3u);  // degree 4 lowered to 2
  EXPECT_NEAR(p(3), 9, 1e-12);
  // Two samples: the spline's penalty leaves the line through them.
  const auto s2 = cl::smooth_series({0, 4}, {1, 3}, {}, options(cl::SmoothingMethod::kSpline));
  EXPECT_NEAR(s2(1), 1.5, 1e-6);
  EXPECT_NEAR(s2.derivative(2), 0.5, 1e-6);
  // One time (twice): the weighted mean, for both.
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    const auto c = cl::smooth_series({5, 5}, {1, 4}, {2, 1}, options(m));
    EXPECT_NEAR(c(5), 2, 1e-12);
    EXPECT_NEAR(c(-100), 2, 1e-12);
    EXPECT_EQ(c.derivative(5), 0);
  }
}

TEST(Smoothing, ExtrapolatesFlat) {
  const SineCase s = sine_case(0.05, 4);
  for (const auto m : {cl::SmoothingMethod::kPolynomial, cl::SmoothingMethod::kSpline}) {
    SCOPED_TRACE(cl::smoothing_method_name(m));
    const auto f = cl::smooth_series(s.t, s.y, {}, options(m));
    EXPECT_EQ(f.t_min(), 0);
    EXPECT_EQ(f.t_max(), 30);
    EXPECT_EQ(f(-3), f(0));
    EXPECT_EQ(f(45), f(30));
    EXPECT_EQ(f.derivative(-3), 0);
    EXPECT_EQ(f.derivative(30.5), 0);
    EXPECT_NE(f.derivative(29.9), 0);
  }
}

TEST(Smoothing, GcvPenalisesNoisierDataMore) {
  // GCV's choice varies between realisations (its curve is flat near the minimum): compare
  // the geometric means over seeds, and most seeds one by one.
  double log_quiet = 0, log_noisy = 0;
  int larger = 0;
  const auto o = options(cl::SmoothingMethod::kSpline);
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const SineCase quiet = sine_case(0.02, seed), noisy = sine_case(0.5, seed + 100);
    const double a = cl::smooth_series(quiet.t, quiet.y, {}, o).lambda();
    const double b = cl::smooth_series(noisy.t, noisy.y, {}, o).lambda();
    ASSERT_GT(a, 0);
    log_quiet += std::log10(a) / 10, log_noisy += std::log10(b) / 10;
    larger += b > a;
  }
  EXPECT_GT(log_noisy, log_quiet + 1) << log_quiet << " " << log_noisy;
  EXPECT_GE(larger, 8);
  // A fixed lambda is used as given.
  const SineCase s = sine_case(0.1, 1);
  EXPECT_EQ(cl::smooth_series(s.t, s.y, {}, options(cl::SmoothingMethod::kSpline, 2.5)).lambda(),
            2.5);
}

TEST(Smoothing, RejectsBadInput) {
  const auto o = options(cl::SmoothingMethod::kSpline);
  EXPECT_THROW(cl::smooth_series({1, 2}, {1}, {}, o), std::invalid_argument);
  EXPECT_THROW(cl::smooth_series({1, 2}, {1, 2}, {1}, o), std::invalid_argument);
  EXPECT_THROW(cl::smooth_series({1, 2}, {1, 2}, {1, -1}, o), std::invalid_argument);
  EXPECT_THROW(cl::smooth_series({1, 2}, {1, std::nan("")}, {}, o), std::invalid_argument);
  EXPECT_THROW(cl::smooth_series({1, 2}, {1, 2}, {1, std::nan("")}, o), std::invalid_argument);
}

TEST(Smoothing, ValidateNamesTheField) {
  EXPECT_EQ(cl::SmoothingOptions{}.validate(), "");
  const auto check = [](void (*set)(cl::SmoothingOptions&), const std::string& field) {
    cl::SmoothingOptions o;
    set(o);
    EXPECT_NE(o.validate().find(field), std::string::npos) << field;
    EXPECT_THROW(cl::smooth_series({}, {}, {}, o), std::invalid_argument) << field;
  };
  check([](cl::SmoothingOptions& o) { o.degree = -1; }, "degree");
  check([](cl::SmoothingOptions& o) { o.degree = 13; }, "degree");
  check([](cl::SmoothingOptions& o) { o.knot_spacing_s = 0; }, "knot_spacing_s");
  check([](cl::SmoothingOptions& o) { o.lambda = std::nan(""); }, "lambda");
  check([](cl::SmoothingOptions& o) { o.method = static_cast<cl::SmoothingMethod>(7); }, "method");
}
