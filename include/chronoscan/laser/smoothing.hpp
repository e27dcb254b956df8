// Smooth functions of time through noisy, weighted samples (thesis sec. 4.1.3: roll, pitch
// and yaw-slip corrections from discrete sub-cloud estimates, fig. 4.6): the thesis's
// least-squares polynomial of degree 4, or a penalised cubic spline (P-spline: cubic
// B-splines on equally spaced knots with a second-difference penalty, its weight chosen by
// generalised cross-validation) that can follow oscillations a degree-4 polynomial cannot.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::laser {

enum class SmoothingMethod { kPolynomial, kSpline };

/// "polynomial" / "spline".
const char* smoothing_method_name(SmoothingMethod method);
std::optional<SmoothingMethod> parse_smoothing_method(std::string_view name);

struct SmoothingOptions {
  SmoothingMethod method = SmoothingMethod::kSpline;
  int degree = 4;               ///< polynomial degree (thesis: 4)
  double knot_spacing_s = 1.5;  ///< spline knot spacing, s
  /// Spline penalty weight; < 0 = by GCV. The spline minimises sum w (y - s(t))^2 +
  /// lambda sum (second differences of its coefficients)^2.
  double lambda = -1;
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// A fitted series: value and derivative at any time (extrapolated flat -- the end values --
/// outside the samples' span).
class SmoothSeries {
 public:
  double operator()(double t_s) const;
  double derivative(double t_s) const;
  double t_min() const { return t_min_; }
  double t_max() const { return t_max_; }
  double lambda() const { return lambda_; }  ///< the spline's chosen penalty (0 for polynomial)

  // Filled by smooth_series(): the basis' coefficients (polynomial: Legendre P_0..P_degree
  // of (2t - t_min - t_max) / (t_max - t_min); spline: uniform cubic B-splines on knots_
  // knots from t_min to t_max, knot_spacing_ apart (<= knot_spacing_s), knots_ + 2 of them).
  SmoothingMethod method = SmoothingMethod::kSpline;
  std::vector<double> coefficients;
  double t_min_ = 0, t_max_ = 0, knot_spacing_ = 1, lambda_ = 0;
  int knots_ = 0;
};

/// Weighted fit through (t[i], y[i]) with weights w[i] >= 0 (empty w = all 1). Fewer
/// effective samples than the basis needs lower the degree (polynomial) or add penalty
/// (spline); no samples (or all weights 0) give the zero function. Throws
/// std::invalid_argument for bad options or mismatched sizes.
SmoothSeries smooth_series(const std::vector<double>& t_s, const std::vector<double>& y,
                           const std::vector<double>& w, const SmoothingOptions& options);

}  // namespace chronoscan::laser
