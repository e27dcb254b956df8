#include "chronoscan/sync/weibull.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::sync {

namespace {

void require_valid(const WeibullParams& p) {
  const std::string problem = p.validate();
  if (!problem.empty()) throw std::invalid_argument("WeibullParams: " + problem);
}

std::uint64_t splitmix64(std::uint64_t& state) {
  state += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

std::string WeibullParams::validate() const {
  if (!std::isfinite(shape) || !(shape > 0)) return "shape must be finite and > 0";
  if (!std::isfinite(scale) || !(scale > 0)) return "scale must be finite and > 0";
  if (!std::isfinite(location)) return "location must be finite";
  return {};
}

double weibull_pdf(double x, const WeibullParams& p) {
  require_valid(p);
  if (!std::isfinite(x)) throw std::invalid_argument("weibull_pdf: x must be finite");
  const double z = (x - p.location) / p.scale;
  if (z < 0) return 0.0;
  if (z == 0) {
    if (p.shape < 1) return std::numeric_limits<double>::infinity();
    return p.shape == 1 ? 1.0 / p.scale : 0.0;
  }
  // Eq. (8.3): (k / lambda) z^(k-1) exp(-z^k).
  const double zk = std::pow(z, p.shape);
  return p.shape / p.scale * (zk / z) * std::exp(-zk);
}

double weibull_cdf(double x, const WeibullParams& p) {
  require_valid(p);
  if (std::isnan(x)) throw std::invalid_argument("weibull_cdf: x is NaN");
  const double z = (x - p.location) / p.scale;
  if (!(z > 0)) return 0.0;
  // Eq. (7.40): 1 - exp(-z^k), with expm1 for accuracy in the lower tail.
  return -std::expm1(-std::pow(z, p.shape));
}

double weibull_quantile(double u, const WeibullParams& p) {
  require_valid(p);
  if (!(u >= 0 && u <= 1)) throw std::invalid_argument("weibull_quantile: u must be in [0, 1]");
  if (u == 1) return std::numeric_limits<double>::infinity();
  if (u == 0) return p.location;
  return p.location + p.scale * std::pow(-std::log1p(-u), 1.0 / p.shape);
}

double weibull_mean(const WeibullParams& p) {
  require_valid(p);
  return p.location + p.scale * std::tgamma(1.0 + 1.0 / p.shape);  // Eq. (7.54)
}

double weibull_variance(const WeibullParams& p) {
  require_valid(p);
  const double g1 = std::tgamma(1.0 + 1.0 / p.shape);
  const double g2 = std::tgamma(1.0 + 2.0 / p.shape);
  return p.scale * p.scale * (g2 - g1 * g1);  // Eq. (7.55)
}

double digamma(double x) {
  if (!std::isfinite(x) || !(x > 0)) {
    throw std::invalid_argument("digamma: x must be finite and > 0");
  }
  // psi(x) = psi(x + n) - sum_{j<n} 1/(x + j): lift the argument to where the asymptotic
  // series converges to full double precision.
  double shift = 0.0;
  while (x < 10.0) {
    shift += 1.0 / x;
    x += 1.0;
  }
  // psi(x) ~ ln x - 1/(2x) - sum_n B_2n / (2n x^2n), Bernoulli numbers B_2 .. B_14.
  const double r = 1.0 / (x * x);
  const double series =
      r * (1.0 / 12 -
           r * (1.0 / 120 -
                r * (1.0 / 252 -
                     r * (1.0 / 240 - r * (1.0 / 132 - r * (691.0 / 32760 - r * (1.0 / 12)))))));
  return std::log(x) - 0.5 / x - series - shift;
}

Rng::Rng(std::uint64_t seed) {
  std::uint64_t state = seed;
  for (auto& word : s_) word = splitmix64(state);
}

std::uint64_t Rng::next_u64() {
  // xoshiro256++.
  const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() {
  // j + 0.5 needs 53 significant bits, so it and the scaling by 2^-52 are exact.
  const double j = static_cast<double>(next_u64() >> 12);
  return (j + 0.5) * 0x1.0p-52;
}

double Rng::normal() {
  if (has_cached_normal_) {
    has_cached_normal_ = false;
    return cached_normal_;
  }
  const double u1 = uniform();
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double theta = 6.283185307179586477 * u2;
  cached_normal_ = r * std::sin(theta);
  has_cached_normal_ = true;
  return r * std::cos(theta);
}

double Rng::weibull(const WeibullParams& p) { return weibull_quantile(uniform(), p); }

}  // namespace chronoscan::sync
