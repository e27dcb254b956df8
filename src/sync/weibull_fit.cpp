#include "chronoscan/sync/weibull_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::sync {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Smallest shape the root search considers: Gamma(1 + 2/k) still fits a double with a
// wide margin (Gamma(41) ~ 8e47).
constexpr double kMinSearchShape = 0.05;

// Sliding mode rebuilds its running statistics from the ring after this many window
// lengths of removals, so that rounding in remove() cannot accumulate without limit.
constexpr std::size_t kRebuildEveryWindows = 64;

void require_finite(double x, const char* what) {
  if (!std::isfinite(x)) throw std::invalid_argument(std::string(what) + ": value must be finite");
}

enum class MmeStatus {
  kOk = 0,
  kZeroVariance,
  kMeanNotAboveMinimum,
  kShapeBelowBracket,
  kShapeAboveBracket,
  kNoConvergence,
};

const char* status_message(MmeStatus s) {
  switch (s) {
    case MmeStatus::kOk:
      return "";
    case MmeStatus::kZeroVariance:
      return "sample variance is zero";
    case MmeStatus::kMeanNotAboveMinimum:
      return "sample mean does not exceed the minimum";
    case MmeStatus::kShapeBelowBracket:
      return "W = s^2 / (mean - min)^2 too large: shape below the search bracket";
    case MmeStatus::kShapeAboveBracket:
      return "W = s^2 / (mean - min)^2 too small: shape above max_shape";
    case MmeStatus::kNoConvergence:
      return "shape iteration did not converge";
  }
  return "unknown status";
}

struct MmeCore {
  MmeStatus status = MmeStatus::kOk;
  WeibullParams params;
  int iterations = 0;
  bool clamped = false;
};

// The moment function of (F.2) without the "- W", and its derivative (F.5).
struct Moments {
  double g1;     // Gamma(1 + 1/k)
  double g2;     // Gamma(1 + 2/k)
  double value;  // (Gamma_2 - Gamma_1^2) / [(1 - n^(-1/k)) Gamma_1]^2
};

Moments moments(double k, double log_n) {
  Moments m;
  m.g1 = std::tgamma(1 + 1 / k);
  m.g2 = std::tgamma(1 + 2 / k);
  const double g = -std::expm1(-log_n / k);  // g(k) = 1 - n^(-1/k)
  const double a = m.g2 - m.g1 * m.g1;
  m.value = a / ((g * m.g1) * (g * m.g1));
  return m;
}

// Eq. (F.5): f'(k) = 2 / (k Gamma_1 g)^2 [psi_1 Gamma_1^2 - psi_2 Gamma_2
//                      + (Gamma_2 - Gamma_1^2) (psi_1 + (1 - g) ln(n) / g)].
double moments_derivative(double k, double log_n, const Moments& m) {
  const double g = -std::expm1(-log_n / k);
  const double psi1 = digamma(1 + 1 / k);
  const double psi2 = digamma(1 + 2 / k);
  const double a = m.g2 - m.g1 * m.g1;
  const double kgg = k * m.g1 * g;
  return 2 / (kgg * kgg) * (psi1 * m.g1 * m.g1 - psi2 * m.g2 + a * (psi1 + (1 - g) * log_n / g));
}

