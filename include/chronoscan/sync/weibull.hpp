// The Weibull distribution of network packet delays (sec. 7.5.1, sec. 8.1, appendix F),
// the digamma function it needs, and a small portable random source for simulations.
//
// The three-parameter form (Eq. 8.3 / F.1) is
//   p(t; lambda, k, rho) = (k / lambda) ((t - rho) / lambda)^(k-1) exp(-((t - rho) / lambda)^k)
// for t >= rho and 0 below; rho = 0 gives the two-parameter form of Eq. (7.39).
#pragma once

#include <cstdint>
#include <string>

namespace chronoscan::sync {

/// Parameters of a (three-parameter) Weibull distribution. The defaults are those of
/// Table 8.1 (k = 2.52, lambda = 0.00035 s).
struct WeibullParams {
  double shape = 2.52;    ///< k, dimensionless, > 0
  double scale = 350e-6;  ///< lambda, seconds, > 0
  double location = 0.0;  ///< rho, seconds (0: the two-parameter form, Eq. 7.39)

  /// Empty when valid; otherwise a description of the first problem found.
  std::string validate() const;
};

/// Probability density at x (Eq. 8.3 / F.1). At x == location the density is 0 for
/// k > 1, 1 / lambda for k == 1 and +infinity for k < 1.
/// Throws std::invalid_argument for invalid params or non-finite x.
double weibull_pdf(double x, const WeibullParams& p);

/// P(X <= x) = 1 - exp(-((x - rho) / lambda)^k) for x > rho, else 0 (Eq. 7.40).
/// Throws std::invalid_argument for invalid params or NaN x.
double weibull_cdf(double x, const WeibullParams& p);

/// The inverse of weibull_cdf: rho + lambda (-ln(1 - u))^(1/k), for u in [0, 1]
/// (u == 1 gives +infinity). Throws std::invalid_argument outside [0, 1] or for invalid params.
double weibull_quantile(double u, const WeibullParams& p);

/// rho + lambda Gamma(1 + 1/k) (Eq. 7.54, shifted by the location).
double weibull_mean(const WeibullParams& p);

/// lambda^2 [Gamma(1 + 2/k) - Gamma(1 + 1/k)^2] (Eq. 7.55; independent of the location).
double weibull_variance(const WeibullParams& p);

/// The digamma function psi(x) = Gamma'(x) / Gamma(x) for finite x > 0: the recurrence
/// psi(x) = psi(x + 1) - 1/x lifts x to >= 10, then the asymptotic (Stirling) series is
/// summed. Relative error a few 1e-15 away from the root near x = 1.4616, absolute error
/// ~1e-15 near it. Throws std::invalid_argument for x <= 0 or non-finite x.
double digamma(double x);

/// A small deterministic pseudo-random source for simulations and tests: xoshiro256++
/// (Blackman and Vigna), its 256-bit state filled from the 64-bit seed by splitmix64.
///
/// Portability: next_u64() and uniform() are pure integer and exactly-rounded IEEE
/// arithmetic, so their sequences are bit-identical on every platform and compiler.
/// normal() and weibull() use the same algorithms everywhere and no standard-library
/// distribution (whose algorithms differ between implementations). Each consumes a fixed
/// number of uniforms (weibull(): one; normal(): two per pair of deviates), so the stream
/// stays aligned across platforms; the deviates themselves go through std::log, std::sqrt,
/// std::cos, std::sin, std::pow, so a libm that differs in the last unit of those functions
/// can change the last bits of a deviate, never which uniforms it came from.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);

  /// The next 64 uniformly distributed bits.
  std::uint64_t next_u64();
  /// Uniform on the open interval (0, 1): (j + 0.5) / 2^52 for a uniform 52-bit j
  /// (computed exactly), so never 0 or 1; the smallest value is 2^-53.
  double uniform();
  /// Standard normal deviate (Box-Muller on two uniforms; the second of each pair is
  /// cached and returned by the next call).
  double normal();
  /// A Weibull deviate by inversion: weibull_quantile(uniform(), p). p must be valid.
  double weibull(const WeibullParams& p);

 private:
  std::uint64_t s_[4];
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

}  // namespace chronoscan::sync
