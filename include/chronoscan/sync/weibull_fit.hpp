// Learning the delay distribution online (sec. 8.1): single-pass statistics (appendix G),
// a sliding-window minimum, Cohen and Whitten's modified moment estimator for the
// three-parameter Weibull distribution (appendix F), and an online fitter built on them.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

/// Running mean and unbiased variance in one pass (Welford / Knuth, Algorithm 8 of
/// appendix G), robust against the cancellation of the textbook formula (Eq. G.1).
/// remove() undoes an add() of the same value (algebraically exactly; in floating point to
/// rounding), which is what a sliding window needs. Non-finite inputs throw
/// std::invalid_argument.
class RunningStats {
 public:
  void add(double x);
  /// Removes a value previously added. Throws std::invalid_argument when empty.
  void remove(double x);
  void clear();

  std::size_t count() const { return n_; }
  /// The mean; 0 when empty.
  double mean() const { return mean_; }
  /// The unbiased (n - 1) variance; 0 for fewer than two samples.
  double variance() const;
  double stddev() const;

 private:
  std::size_t n_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;  ///< M of Algorithm 8: sum of squared deviations from the mean
};

/// The minimum of the last `window` pushed values, by a list of ascending minima (sec.
/// 8.1.3) kept in a fixed-capacity ring buffer: amortised O(1) per push and no heap
/// allocation after construction.
class SlidingMinimum {
 public:
  /// Throws std::invalid_argument for window == 0.
  explicit SlidingMinimum(std::size_t window);

  /// Appends x (finite, else std::invalid_argument); the value pushed `window` pushes ago
  /// leaves the window.
  void push(double x);
  /// The minimum over the window; +infinity when empty.
  double min() const;
  /// Number of values in the window: min(pushes since clear(), window).
  std::size_t size() const { return size_; }
  std::size_t window() const { return window_; }
  void clear();

 private:
  struct Entry {
    std::size_t index;  ///< push number
    double value;
  };
  std::size_t window_;
  std::vector<Entry> ring_;  ///< capacity window_, never reallocated
  std::size_t head_ = 0;     ///< ring position of the front (oldest, smallest) minimum
  std::size_t length_ = 0;   ///< entries in the ascending-minima list
  std::size_t pushes_ = 0;
  std::size_t size_ = 0;
};

/// Options of the modified moment estimator.
struct MmeOptions {
  double min_shape = 2.0;      ///< lower limit on k (the k > 2 rule of sec. 8.1.2); 0 disables
  double max_shape = 100.0;    ///< upper end of the search bracket for k
  double initial_shape = 2.5;  ///< Newton-Raphson start (pass the previous k to warm start)
  int max_iterations = 50;     ///< root-finding iterations
  double tolerance = 1e-10;    ///< convergence: relative change in k

  /// Empty when valid. Requires 0 <= min_shape < max_shape <= 1000, max_shape > 0.05,
  /// initial_shape > 0, max_iterations >= 1, tolerance > 0 (all finite).
  std::string validate() const;
};

/// Result of fit_weibull_mme.
struct MmeResult {
  bool ok = false;             ///< params are a fit; false: degenerate data (see message)
  WeibullParams params;        ///< the fit (meaningful only when ok)
  int iterations = 0;          ///< Newton-Raphson / bisection steps taken
  bool shape_clamped = false;  ///< the root of (F.2) lay below min_shape; k = min_shape
  std::string message;         ///< why the fit failed; empty when ok
};

/// The moment function of Eq. (F.2) without the "- W":
///   [Gamma(1 + 2/k) - Gamma(1 + 1/k)^2] / [(1 - n^(-1/k)) Gamma(1 + 1/k)]^2,
/// the value of W = s^2 / (mean - x_(1))^2 that a sample of n from a Weibull distribution
/// with shape k is expected to show. Decreasing in k for n >= 5. Requires k in [0.05, 1000]
/// and n >= 2 (else std::invalid_argument).
double mme_moment_function(double shape, std::size_t n);

/// Its derivative with respect to k, Eq. (F.5) (which is correct as printed):
///   2 / (k Gamma_1 g)^2 [psi_1 Gamma_1^2 - psi_2 Gamma_2
///                        + (Gamma_2 - Gamma_1^2) (psi_1 + (1 - g) ln(n) / g)],
/// g = 1 - n^(-1/k), psi_i = digamma(1 + i/k). Same preconditions.
double mme_moment_function_derivative(double shape, std::size_t n);

