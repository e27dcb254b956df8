// The TICSync estimator (sec. 8.0.1) as a ClockEstimator: MaxSep on incremental hulls,
// with its error bound from an online fit of the delay distribution (secs. 7.5, 8.1).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/weibull.hpp"
#include "chronoscan/sync/weibull_fit.hpp"

namespace chronoscan::sync {

/// The one-way delay statistics an estimator learns from round trips (sec. 8.1): each
/// exchange contributes half its network round trip, RTT/2 = delta + (w_up + w_down)/2.
/// The 3-parameter Weibull fit of those samples gives the minimum delay (its location)
/// and a shape and scale for w that is conservative near zero, as the error model needs
/// (sec. 8.1.2: the fitted CDF should lag the true one).
class DelayStatistics {
 public:
  explicit DelayStatistics(const OnlineWeibullOptions& options = default_options());
  /// Adds the exchange's half round trip; false if it was gated out as an outlier.
  bool add(const Exchange& e);
  void reset();
  /// Delay model for the error bounds: a fixed one if set, else the latest fit.
  std::optional<WeibullParams> model() const;
  void set_fixed(std::optional<WeibullParams> fixed) { fixed_ = fixed; }
  /// Smallest half round trip seen (seconds), an upper bound on the minimum delay.
  std::optional<double> min_half_rtt_s() const;
  /// A lower confidence bound on the minimum one-way delay delta, seconds: the smallest
  /// half round trip less the `confidence` quantile of the minimum of n excess delays
  /// under the fitted model, q = lambda (-ln(1 - c) / n)^(1/k). Because the fit's shape
  /// is held above 2 (sec. 8.1.2) its CDF lags the data near zero and q is generous.
  /// Fits of few samples can misplace the location, so below `trusted_samples` the
  /// bound is the trivial 0. nullopt before a delay model is available.
  std::optional<double> min_delay_lower_bound_s(double confidence) const;
  /// Samples the delay fit has used.
  std::size_t count() const { return fitter_.count(); }
  /// Samples before the fitted location is trusted for min_delay_lower_bound_s.
  static constexpr std::size_t trusted_samples = 100;
  std::size_t outliers() const { return fitter_.outliers() + tail_gated_; }
  /// Delays beyond the tail gate (far beyond the running median: held packets).
  std::size_t tail_gated() const { return tail_gated_; }

  static OnlineWeibullOptions default_options();

 private:
  static constexpr std::size_t kTailGateWarmup = 20;  ///< delays before the tail gate
  static constexpr double kTailMedians = 8;           ///< tail gate, in median excesses
  OnlineWeibullFitter fitter_;
  std::size_t tail_gated_ = 0;
  std::array<double, 256> ring_{};     // the last delays, gated or not
  std::array<double, 256> scratch_{};  // for the median, without allocating
  std::size_t ring_n_ = 0, ring_pos_ = 0;
  double median_s_ = 0, floor_s_ = 0;  // over the ring
  std::optional<WeibullParams> fixed_;
  double min_half_rtt_s_ = 0;
  bool have_min_ = false;
};

/// Error bound of a MaxSep estimate. At the contact time t* the truth lies between the
/// lines of maximum separation moved in by the minimum delay delta, so the midline is
/// off by at most eps_sep / 2 = ((beta1 - beta2) - 2 delta) / 2 (sec. 7.5.2); away from
/// t* the slope error adds |eps| |s - t*|, with |eps| bounded at `confidence` from N
/// samples over `span_s` seconds by maxsep_skew_error_bound_two_sided (Eq. 7.52 made a
/// valid two-sided bound). This is Eq. (7.62) with the window
/// length T N replaced by the distance from the contact, which it bounds; delta is
/// replaced by a lower confidence bound on it (DelayStatistics), which only widens the
/// bound. Unavailable for fewer than 2 samples or intersecting hulls.
ErrorBound maxsep_error_bound(std::size_t n, double span_s, ServerTime contact,
                              double separation_ns, const WeibullParams& delays,
                              double min_delay_lower_s, double confidence);

/// Allowance for unequal minimum delays of the two directions, as a fraction of the
/// smallest half round trip. No two-way method can see such an asymmetry: it biases the
/// midline by half of it (sec. 6.8.4 assumes symmetry). Measured on loopback through the
/// impairment proxy, the bias was 4-6 % of the minimum one-way delay (docs/results.md).
inline constexpr double kDefaultPathAsymmetry = 0.10;

/// maxsep_error_bound for a window, with the delay model and delta bound of `delays`,
/// widened by `path_asymmetry` times the smallest half round trip.
ErrorBound window_error_bound(const MaxSepWindow& w, const ReferenceFrame& frame,
                              const DelayStatistics& delays, double confidence,
                              double path_asymmetry = kDefaultPathAsymmetry);

struct MaxSepOptions {
  double bound_confidence = 0.95;                 ///< confidence of the reported error bound
  double path_asymmetry = kDefaultPathAsymmetry;  ///< see kDefaultPathAsymmetry
  double synchronised_bound_ns = 1e6;             ///< status is synchronised below this bound, ns
  std::optional<WeibullParams> delay_model;       ///< known delay model instead of learning it
  OnlineWeibullOptions delay_fit = DelayStatistics::default_options();
  std::size_t hull_capacity = 64;  ///< vertices reserved per hull
  std::string validate() const;
};

/// The basic TICSync estimator: all data since the last reset() in one pair of hulls.
class MaxSepEstimator final : public ClockEstimator {
 public:
  explicit MaxSepEstimator(const MaxSepOptions& options = {});

  std::string_view name() const override { return "maxsep"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  SyncStatus status() const override;
  std::size_t samples() const override { return window_.n; }

  const MaxSepSolver& solver() const { return window_.solver; }
  const ReferenceFrame& frame() const { return frame_; }
  const DelayStatistics& delays() const { return delays_; }

 private:
  MaxSepOptions opt_;
  ReferenceFrame frame_;
  MaxSepWindow window_;
  DelayStatistics delays_;
};

}  // namespace chronoscan::sync
