#include "chronoscan/sync/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace chronoscan::sync {

namespace {

std::vector<UpsetOutcome> upsets_of(const ClockScenario& c) {
  std::vector<UpsetOutcome> u;
  for (const auto& s : c.steps) u.push_back({"reset", s.at_s, s.offset_s, std::nullopt, 0});
  for (const auto& s : c.skew_changes)
    u.push_back({"skew_change", s.at_s, s.delta, std::nullopt, 0});
  for (const auto& d : c.drifts) u.push_back({"drift", d.from_s, d.rate, std::nullopt, 0});
  std::sort(u.begin(), u.end(), [](const auto& a, const auto& b) { return a.at_s < b.at_s; });
  return u;
}

bool is_detection(SyncEvent e) {
  return e == SyncEvent::kReset || e == SyncEvent::kSkewChange || e == SyncEvent::kSmallReset;
}

}  // namespace

ScenarioReport run_scenario(const SimulationOptions& scenario, ClockEstimator& estimator,
                            const EvaluationOptions& options) {
  ScenarioReport r;
  r.upsets = upsets_of(scenario.clock);
  estimator.reset();
  ExchangeSimulator sim(scenario);
  SimulatedExchange x;
  while (sim.next(&x)) {
    ++r.exchanges;
    const UpdateResult u = estimator.update(x.exchange);
    TracePoint p;
    p.time_s = x.true_time_s;
    p.event = u.event;
    p.status = estimator.status();
    if (const auto m = estimator.model()) {
      p.has_estimate = true;
      const ServerTime est = m->to_server(x.exchange.client_recv);
      p.error_ns = static_cast<double>((est - x.true_server_at_client_recv).count());
      p.bound_ns = estimator.error_bound().at(est);
      p.skew_error = m->skew - scenario.clock.skew_at(x.true_time_s);
    } else {
      p.bound_ns = std::numeric_limits<double>::infinity();
    }
    if (is_detection(u.event)) {
      // Attribute to the latest upset that happened at or before now (drift periods
      // are upsets for as long as they last plus the window).
      UpsetOutcome* owner = nullptr;
      for (auto& up : r.upsets) {
        if (up.at_s > p.time_s) break;
        double end = up.at_s;
        if (up.kind == "drift") {
          for (const auto& d : scenario.clock.drifts) {
            if (d.from_s == up.at_s) end = d.to_s;
          }
        }
        if (p.time_s <= end + options.attribution_window_s) owner = &up;
      }
      if (owner) {
        if (!owner->detected_after_s) owner->detected_after_s = p.time_s - owner->at_s;
        ++owner->detections;
      } else {
        ++r.false_alarms;
      }
    }
    if (options.keep_trace) r.trace.push_back(p);
  }
  return r;
}

ErrorSummary summarize(const std::vector<TracePoint>& trace, double from_s, double to_s) {
  ErrorSummary s;
  std::vector<double> abs;
  std::size_t covered = 0;
  for (const auto& p : trace) {
    if (p.time_s < from_s || p.time_s > to_s || !p.has_estimate) continue;
    const double a = std::fabs(p.error_ns);
    abs.push_back(a);
    s.mean_abs_ns += a;
    s.max_abs_ns = std::max(s.max_abs_ns, a);
    if (std::isfinite(p.bound_ns)) {
      ++s.bounded;
      covered += a <= p.bound_ns;
    }
  }
  s.count = abs.size();
  if (s.count == 0) return s;
  s.mean_abs_ns /= static_cast<double>(s.count);
  std::sort(abs.begin(), abs.end());
  s.p95_abs_ns = abs[std::min(abs.size() - 1,
                              static_cast<std::size_t>(0.95 * static_cast<double>(abs.size())))];
  s.coverage = s.bounded ? static_cast<double>(covered) / static_cast<double>(s.bounded) : 0.0;
  return s;
}

std::optional<double> abs_error_at(const std::vector<TracePoint>& trace, double t_s) {
  std::optional<double> out;
  for (const auto& p : trace) {
    if (p.time_s > t_s) break;
    if (p.has_estimate) out = std::fabs(p.error_ns);
  }
  return out;
}

}  // namespace chronoscan::sync
