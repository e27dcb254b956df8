// Running estimators over simulated scenarios with known truth, and scoring them:
// errors against truth, coverage of the reported bound, and for each clock upset the
// delay until it was detected. Used by the tests, `chronoscan sync scenarios`, the
// Monte Carlo of `chronoscan sync simulate` and the demo.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/simulation.hpp"

namespace chronoscan::sync {

/// One row of an estimator's trace over a simulated run.
struct TracePoint {
  double time_s = 0;  ///< true time of the exchange's client_recv, seconds
  bool has_estimate = false;
  double error_ns = 0;    ///< estimated minus true server time at client_recv, ns
  double bound_ns = 0;    ///< reported bound (infinity if unavailable), ns
  double skew_error = 0;  ///< estimated minus true skew
  SyncEvent event = SyncEvent::kNone;
  SyncStatus status = SyncStatus::kUnsynchronised;
};

/// An upset of the scenario and whether (and how late) the estimator noticed it.
struct UpsetOutcome {
  std::string kind;  ///< "reset", "skew_change" or "drift"
  double at_s = 0;   ///< true time it happened
  double size = 0;   ///< seconds for resets, dimensionless for skew changes, 1/s for drift
  std::optional<double> detected_after_s;  ///< delay to the first detection attributed
  std::size_t detections = 0;              ///< detections attributed to it
};

struct ScenarioReport {
  std::vector<TracePoint> trace;
  std::vector<UpsetOutcome> upsets;
  std::size_t false_alarms = 0;  ///< detections not attributable to any upset
  std::size_t exchanges = 0;
};

struct EvaluationOptions {
  double attribution_window_s = 60;  ///< a detection this soon after an upset is its own
  bool keep_trace = true;            ///< keep every TracePoint (else only the summary)
};

/// Feeds every exchange of the scenario to `estimator` (which is reset first) and
/// scores its estimate at each exchange's client_recv.
ScenarioReport run_scenario(const SimulationOptions& scenario, ClockEstimator& estimator,
                            const EvaluationOptions& options = {});

/// Summary statistics of |error| over trace points with time in [from_s, to_s].
struct ErrorSummary {
  std::size_t count = 0;
  double mean_abs_ns = 0;
  double max_abs_ns = 0;
  double p95_abs_ns = 0;
  double coverage = 0;      ///< fraction with |error| <= bound (bound available)
  std::size_t bounded = 0;  ///< points with a bound available
};
ErrorSummary summarize(const std::vector<TracePoint>& trace, double from_s, double to_s);

/// |error| at the last trace point at or before time t, if any estimate exists then.
std::optional<double> abs_error_at(const std::vector<TracePoint>& trace, double t_s);

}  // namespace chronoscan::sync
