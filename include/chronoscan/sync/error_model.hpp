// Closed-form error model of the MaxSep and Moon skew estimators (sec. 7.5) for one-way
// excess delays w drawn from a Weibull distribution (shape k, scale lambda; the location
// is ignored here: the minimum delay delta is handled by the estimators themselves).
//
// Notation: N exchanges in a window, sampled every T seconds (window span about T N),
// confidence c in (0, 1). Slope (skew) errors are dimensionless (1e-6 = 1 PPM).
//
// All functions throw std::invalid_argument on a violated precondition: N < 2, T not
// finite and > 0, c not in (0, 1), invalid WeibullParams, or a non-finite / non-positive
// error target.
//
// Caveat. Eqs. (7.32)-(7.35) give the probability that *both* anchored lines of Fig. 7.10
// are steeper than alpha + phi, i.e. the survival function of min(a1, a2) - alpha, and
// the closed form (7.51)/(7.52) is a close upper bound on that product (the tests check
// both by simulation). Theorem 7.4.7, however, bounds the MaxSep slope by the *steeper*
// line, max(a1, a2), which exceeds the c = 0.95 value of maxsep_skew_error_bound about a
// third of the time (30-38 % for N = 20-200, k = 2.52). The formulas here are the thesis's,
// reproduced as printed; whether they bound the real MaxSep estimator is a question for a
// simulation of that estimator. All bounds are one-sided (eps > phi); a bound on |eps| has twice
// the tail probability.
#pragma once

#include <cstddef>

#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

/// Eq. (7.52): psi = 2 / (T (N - 1)) * ((k + 1) / (N - 1))^(1/k), in 1/seconds, so that
/// the anchored slope error is approximately Weibull with scale psi * lambda and shape k.
double psi(std::size_t n, double period_s, double shape);

/// Eq. (7.56): the bound psi lambda Gamma(1 + 1/k) on the expected MaxSep slope error.
double maxsep_expected_skew_error(std::size_t n, double period_s, const WeibullParams& p);

/// Square root of Eq. (7.57): psi lambda sqrt(Gamma(1 + 2/k) - Gamma(1 + 1/k)^2).
double maxsep_skew_error_stddev(std::size_t n, double period_s, const WeibullParams& p);

/// Eq. (7.58): 2^(1/k) times maxsep_expected_skew_error.
double moon_expected_skew_error(std::size_t n, double period_s, const WeibullParams& p);

/// Square root of Eq. (7.59): 2^(1/k) times maxsep_skew_error_stddev.
double moon_skew_error_stddev(std::size_t n, double period_s, const WeibullParams& p);

/// The c-quantile of the slope-error distribution of Eq. (7.52):
///   phi = psi lambda (-ln(1 - c))^(1/k),
/// i.e. the MaxSep slope error is (by the thesis's bound) below phi with confidence c.
/// The exact inverse of required_samples_maxsep (both use the N - 1 of Eq. 7.52).
double maxsep_skew_error_bound(std::size_t n, double period_s, const WeibullParams& p,
                               double confidence);

/// A two-sided bound on |eps| that Theorem 7.4.7 does support: the MaxSep slope lies
/// between the anchored lines of the two mirror problems, each steeper (or shallower)
/// than alpha + phi with the Moon-type probability prod(1 - F(phi T i)) ~ exp(-(phi /
/// (psi lambda))^k / 2), so by the union bound over two lines and two signs
///   P(|eps| > phi) <= 4 exp(-(phi / (psi lambda))^k / 2) = 1 - c,
///   phi = psi lambda (2 ln(4 / (1 - c)))^(1/k).
/// With the same sum approximation as Eq. (7.51). About 1.4-1.5x maxsep_skew_error_bound
/// for k = 2.5; this is what the estimators report as their bound.
double maxsep_skew_error_bound_two_sided(std::size_t n, double period_s, const WeibullParams& p,
                                         double confidence);

/// Eq. (7.60) as printed: the number of samples for MaxSep slope error <= target with
/// confidence c,
///   N >= [-(k + 1) (2 lambda / (eps T))^k ln(1 - c)]^(1/(k+1)) + 1.
/// Returned unrounded (callers take the ceiling).
double required_samples_maxsep(double target_skew_error, double period_s, const WeibullParams& p,
                               double confidence);

/// Eq. (7.61): as required_samples_maxsep with the bracket term scaled by 2^(1/(k+1)).
double required_samples_moon(double target_skew_error, double period_s, const WeibullParams& p,
                             double confidence);

/// The minimum slope error a window of N samples can detect with confidence c, in the
/// convention of Table 8.1 (bank-of-estimators windows, sec. 8.2.3):
///   eps = (2 lambda / T) [-(k + 1) ln(1 - c) / N^(k+1)]^(1/k),
/// which is Eq. (7.60) solved for eps with N in place of N - 1. This is the convention
/// that reproduces the thesis's Table 8.1: at c = 0.95 the first seven rows are within
/// 0.75 % of the printed values (0.47 % low for N = 20 .. 160) and the last three, printed
/// to two decimals, round to them; successive doublings of N differ by exactly
/// 2^((k+1)/k), as in the table. It is smaller than maxsep_skew_error_bound (Eq. 7.60 as
/// printed, solved for eps) by the factor (N / (N - 1))^((k+1)/k): 7.4 % at N = 20,
/// 0.4 % at N = 320.
double min_detectable_skew_error(std::size_t n, double period_s, const WeibullParams& p,
                                 double confidence);

/// The separation error eps_sep = (beta1_hat - beta2_hat) - 2 delta of Eq. (7.62), in
/// seconds, clamped at >= 0: beta1_hat, beta2_hat are the intercepts of the upper and
/// lower lines of maximum separation and delta the minimum one-way delay.
double separation_error(double beta1_s, double beta2_s, double min_delay_s);

/// Eq. (7.62): the bound eps T N + eps_sep / 2 on the magnitude of the offset error, for a
/// slope-error bound eps >= 0 (e.g. maxsep_skew_error_bound), window span T N in seconds
/// and separation error eps_sep in seconds (negative values are clamped to 0). Seconds.
double offset_error_bound(double slope_bound, double window_span_s, double separation_error_s);

}  // namespace chronoscan::sync