MmeCore mme_core(double mean, double variance, double minimum, std::size_t n,
                 const MmeOptions& options) {
  MmeCore out;
  if (!(variance > 0)) {
    out.status = MmeStatus::kZeroVariance;
    return out;
  }
  if (!(mean > minimum)) {
    out.status = MmeStatus::kMeanNotAboveMinimum;
    return out;
  }
  const double spread = mean - minimum;
  const double w = variance / (spread * spread);  // step 2 of appendix F
  const double log_n = std::log(static_cast<double>(n));
  auto f = [&](double k) { return moments(k, log_n).value - w; };  // Eq. (F.2)

  // f decreases in k; bracket the root in [lo, hi] with f(lo) > 0 > f(hi).
  double lo = std::max(options.min_shape, kMinSearchShape);
  double hi = options.max_shape;
  double k = 0;
  bool solved = false;
  const double f_lo = f(lo);
  if (f_lo <= 0) {
    if (f_lo < 0 && options.min_shape < kMinSearchShape) {
      out.status = MmeStatus::kShapeBelowBracket;
      return out;
    }
    k = lo;
    out.clamped = f_lo < 0;  // root below min_shape: use k = min_shape (sec. 8.1.2)
    solved = true;
  }
  if (!solved) {
    const double f_hi = f(hi);
    if (f_hi > 0) {
      out.status = MmeStatus::kShapeAboveBracket;
      return out;
    }
    if (f_hi == 0) {
      k = hi;
      solved = true;
    }
  }
  if (!solved) {
    // Safeguarded Newton-Raphson: take the Newton step when it stays inside the bracket
    // and shrinks fast enough, otherwise bisect. Always converges.
    k = std::clamp(options.initial_shape, lo, hi);
    double step = hi - lo;
    double step_before = step;
    for (int it = 1; it <= options.max_iterations; ++it) {
      out.iterations = it;
      const Moments m = moments(k, log_n);
      const double fk = m.value - w;
      if (fk == 0) {
        solved = true;
        break;
      }
      if (fk > 0) {
        lo = k;
      } else {
        hi = k;
      }
      const double dfk = moments_derivative(k, log_n, m);
      const double newton = k - fk / dfk;
      if (dfk < 0 && std::fabs(newton - k) <= options.tolerance * k) {
        k = std::clamp(newton, lo, hi);  // converged
        solved = true;
        break;
      }
      double next;
      if (dfk < 0 && newton > lo && newton < hi &&
          std::fabs(newton - k) <= 0.5 * std::fabs(step_before)) {
        next = newton;
      } else {
        next = 0.5 * (lo + hi);
      }
      step_before = step;
      step = next - k;
      k = next;
      if (std::fabs(step) <= options.tolerance * k || hi - lo <= options.tolerance * k) {
        solved = true;
        break;
      }
    }
    if (!solved) {
      out.status = MmeStatus::kNoConvergence;
      return out;
    }
  }

  const Moments m = moments(k, log_n);
  const double s = std::sqrt(variance);
  out.params.shape = k;
  out.params.scale = s / std::sqrt(m.g2 - m.g1 * m.g1);  // Eq. (F.3)
  out.params.location = mean - out.params.scale * m.g1;  // Eq. (F.4)
  out.status = MmeStatus::kOk;
  return out;
}

MmeResult to_result(const MmeCore& core) {
  MmeResult r;
  r.ok = core.status == MmeStatus::kOk;
  r.params = core.params;
  r.iterations = core.iterations;
  r.shape_clamped = core.clamped;
  r.message = status_message(core.status);
  return r;
}

}  // namespace

// ---- RunningStats -----------------------------------------------------------------------

void RunningStats::add(double x) {
  require_finite(x, "RunningStats::add");
  // Algorithm 8 (appendix G).
  ++n_;
  const double delta = x - mean_;
  mean_ += delta / static_cast<double>(n_);
  m2_ += delta * (x - mean_);
}

void RunningStats::remove(double x) {
  require_finite(x, "RunningStats::remove");
  if (n_ == 0) throw std::invalid_argument("RunningStats::remove: no samples");
  if (n_ == 1) {
    clear();
    return;
  }
  // Inverse of add(): with (n, mean, M) after adding x to (n - 1, mean', M'),
  //   mean' = mean - (x - mean) / (n - 1),  M' = M - (x - mean') (x - mean).
  const double previous_mean = mean_ - (x - mean_) / static_cast<double>(n_ - 1);
  m2_ -= (x - previous_mean) * (x - mean_);
  if (m2_ < 0) m2_ = 0;  // rounding
  mean_ = previous_mean;
  --n_;
}

void RunningStats::clear() {
  n_ = 0;
  mean_ = 0;
  m2_ = 0;
}

double RunningStats::variance() const { return n_ < 2 ? 0.0 : m2_ / static_cast<double>(n_ - 1); }

double RunningStats::stddev() const { return std::sqrt(variance()); }

// ---- SlidingMinimum ---------------------------------------------------------------------

SlidingMinimum::SlidingMinimum(std::size_t window) : window_(window) {
  if (window == 0) throw std::invalid_argument("SlidingMinimum: window must be >= 1");
  ring_.resize(window);
}

void SlidingMinimum::push(double x) {
  require_finite(x, "SlidingMinimum::push");
  const std::size_t index = pushes_++;
  // Drop the front minimum once it has left the window (indices index - window + 1 ..).
  if (length_ > 0 && ring_[head_].index + window_ <= index) {
    head_ = head_ + 1 == window_ ? 0 : head_ + 1;
    --length_;
  }
  // Drop trailing entries that can never again be the minimum.
  while (length_ > 0) {
    const std::size_t back = (head_ + length_ - 1) % window_;
    if (ring_[back].value < x) break;
    --length_;
  }
  ring_[(head_ + length_) % window_] = Entry{index, x};
  ++length_;
  if (size_ < window_) ++size_;
}

