#include "chronoscan/sync/error_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace chronoscan::sync {

namespace {

void require_window(std::size_t n, double period_s) {
  if (n < 2) throw std::invalid_argument("error model: need N >= 2 samples");
  if (!std::isfinite(period_s) || !(period_s > 0)) {
    throw std::invalid_argument("error model: period must be finite and > 0");
  }
}

void require_params(const WeibullParams& p) {
  const std::string problem = p.validate();
  if (!problem.empty()) throw std::invalid_argument("error model: WeibullParams: " + problem);
}

void require_confidence(double c) {
  if (!(c > 0 && c < 1)) throw std::invalid_argument("error model: confidence must be in (0, 1)");
}

void require_target(double eps) {
  if (!std::isfinite(eps) || !(eps > 0)) {
    throw std::invalid_argument("error model: target skew error must be finite and > 0");
  }
}

// -ln(1 - c), accurate for c near 0 as well.
double neg_log_complement(double c) { return -std::log1p(-c); }

// The bracket term of Eqs. (7.60) and (7.61): [-(k + 1) (2 lambda / (eps T))^k ln(1 -
// c)]^(1/(k+1)).
double required_samples_bracket(double eps, double period_s, const WeibullParams& p, double c) {
  const double k = p.shape;
  const double inner =
      (k + 1) * std::pow(2 * p.scale / (eps * period_s), k) * neg_log_complement(c);
  return std::pow(inner, 1 / (k + 1));
}

}  // namespace

double psi(std::size_t n, double period_s, double shape) {
  require_window(n, period_s);
  if (!std::isfinite(shape) || !(shape > 0)) {
    throw std::invalid_argument("psi: shape must be finite and > 0");
  }
  const double nm1 = static_cast<double>(n - 1);
  return 2 / (period_s * nm1) * std::pow((shape + 1) / nm1, 1 / shape);  // Eq. (7.52)
}

double maxsep_expected_skew_error(std::size_t n, double period_s, const WeibullParams& p) {
  require_params(p);
  // Eq. (7.56): the anchored slope error is Weibull(psi lambda, k), Eq. (7.53).
  return psi(n, period_s, p.shape) * p.scale * std::tgamma(1 + 1 / p.shape);
}

double maxsep_skew_error_stddev(std::size_t n, double period_s, const WeibullParams& p) {
  require_params(p);
  const double g1 = std::tgamma(1 + 1 / p.shape);
  const double g2 = std::tgamma(1 + 2 / p.shape);
  return psi(n, period_s, p.shape) * p.scale * std::sqrt(g2 - g1 * g1);  // Eq. (7.57)
}

double moon_expected_skew_error(std::size_t n, double period_s, const WeibullParams& p) {
  return std::pow(2.0, 1 / p.shape) * maxsep_expected_skew_error(n, period_s, p);  // Eq. (7.58)
}

double moon_skew_error_stddev(std::size_t n, double period_s, const WeibullParams& p) {
  return std::pow(2.0, 1 / p.shape) * maxsep_skew_error_stddev(n, period_s, p);  // Eq. (7.59)
}

double maxsep_skew_error_bound(std::size_t n, double period_s, const WeibullParams& p,
                               double confidence) {
  require_params(p);
  require_confidence(confidence);
  // Eq. (7.52) with P(eps > phi) = 1 - c, solved for phi.
  return psi(n, period_s, p.shape) * p.scale *
         std::pow(neg_log_complement(confidence), 1 / p.shape);
}

double maxsep_skew_error_bound_two_sided(std::size_t n, double period_s, const WeibullParams& p,
                                         double confidence) {
  require_params(p);
  require_confidence(confidence);
  // 4 exp(-(phi / (psi lambda))^k / 2) = 1 - c.
  return psi(n, period_s, p.shape) * p.scale *
         std::pow(2 * std::log(4 / (1 - confidence)), 1 / p.shape);
}

double required_samples_maxsep(double target_skew_error, double period_s, const WeibullParams& p,
                               double confidence) {
  require_params(p);
  require_confidence(confidence);
  require_target(target_skew_error);
  require_window(2, period_s);
  return required_samples_bracket(target_skew_error, period_s, p, confidence) + 1;  // Eq. (7.60)
}

double required_samples_moon(double target_skew_error, double period_s, const WeibullParams& p,
                             double confidence) {
  require_params(p);
  require_confidence(confidence);
  require_target(target_skew_error);
  require_window(2, period_s);
  return std::pow(2.0, 1 / (p.shape + 1)) *
             required_samples_bracket(target_skew_error, period_s, p, confidence) +
         1;  // Eq. (7.61)
}

double min_detectable_skew_error(std::size_t n, double period_s, const WeibullParams& p,
                                 double confidence) {
  require_window(n, period_s);
  require_params(p);
  require_confidence(confidence);
  const double k = p.shape;
  // Eq. (7.60) solved for eps with N in place of N - 1 (the Table 8.1 convention):
  //   eps = (2 lambda / T) [-(k + 1) ln(1 - c) / N^(k+1)]^(1/k).
  // Computed as a product of powers so that N^(k+1) cannot overflow.
  const double nd = static_cast<double>(n);
  return 2 * p.scale / period_s * std::pow((k + 1) * neg_log_complement(confidence), 1 / k) *
         std::pow(nd, -(k + 1) / k);
}

double separation_error(double beta1_s, double beta2_s, double min_delay_s) {
  if (!std::isfinite(beta1_s) || !std::isfinite(beta2_s) || !std::isfinite(min_delay_s)) {
    throw std::invalid_argument("separation_error: arguments must be finite");
  }
  const double sep = (beta1_s - beta2_s) - 2 * min_delay_s;  // Eq. (7.62), eps_sep
  return sep > 0 ? sep : 0.0;
}

double offset_error_bound(double slope_bound, double window_span_s, double separation_error_s) {
  if (!std::isfinite(slope_bound) || !(slope_bound >= 0)) {
    throw std::invalid_argument("offset_error_bound: slope bound must be finite and >= 0");
  }
  if (!std::isfinite(window_span_s) || !(window_span_s >= 0)) {
    throw std::invalid_argument("offset_error_bound: window span must be finite and >= 0");
  }
  if (!std::isfinite(separation_error_s)) {
    throw std::invalid_argument("offset_error_bound: separation error must be finite");
  }
  const double sep = separation_error_s > 0 ? separation_error_s : 0.0;
  return slope_bound * window_span_s + sep / 2;  // Eq. (7.62), eps T N + eps_sep / 2
}

}  // namespace chronoscan::sync