/// Cohen and Whitten's modified moment estimator (appendix F) from the sample mean, the
/// unbiased sample variance s^2, the minimum x_(1) and the sample count n:
///   W = s^2 / (mean - x_(1))^2;
///   k solves (F.2)  [Gamma_2 - Gamma_1^2] / [(1 - n^(-1/k)) Gamma_1]^2 = W,
///     with Gamma_i = Gamma(1 + i/k), by Newton-Raphson with the derivative (F.5),
///     safeguarded by bisection on a bracket inside [max(min_shape, 0.05), max_shape];
///   lambda = s / sqrt(Gamma_2 - Gamma_1^2)   (F.3),
///   rho = mean - lambda Gamma_1              (F.4).
/// When the root lies below min_shape, k = min_shape (shape_clamped) and lambda, rho follow
/// from (F.3), (F.4) with that k. The fit fails (ok false) when the variance is 0, the mean
/// does not exceed the minimum, W lies above the range of (F.2) on the bracket (only
/// possible with min_shape = 0: k < 0.05) or below it (k > max_shape), or the iteration
/// does not converge. Throws std::invalid_argument for n < 2, non-finite inputs, negative
/// variance or invalid options.
MmeResult fit_weibull_mme(double mean, double variance, double minimum, std::size_t n,
                          const MmeOptions& options = {});

/// Options of OnlineWeibullFitter.
struct OnlineWeibullOptions {
  enum class Mode {
    kCumulative,     ///< all accepted samples; refit (warm-started) on every add
    kPeriodic,       ///< consecutive blocks of `window` samples, refit per block (sec. 8.1.3)
    kSlidingWindow,  ///< the last `window` accepted samples; refit on every add
  };
  Mode mode = Mode::kCumulative;
  std::size_t window = 200;      ///< samples: sliding window length or refit period
  double gate_sigma = 5.0;       ///< reject x > mean + gate_sigma * stddev; 0 disables
  std::size_t gate_warmup = 20;  ///< accepted samples before gating starts
  std::size_t min_samples = 10;  ///< samples before a fit is reported
  std::size_t refit_every = 1;   ///< cumulative and sliding modes: refit every this many
                                 ///< accepted samples once a fit exists (1 = every sample)
  MmeOptions mme;                ///< estimator options (initial_shape seeds the first fit)

  /// Empty when valid. Requires window >= 2, 2 <= min_samples (<= window unless
  /// cumulative), gate_sigma finite and >= 0, valid mme.
  std::string validate() const;
};

/// Learns the delay distribution online from a stream of delays (sec. 8.1): the
/// statistics the MME needs are maintained incrementally, samples far in the upper tail
/// are rejected by a chi-square gate on the current mean and variance (sec. 8.1.2,
/// "Outlier Rejection"; only large delays are gated), and the MME is rerun according to
/// the mode, warm-started from the previous shape.
///
/// Periodic mode: samples are collected in blocks of `window`; the first fit is attempted
/// as soon as min_samples are in (and on every add after that until one succeeds), then
/// one is made at the end of every block, each from that block's samples alone. While a
/// new block is shorter than gate_warmup, the gate uses the previous block's statistics.
///
/// Sliding mode re-accumulates its running statistics from the ring once every 64 window
/// lengths, so that the rounding of RunningStats::remove cannot drift without bound
/// (O(window) then, amortised O(1) per add).
///
/// No heap allocation happens in add() once constructed (ring buffers are sized here).
class OnlineWeibullFitter {
 public:
  /// Throws std::invalid_argument for invalid options.
  explicit OnlineWeibullFitter(const OnlineWeibullOptions& options = {});

  /// Offers one delay in seconds (finite, else std::invalid_argument). Returns false if it
  /// was rejected as an outlier (counted in outliers(), not used).
  bool add(double x);

  /// The latest successful fit; nullopt before the first.
  std::optional<WeibullParams> params() const;
  /// The most recent MME run (also failed or clamped ones); iterations == 0 and ok false
  /// before the first run.
  MmeResult last_fit() const;

  /// Samples rejected by the gate.
  std::size_t outliers() const { return outliers_; }
  /// Samples accepted (used in some fit) since construction or reset().
  std::size_t count() const { return accepted_; }
  /// Samples the next fit would use (window contents, current block, or all).
  std::size_t fit_samples() const { return stats_.count(); }

  const OnlineWeibullOptions& options() const { return options_; }
  void reset();

 private:
  void refit();
  bool due_for_refit() const;

  OnlineWeibullOptions options_;
  RunningStats stats_;         ///< statistics of the samples the next fit uses
  SlidingMinimum window_min_;  ///< sliding mode: minimum of the window
  std::vector<double> ring_;   ///< sliding mode: the window's samples
  std::size_t ring_next_ = 0;
  std::size_t removals_since_rebuild_ = 0;
  double minimum_;          ///< cumulative / periodic: minimum of the samples in stats_
  double gate_mean_ = 0.0;  ///< periodic: previous block's statistics for the gate
  double gate_variance_ = 0.0;
  bool have_gate_reference_ = false;

  std::size_t accepted_ = 0;
  std::size_t outliers_ = 0;

  bool have_params_ = false;
  WeibullParams params_;
  bool have_run_ = false;
  bool last_ok_ = false;
  bool last_clamped_ = false;
  int last_iterations_ = 0;
  int last_status_ = 0;
  WeibullParams last_params_;
};

}  // namespace chronoscan::sync
