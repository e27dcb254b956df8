// TICSync+ (sec. 8.2, Algorithms 3-6): a bank of MaxSep estimators on doubling windows
// that detects clock upsets online and resets itself, so that the estimate follows
// resets, hiccups, frequency changes and drift (approximated as piecewise linear).
//
//   E_0      all data since the last upset (converges to arbitrary precision)
//   E_1..E_S windows of at most w 2^(i-1) exchanges (at least w 2^(i-2) once warm)
//
// Upsets (each resets every estimator, Algorithm 5):
//   reset        E_0's hulls intersect (sec. 8.2.1): immediate for resets larger than
//                the current separation, and for hiccups of any duration
//   skew_change  |alpha_i - alpha_0| beyond the minimum detectable slope error of
//                both windows (Table 8.1), at detection_confidence
//   small_reset  |tau_i - tau_0| now beyond the offset bound (7.62) of both windows
//                (Algorithm 6)
// Both window tests use the c-quantile of Eq. (7.52) with the delay model scaled up to
// each window's own mean delay, so that a slower network widens the thresholds
// instead of raising false alarms (sec. 8.2.4, Figure 8.6).
// Cost per exchange: O(S) amortised; no allocation once the hulls are warm.
#pragma once

#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

struct TicSyncPlusOptions {
  std::size_t bank_size = 6;           ///< S, estimators besides E_0 (Algorithm 3)
  std::size_t min_window = 20;         ///< w, exchanges in E_1's window
  double detection_confidence = 0.99;  ///< confidence of the upset tests (Algorithms 5, 6)
  double bound_confidence = 0.95;      ///< confidence of the reported error bound
  double path_asymmetry = kDefaultPathAsymmetry;  ///< bound allowance, see maxsep_estimator.hpp
  double synchronised_bound_ns = 1e6;             ///< status is synchronised below this bound, ns
  std::optional<WeibullParams> delay_model;       ///< known delay model instead of learning it
  OnlineWeibullOptions delay_fit = DelayStatistics::default_options();
  bool window_delay_scaling = true;    ///< raise each window's thresholds to its own mean
                                       ///< delay (off: the thesis's single delay model)
  bool table81_thresholds = false;     ///< thresholds in Table 8.1's N form instead of the
                                       ///< N - 1 form of Eq. (7.52) (for comparison only)
  std::size_t out_of_range_limit = 3;  ///< consecutive exchanges too far (73 years) from
                                       ///< the reference taken as a server clock leap
  std::size_t hull_capacity = 64;      ///< vertices reserved per hull
  std::string validate() const;
};

/// Counters of what TICSync+ has seen.
struct TicSyncPlusStats {
  std::size_t exchanges = 0;  ///< accepted
  std::size_t rejected = 0;   ///< invalid, out of range, or straddling a detected upset
  std::size_t resets = 0;
  std::size_t skew_changes = 0;
  std::size_t small_resets = 0;
  std::size_t outliers = 0;
  /// The estimator whose test fired last (0 for an intersection), or -1.
  int last_detector = -1;
};

class TicSyncPlus final : public ClockEstimator {
 public:
  /// Throws std::invalid_argument if the options do not validate.
  explicit TicSyncPlus(const TicSyncPlusOptions& options = {});

  std::string_view name() const override { return "ticsync+"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  SyncStatus status() const override;
  std::size_t samples() const override { return bank_[0].n; }

  const TicSyncPlusOptions& options() const { return opt_; }
  const TicSyncPlusStats& stats() const { return stats_; }
  const DelayStatistics& delays() const { return delays_; }
  const ReferenceFrame& frame() const { return frame_; }

  /// One estimator of the bank (0 is E_0), for inspection and plots.
  const MaxSepWindow& member(std::size_t i) const { return bank_.at(i); }
  std::size_t bank_size() const { return bank_.size() - 1; }

  /// Minimum detectable slope error of member i now (Table 8.1), or nullopt.
  std::optional<double> min_detectable_slope_error(std::size_t i) const;
  /// Offset error bound of member i at relative time t (Eq. 7.62), ns, or nullopt.
  std::optional<double> min_detectable_offset_error(std::size_t i, std::int64_t t) const;

 private:
  void reset_bank();
  void update_bank(const ReferenceFrame::Points& p, bool fast, double delay_s);  // Algorithm 4
  // What the upset tests need, computed once per update.
  struct Thresholds {
    WeibullParams delays;   // long-run delay fit
    double gamma1 = 1;      // Gamma(1 + 1/k)
    double quantile = 1;    // (-ln(1 - c))^(1/k)
    double delta_lo_s = 0;  // lower confidence bound on the minimum delay
  };
  std::optional<Thresholds> thresholds() const;
  std::optional<double> slope_threshold(std::size_t i, const Thresholds& th) const;
  double offset_threshold(std::size_t i, std::int64_t t, double slope, const Thresholds& th) const;
  SyncEvent detect_upsets(std::int64_t now_t);  // Algorithms 5 and 6
  void restart_after_upset(SyncEvent cause);
  std::optional<double> skew_bound() const;  // E_0's slope bound at bound_confidence
  // The model with the prior slope, and its bound: hard for the offset given the slope,
  // widened by the prior slope's bound over the window and beyond; nullopt if no line of
  // the prior slope fits E_0's data.
  std::optional<std::pair<ClockModel, ErrorBound>> prior_model() const;

  TicSyncPlusOptions opt_;
  std::vector<MaxSepWindow> bank_;  // E_0 .. E_S
  ReferenceFrame frame_;
  DelayStatistics delays_;
  TicSyncPlusStats stats_;
  std::size_t consecutive_out_of_range_ = 0;
  std::size_t since_upset_ = 0;
  bool had_upset_ = false;
  ClientTime restart_client_send_;  // client_send of the exchange that revealed the last upset
  // After an upset: the previous skew, served with E_0's data until E_0's own slope is
  // better than it (its bound below the prior's) or disagrees with it beyond its bound.
  std::optional<double> prior_skew_;
  double prior_skew_bound_ = 0;
  bool prior_until_judged_ = false;  // drop the prior once E_0 can be judged
  double last_skew_bound_ = std::numeric_limits<double>::infinity();
  std::optional<ClockModel> last_model_;
  std::optional<ErrorBound> prior_bound_;  // set while last_model_ uses the prior slope
};

}  // namespace chronoscan::sync
