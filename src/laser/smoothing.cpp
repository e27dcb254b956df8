// Smoothing the per-sub-cloud corrections over time (thesis sec. 4.1.3, fig. 4.6): the
// thesis's weighted least-squares polynomial (Legendre basis on time mapped to [-1, 1],
// solved by QR), or a P-spline (cubic B-splines on uniform knots, second-difference penalty,
// its weight by generalised cross-validation), solved by dense LDLT.
#include "chronoscan/laser/smoothing.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::laser {

const char* smoothing_method_name(SmoothingMethod method) {
  return method == SmoothingMethod::kPolynomial ? "polynomial" : "spline";
}

std::optional<SmoothingMethod> parse_smoothing_method(std::string_view name) {
  if (name == "polynomial") return SmoothingMethod::kPolynomial;
  if (name == "spline") return SmoothingMethod::kSpline;
  return std::nullopt;
}

std::string SmoothingOptions::validate() const {
  if (method != SmoothingMethod::kPolynomial && method != SmoothingMethod::kSpline) {
    return "SmoothingOptions.method is not a known method";
  }
  if (degree < 0 || degree > 12) return "SmoothingOptions.degree must be in [0, 12]";
  if (!std::isfinite(knot_spacing_s) || !(knot_spacing_s > 0)) {
    return "SmoothingOptions.knot_spacing_s must be finite and > 0";
  }
  if (std::isnan(lambda) || lambda == std::numeric_limits<double>::infinity()) {
    return "SmoothingOptions.lambda must be finite (< 0 = by GCV)";
  }
  return {};
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Legendre polynomials P_0..P_n at u and their derivatives d/du (Bonnet's recurrence).
void legendre(int n, double u, VectorXd& p, VectorXd& dp) {
  p.resize(n + 1);
  dp.resize(n + 1);
  p(0) = 1;
  dp(0) = 0;
  if (n >= 1) p(1) = u, dp(1) = 1;
  for (int k = 1; k < n; ++k) {
    p(k + 1) = ((2 * k + 1) * u * p(k) - k * p(k - 1)) / (k + 1);
    dp(k + 1) = dp(k - 1) + (2 * k + 1) * p(k);
  }
}

// The uniform cubic B-splines' four non-zero values (or derivatives, per unit u) at u in [0, 1].
Eigen::Vector4d bspline(double u, bool derivative) {
  const double v = 1 - u;
  if (derivative) return {-v * v / 2, 1.5 * u * u - 2 * u, -1.5 * u * u + u + 0.5, u * u / 2};
  return {v * v * v / 6, (3 * u * u * u - 6 * u * u + 4) / 6,
          (-3 * u * u * u + 3 * u * u + 3 * u + 1) / 6, u * u * u / 6};
}

// The samples that count (weight > 0), checked.
struct Samples {
  std::vector<double> t, y, w;
  std::size_t distinct_times = 0;
  double t_min = 0, t_max = 0;
};

Samples usable_samples(const std::vector<double>& t, const std::vector<double>& y,
                       const std::vector<double>& w) {
  if (t.size() != y.size() || (!w.empty() && w.size() != t.size())) {
    throw std::invalid_argument("smooth_series: t_s, y and w (unless empty) must have one size");
  }
  Samples s;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    if (!std::isfinite(wi) || wi < 0) {
      throw std::invalid_argument("smooth_series: w[" + std::to_string(i) + "] must be >= 0");
    }
    if (wi == 0) continue;
    if (!std::isfinite(t[i]) || !std::isfinite(y[i])) {
      throw std::invalid_argument("smooth_series: sample " + std::to_string(i) +
                                  " with weight > 0 is not finite");
    }
    s.t.push_back(t[i]), s.y.push_back(y[i]), s.w.push_back(wi);
  }
  if (s.t.empty()) return s;
  std::vector<double> sorted = s.t;
  std::sort(sorted.begin(), sorted.end());
  s.distinct_times =
      static_cast<std::size_t>(std::unique(sorted.begin(), sorted.end()) - sorted.begin());
  s.t_min = sorted.front();
  s.t_max = sorted.back();
  return s;
}

double unit_time(const SmoothSeries& f, double t) {
  const double span = f.t_max_ - f.t_min_;
  return span > 0 ? (2 * t - f.t_min_ - f.t_max_) / span : 0.0;
}

void fit_polynomial(const Samples& s, int degree, SmoothSeries& f) {
  const int n = std::min<int>(degree, static_cast<int>(s.distinct_times) - 1);
  MatrixXd a(s.t.size(), n + 1);
  VectorXd b(s.t.size()), p, dp;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    const double sw = std::sqrt(s.w[i]);
    legendre(n, unit_time(f, s.t[i]), p, dp);
    a.row(static_cast<Eigen::Index>(i)) = sw * p.transpose();
    b(static_cast<Eigen::Index>(i)) = sw * s.y[i];
  }
  const VectorXd c = a.colPivHouseholderQr().solve(b);
  f.coefficients.assign(c.data(), c.data() + c.size());
}

// The P-spline's normal equations, (B^T W B + lambda D^T D) c = B^T W y.
struct SplineSystem {
  MatrixXd basis;  ///< B, samples x coefficients
  MatrixXd btwb, penalty;
  VectorXd btwy, y, w;
  double scale = 1;  ///< trace(B^T W B) / trace(D^T D): lambda's natural unit
};

