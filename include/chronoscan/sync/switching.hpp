// A two-window switching MaxSep estimator, as the original TICSync library's
// SwitchingTwoWayClockSync: an active and a pending estimator are both fed; once the
// pending one has a solution and spans more than the switch period it replaces the
// active one and a new pending one starts. It follows drift and recovers from upsets
// within two periods, but detects nothing and forgets converged data periodically.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"

namespace chronoscan::sync {

struct SwitchingOptions {
  double switch_period_s = 60;     ///< the pending window's span before it takes over
  double bound_confidence = 0.95;  ///< confidence of the reported error bound
  OnlineWeibullOptions delay_fit = DelayStatistics::default_options();
  std::size_t hull_capacity = 64;
  std::string validate() const;
};

class SwitchingEstimator final : public ClockEstimator {
 public:
  explicit SwitchingEstimator(const SwitchingOptions& options = {});

  std::string_view name() const override { return "switching"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  std::size_t samples() const override { return active_.n; }
  /// Times the pending window has taken over.
  std::size_t switches() const { return switches_; }

 private:
  SwitchingOptions opt_;
  ReferenceFrame frame_;
  MaxSepWindow active_, pending_;
  DelayStatistics delays_;
  std::size_t switches_ = 0;
};

}  // namespace chronoscan::sync
