// A two-state (offset, skew) Kalman filter with Mahalanobis outlier gating, after the
// KalmanOwt filter of ETH Zurich's cuckoo_time_translator, fed with exchange midpoints.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// Defaults are KalmanOwt's.
struct KalmanOptions {
  double sigma_init_offset = 2e-3;    ///< initial offset standard deviation, s
  double sigma_init_skew = 1e-3;      ///< initial skew standard deviation, dimensionless
  double sigma_offset = 2e-3;         ///< measurement (midpoint offset) noise, s: R = sigma^2
  double sigma_skew = 2e-6;           ///< skew random walk: Q = diag(0, sigma^2) per s, 1/sqrt(s)
  double update_cooldown_secs = 0.5;  ///< minimum server time between filter updates, s
  double outlier_threshold = 1.0;     ///< gate on |residual| / sqrt(S), dimensionless; 0 = off

  /// Empty when the options are usable, otherwise the reason they are not.
  std::string validate() const;
};

/// Kalman filter on x = (offset, skew), in seconds relative to the first exchange.
///
/// Each accepted exchange's midpoint offset (lower + upper bound) / 2 is a measurement
/// z at server time (server_recv + server_send) / 2. The first one initialises
/// x = (z, 0), P = diag(sigma_init_offset^2, sigma_init_skew^2). Later ones, if at least
/// update_cooldown_secs after the last filter update (compared exactly, in integer
/// half-nanoseconds; otherwise they are accepted but unused), predict with F = [[1, dt], [0, 1]], P
/// = F P F' + dt Q, then form the residual r = z - x0 with S = P00 + R. When |r| / sqrt(S) >
/// outlier_threshold the measurement is gated: the prediction is kept (it moves the state along the
/// same line, so the model does not change), the correction is skipped and the update reports
/// SyncEvent::kOutlier. Otherwise the usual correction K = P H' / S is applied.
///
/// Error bound (approximate): offset_ns = 1.96 sqrt(P00), slope = 1.96 sqrt(P11), both
/// at the state's time (from = to = the last filter update). By Cauchy-Schwarz,
/// sqrt(P00 + 2 dt P01 + dt^2 P11) <= sqrt(P00) + |dt| sqrt(P11), so it covers the
/// propagated 95 % Gaussian interval, but it leaves out the process noise dt Q that
/// would accrue after the last update, and it trusts the Gaussian model: asymmetric
/// network delays bias every midpoint and are not in it.
///
/// Exchanges are out of order (rejected) when their server_recv or server_send is
/// earlier than that of the previous accepted exchange.
class KalmanEstimator final : public ClockEstimator {
 public:
  /// Throws std::invalid_argument when options.validate() is not empty.
  explicit KalmanEstimator(KalmanOptions options = {});

  std::string_view name() const override { return "kalman"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  /// Measurements the filter has used (the initialisation included; gated outliers and
  /// exchanges inside the cooldown excluded).
  std::size_t samples() const override { return used_; }

  const KalmanOptions& options() const { return options_; }
  /// Measurements gated out as outliers since the last reset.
  std::size_t outliers() const { return outliers_; }

  /// The filter state at its time, for inspection.
  struct State {
    ServerTime time;      ///< server time of the state (the last filter update, rounded)
    double offset_s = 0;  ///< x0: offset relative to the reference offset, s
    double skew = 0;      ///< x1
    double p00 = 0;       ///< covariance, s^2
    double p01 = 0;       ///< covariance, s
    double p11 = 0;       ///< covariance, dimensionless
  };
  std::optional<State> state() const;

 private:
  KalmanOptions options_;
  std::int64_t cooldown_t2_ = 0;  ///< update_cooldown_secs in half nanoseconds, rounded up
  std::int64_t state_t2_ = 0;     ///< 2 * (state time - ref_t), ns
  double x0_ = 0;                 ///< offset - ref_v, s
  double x1_ = 0;                 ///< skew
  double p00_ = 0, p01_ = 0, p11_ = 0;
  std::size_t used_ = 0;
  std::size_t outliers_ = 0;

  ReferenceFrame frame_;  ///< (server_recv, lower bound) of the first exchange; set iff initialised
  ServerOrder order_;     ///< server readings of the last exchange used
};

}  // namespace chronoscan::sync