double SlidingMinimum::min() const { return length_ == 0 ? kInf : ring_[head_].value; }

void SlidingMinimum::clear() {
  head_ = 0;
  length_ = 0;
  pushes_ = 0;
  size_ = 0;
}

// ---- MME --------------------------------------------------------------------------------

std::string MmeOptions::validate() const {
  if (!std::isfinite(min_shape) || !(min_shape >= 0)) return "min_shape must be finite and >= 0";
  if (!std::isfinite(max_shape) || !(max_shape > min_shape) || !(max_shape > kMinSearchShape) ||
      max_shape > 1000) {
    return "max_shape must be > min_shape, > 0.05 and <= 1000";
  }
  if (!std::isfinite(initial_shape) || !(initial_shape > 0)) {
    return "initial_shape must be finite and > 0";
  }
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!std::isfinite(tolerance) || !(tolerance > 0)) return "tolerance must be finite and > 0";
  return {};
}

namespace {
void require_moment_args(double shape, std::size_t n, const char* what) {
  if (!std::isfinite(shape) || !(shape >= kMinSearchShape) || shape > 1000) {
    throw std::invalid_argument(std::string(what) + ": shape must be in [0.05, 1000]");
  }
  if (n < 2) throw std::invalid_argument(std::string(what) + ": need n >= 2");
}
}  // namespace

double mme_moment_function(double shape, std::size_t n) {
  require_moment_args(shape, n, "mme_moment_function");
  return moments(shape, std::log(static_cast<double>(n))).value;
}

double mme_moment_function_derivative(double shape, std::size_t n) {
  require_moment_args(shape, n, "mme_moment_function_derivative");
  const double log_n = std::log(static_cast<double>(n));
  return moments_derivative(shape, log_n, moments(shape, log_n));
}

MmeResult fit_weibull_mme(double mean, double variance, double minimum, std::size_t n,
                          const MmeOptions& options) {
  const std::string problem = options.validate();
  if (!problem.empty()) throw std::invalid_argument("fit_weibull_mme: " + problem);
  if (n < 2) throw std::invalid_argument("fit_weibull_mme: need n >= 2 samples");
  if (!std::isfinite(mean) || !std::isfinite(variance) || !std::isfinite(minimum)) {
    throw std::invalid_argument("fit_weibull_mme: statistics must be finite");
  }
  if (variance < 0) throw std::invalid_argument("fit_weibull_mme: negative variance");
  return to_result(mme_core(mean, variance, minimum, n, options));
}

// ---- OnlineWeibullFitter ----------------------------------------------------------------

std::string OnlineWeibullOptions::validate() const {
  if (window < 2) return "window must be >= 2";
  if (min_samples < 2) return "min_samples must be >= 2";
  if (mode != Mode::kCumulative && min_samples > window) {
    return "min_samples must not exceed window";
  }
  if (!std::isfinite(gate_sigma) || !(gate_sigma >= 0)) {
    return "gate_sigma must be finite and >= 0";
  }
  const std::string mme_problem = mme.validate();
  if (!mme_problem.empty()) return "mme: " + mme_problem;
  return {};
}

namespace {
const OnlineWeibullOptions& checked(const OnlineWeibullOptions& o) {
  const std::string problem = o.validate();
  if (!problem.empty()) throw std::invalid_argument("OnlineWeibullFitter: " + problem);
  return o;
}
}  // namespace

OnlineWeibullFitter::OnlineWeibullFitter(const OnlineWeibullOptions& options)
    : options_(checked(options)),
      window_min_(options.mode == OnlineWeibullOptions::Mode::kSlidingWindow ? options.window : 1),
      minimum_(kInf) {
  if (options_.mode == OnlineWeibullOptions::Mode::kSlidingWindow) {
    ring_.assign(options_.window, 0.0);
  }
}