SplineSystem spline_system(const Samples& s, const SmoothSeries& f) {
  const int k = f.knots_ + 2;
  SplineSystem sys;
  sys.basis = MatrixXd::Zero(static_cast<Eigen::Index>(s.t.size()), k);
  sys.y = Eigen::Map<const VectorXd>(s.y.data(), static_cast<Eigen::Index>(s.y.size()));
  sys.w = Eigen::Map<const VectorXd>(s.w.data(), static_cast<Eigen::Index>(s.w.size()));
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    const double x = (s.t[i] - f.t_min_) / f.knot_spacing_;
    const int j = std::clamp(static_cast<int>(std::floor(x)), 0, f.knots_ - 2);
    sys.basis.block<1, 4>(static_cast<Eigen::Index>(i), j) = bspline(x - j, false).transpose();
  }
  sys.btwb = sys.basis.transpose() * sys.w.asDiagonal() * sys.basis;
  sys.btwy = sys.basis.transpose() * sys.w.asDiagonal() * sys.y;
  MatrixXd d = MatrixXd::Zero(k - 2, k);
  for (int r = 0; r < k - 2; ++r) d(r, r) = 1, d(r, r + 1) = -2, d(r, r + 2) = 1;
  sys.penalty = d.transpose() * d;
  sys.scale = sys.btwb.trace() / sys.penalty.trace();
  return sys;
}

// Generalised cross-validation: n RSS_w / (n - trace H)^2 (+inf when trace H ~ n).
double gcv(const SplineSystem& sys, double lambda, VectorXd* c_out) {
  const Eigen::LDLT<MatrixXd> ldlt(sys.btwb + lambda * sys.penalty);
  const VectorXd c = ldlt.solve(sys.btwy);
  if (c_out) *c_out = c;
  const double n = static_cast<double>(sys.y.size());
  const double rss = (sys.w.array() * (sys.y - sys.basis * c).array().square()).sum();
  const double dof = n - ldlt.solve(sys.btwb).trace();
  const double score = dof > 1e-9 ? n * rss / (dof * dof) : std::numeric_limits<double>::infinity();
  return std::isfinite(score) ? score : std::numeric_limits<double>::infinity();
}

// lambda = options' (>= a floor that keeps the system non-singular), or GCV's choice over
// 1e-8 .. 1e6 times the natural unit, 4 per decade (the largest when none is finite).
double choose_lambda(const SplineSystem& sys, double requested) {
  const double floor = 1e-10 * sys.scale;
  if (requested >= 0) return std::max(requested, floor);
  double best = 1e6 * sys.scale, best_score = std::numeric_limits<double>::infinity();
  for (int e = -32; e <= 24; ++e) {
    const double lambda = sys.scale * std::pow(10.0, e / 4.0);
    const double score = gcv(sys, lambda, nullptr);
    if (score < best_score) best_score = score, best = lambda;
  }
  return best;
}

void fit_spline(const Samples& s, const SmoothingOptions& options, SmoothSeries& f) {
  const double span = f.t_max_ - f.t_min_;
  const int intervals =
      std::max(1, static_cast<int>(std::ceil(span / options.knot_spacing_s - 1e-9)));
  f.knots_ = intervals + 1;
  f.knot_spacing_ = span > 0 ? span / intervals : options.knot_spacing_s;
  if (s.distinct_times < 2) {  // a constant: the B-splines sum to one
    double sw = 0, swy = 0;
    for (std::size_t i = 0; i < s.t.size(); ++i) sw += s.w[i], swy += s.w[i] * s.y[i];
    f.coefficients.assign(static_cast<std::size_t>(f.knots_ + 2), swy / sw);
    return;
  }
  const SplineSystem sys = spline_system(s, f);
  f.lambda_ = choose_lambda(sys, options.lambda);
  VectorXd c;
  gcv(sys, f.lambda_, &c);
  f.coefficients.assign(c.data(), c.data() + c.size());
}

}  // namespace

SmoothSeries smooth_series(const std::vector<double>& t_s, const std::vector<double>& y,
                           const std::vector<double>& w, const SmoothingOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  const Samples s = usable_samples(t_s, y, w);
  SmoothSeries f;
  f.method = options.method;
  f.knot_spacing_ = options.knot_spacing_s;
  if (s.t.empty()) return f;  // the zero function
  f.t_min_ = s.t_min;
  f.t_max_ = s.t_max;
  if (options.method == SmoothingMethod::kPolynomial) {
    fit_polynomial(s, options.degree, f);
  } else {
    fit_spline(s, options, f);
  }
  return f;
}

namespace {

double evaluate(const SmoothSeries& f, double t, bool derivative) {
  if (f.coefficients.empty()) return 0;
  if (derivative && (t < f.t_min_ || t > f.t_max_)) return 0;  // flat outside
  t = std::clamp(t, f.t_min_, f.t_max_);
  if (f.method == SmoothingMethod::kPolynomial) {
    VectorXd p, dp;
    legendre(static_cast<int>(f.coefficients.size()) - 1, unit_time(f, t), p, dp);
    const Eigen::Map<const VectorXd> c(f.coefficients.data(), p.size());
    const double span = f.t_max_ - f.t_min_;
    if (!derivative) return c.dot(p);
    return span > 0 ? c.dot(dp) * 2 / span : 0.0;
  }
  if (f.knots_ < 2 || f.coefficients.size() != static_cast<std::size_t>(f.knots_) + 2) return 0;
  const double x = (t - f.t_min_) / f.knot_spacing_;
  const int j = std::clamp(static_cast<int>(std::floor(x)), 0, f.knots_ - 2);
  const Eigen::Vector4d b = bspline(x - j, derivative);
  const Eigen::Map<const Eigen::Vector4d> c(f.coefficients.data() + j);
  return derivative ? c.dot(b) / f.knot_spacing_ : c.dot(b);
}

}  // namespace

double SmoothSeries::operator()(double t_s) const { return evaluate(*this, t_s, false); }
double SmoothSeries::derivative(double t_s) const { return evaluate(*this, t_s, true); }

}  // namespace chronoscan::laser