void OnlineWeibullFitter::reset() {
  stats_.clear();
  window_min_.clear();
  std::fill(ring_.begin(), ring_.end(), 0.0);
  ring_next_ = 0;
  removals_since_rebuild_ = 0;
  minimum_ = kInf;
  gate_mean_ = 0;
  gate_variance_ = 0;
  have_gate_reference_ = false;
  accepted_ = 0;
  outliers_ = 0;
  have_params_ = false;
  params_ = WeibullParams{};
  have_run_ = false;
  last_ok_ = false;
  last_clamped_ = false;
  last_iterations_ = 0;
  last_status_ = 0;
  last_params_ = WeibullParams{};
}

bool OnlineWeibullFitter::add(double x) {
  require_finite(x, "OnlineWeibullFitter::add");
  using Mode = OnlineWeibullOptions::Mode;

  // Chi-square gate on the upper tail (sec. 8.1.2): reject x when (x - mean)^2 / var
  // exceeds gate_sigma^2 and x is above the mean.
  if (options_.gate_sigma > 0) {
    bool gate = false;
    double mean = 0;
    double var = 0;
    if (stats_.count() >= options_.gate_warmup && stats_.count() >= 2) {
      gate = true;
      mean = stats_.mean();
      var = stats_.variance();
    } else if (options_.mode == Mode::kPeriodic && have_gate_reference_) {
      gate = true;
      mean = gate_mean_;
      var = gate_variance_;
    }
    if (gate && var > 0 && x > mean) {
      const double d = x - mean;
      if (d * d > options_.gate_sigma * options_.gate_sigma * var) {
        ++outliers_;
        return false;
      }
    }
  }
  ++accepted_;

  switch (options_.mode) {
    case Mode::kCumulative:
      stats_.add(x);
      minimum_ = std::min(minimum_, x);
      if (stats_.count() >= options_.min_samples && due_for_refit()) refit();
      break;
    case Mode::kSlidingWindow: {
      const std::size_t w = options_.window;
      if (stats_.count() == w) {
        stats_.remove(ring_[ring_next_]);
        ++removals_since_rebuild_;
      }
      ring_[ring_next_] = x;
      ring_next_ = ring_next_ + 1 == w ? 0 : ring_next_ + 1;
      if (removals_since_rebuild_ >= kRebuildEveryWindows * w) {
        // The ring is full here: re-accumulate it, oldest first.
        stats_.clear();
        for (std::size_t i = 0; i + 1 < w; ++i) stats_.add(ring_[(ring_next_ + i) % w]);
        removals_since_rebuild_ = 0;
      }
      stats_.add(x);
      window_min_.push(x);
      minimum_ = window_min_.min();
      if (stats_.count() >= options_.min_samples && due_for_refit()) refit();
      break;
    }
    case Mode::kPeriodic:
      stats_.add(x);
      minimum_ = std::min(minimum_, x);
      // Until the first successful fit, try on every add from min_samples on.
      if ((!have_params_ && stats_.count() >= options_.min_samples) ||
          stats_.count() == options_.window) {
        refit();
      }
      if (stats_.count() == options_.window) {
        gate_mean_ = stats_.mean();
        gate_variance_ = stats_.variance();
        have_gate_reference_ = true;
        stats_.clear();
        minimum_ = kInf;
      }
      break;
  }
  return true;
}

bool OnlineWeibullFitter::due_for_refit() const {
  // Every sample until the first fit, then every refit_every samples.
  return !have_params_ || options_.refit_every <= 1 || accepted_ % options_.refit_every == 0;
}

void OnlineWeibullFitter::refit() {
  MmeOptions mme = options_.mme;
  if (have_params_) mme.initial_shape = params_.shape;  // warm start
  const MmeCore core = mme_core(stats_.mean(), stats_.variance(), minimum_, stats_.count(), mme);
  have_run_ = true;
  last_ok_ = core.status == MmeStatus::kOk;
  last_clamped_ = core.clamped;
  last_iterations_ = core.iterations;
  last_status_ = static_cast<int>(core.status);
  last_params_ = core.params;
  if (last_ok_) {
    params_ = core.params;
    have_params_ = true;
  }
}

std::optional<WeibullParams> OnlineWeibullFitter::params() const {
  if (!have_params_) return std::nullopt;
  return params_;
}

MmeResult OnlineWeibullFitter::last_fit() const {
  MmeResult r;
  if (!have_run_) {
    r.message = "no fit yet";
    return r;
  }
  MmeCore core;
  core.status = static_cast<MmeStatus>(last_status_);
  core.params = last_params_;
  core.iterations = last_iterations_;
  core.clamped = last_clamped_;
  return to_result(core);
}

}  // namespace chronoscan::sync
