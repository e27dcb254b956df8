#include "chronoscan/sync/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::sync {

namespace {
bool finite(double x) { return std::isfinite(x); }
}  // namespace

std::string ClockScenario::validate() const {
  if (!finite(initial_offset_s) || !finite(skew)) return "initial offset and skew must be finite";
  if (skew <= -0.5 || skew >= 0.5) return "skew must lie in (-0.5, 0.5)";
  for (const auto& s : steps) {
    if (!finite(s.at_s) || !finite(s.offset_s)) return "step time and size must be finite";
  }
  for (const auto& c : skew_changes) {
    if (!finite(c.at_s) || !finite(c.delta)) return "skew change time and size must be finite";
  }
  for (const auto& d : drifts) {
    if (!finite(d.from_s) || !finite(d.to_s) || !finite(d.rate) || d.to_s < d.from_s) {
      return "drift periods need finite from <= to and a finite rate";
    }
  }
  return {};
}

double ClockScenario::skew_at(double s) const {
  double a = skew;
  for (const auto& c : skew_changes) {
    if (s >= c.at_s) a += c.delta;
  }
  for (const auto& d : drifts) {
    if (s > d.from_s) a += d.rate * (std::min(s, d.to_s) - d.from_s);
  }
  return a;
}

double ClockScenario::offset_at(double s) const {
  double tau = initial_offset_s + skew * s;
  for (const auto& st : steps) {
    if (s >= st.at_s) tau += st.offset_s;
  }
  for (const auto& c : skew_changes) {
    if (s > c.at_s) tau += c.delta * (s - c.at_s);
  }
  for (const auto& d : drifts) {
    if (s <= d.from_s) continue;
    const double x = std::min(s, d.to_s) - d.from_s;
    tau += 0.5 * d.rate * x * x;                                         // during the drift
    if (s > d.to_s) tau += d.rate * (d.to_s - d.from_s) * (s - d.to_s);  // skew it left
  }
  return tau;
}

std::string DelayModel::validate() const {
  if (!finite(min_delay_s) || min_delay_s < 0) return "minimum delay must be >= 0";
  return excess.validate();
}

std::string LinkScenario::validate() const {
  if (auto m = up.validate(); !m.empty()) return "up: " + m;
  if (auto m = down.validate(); !m.empty()) return "down: " + m;
  if (!finite(server_turnaround_s) || server_turnaround_s < 0) return "turnaround must be >= 0";
  if (!(loss >= 0 && loss < 1)) return "loss must lie in [0, 1)";
  if (!(hold >= 0 && hold < 1)) return "hold must lie in [0, 1)";
  if (!finite(hold_extra_s) || hold_extra_s < 0) return "hold_extra_s must be >= 0";
  for (const auto& l : load_changes) {
    if (!finite(l.at_s) || !(l.scale > 0)) return "load changes need a finite time and scale > 0";
  }
  return {};
}

std::string SimulationOptions::validate() const {
  if (!(duration_s > 0) || !finite(duration_s)) return "duration must be > 0";
  if (!(rate_hz > 0) || !finite(rate_hz)) return "rate must be > 0";
  if (fast_rate_hz < 0 || !finite(fast_rate_hz) || fast_duration_s < 0) {
    return "fast start rate and duration must be >= 0";
  }
  if (auto m = clock.validate(); !m.empty()) return "clock: " + m;
  if (auto m = link.validate(); !m.empty()) return "link: " + m;
  return {};
}

ExchangeSimulator::ExchangeSimulator(const SimulationOptions& options)
    : opt_(options), rng_(options.seed) {
  if (auto m = opt_.validate(); !m.empty()) throw std::invalid_argument("SimulationOptions: " + m);
  std::sort(opt_.link.load_changes.begin(), opt_.link.load_changes.end(),
            [](const auto& a, const auto& b) { return a.at_s < b.at_s; });
}

ClientTime ExchangeSimulator::client_reading(double s) const {
  const double c = s + opt_.clock.offset_at(s);
  return ClientTime::from_ns(opt_.client_epoch_ns +
                             static_cast<std::int64_t>(std::llround(c * 1e9)));
}

ServerTime ExchangeSimulator::server_reading(double s) const {
  return ServerTime::from_ns(opt_.server_epoch_ns +
                             static_cast<std::int64_t>(std::llround(s * 1e9)));
}

double ExchangeSimulator::delay(const DelayModel& m, double at_s) {
  WeibullParams w = m.excess;
  w.location = 0;
  for (const auto& l : opt_.link.load_changes) {
    if (at_s >= l.at_s) w.scale = m.excess.scale * l.scale;
  }
  return m.min_delay_s + rng_.weibull(w);
}

bool ExchangeSimulator::next(SimulatedExchange* out) {
  for (;;) {
    // Poll times from an index, so that they do not drift by accumulated rounding.
    const double fast_polls =
        opt_.fast_rate_hz > 0 ? std::ceil(opt_.fast_duration_s * opt_.fast_rate_hz - 1e-9) : 0.0;
    const double fast_end_s = fast_polls > 0 ? fast_polls / opt_.fast_rate_hz : 0.0;
    const double i = static_cast<double>(poll_++);
    const double s0 =
        i < fast_polls ? i / opt_.fast_rate_hz : fast_end_s + (i - fast_polls) / opt_.rate_hz;
    if (s0 >= opt_.duration_s) return false;
    // Draw everything for the exchange before deciding on loss, so that a loss
    // probability does not shift the delay sequence of the other exchanges.
    const double up = delay(opt_.link.up, s0);
    double s1 = s0 + up;
    double s2 = s1 + opt_.link.server_turnaround_s;
    const double down = delay(opt_.link.down, s2);
    double s3 = s2 + down;
    const double u = rng_.uniform();
    if (opt_.link.hold > 0) {  // drawn only when asked for: other runs keep their sequence
      const bool hold_up = rng_.uniform() < opt_.link.hold;
      const bool hold_down = rng_.uniform() < opt_.link.hold;
      if (hold_up) {
        s1 += opt_.link.hold_extra_s;
        s2 += opt_.link.hold_extra_s;
        s3 += opt_.link.hold_extra_s;
      }
      if (hold_down) s3 += opt_.link.hold_extra_s;
    }
    if (u < opt_.link.loss) {
      ++lost_;
      continue;
    }
    out->exchange =
        Exchange{client_reading(s0), server_reading(s1), server_reading(s2), client_reading(s3)};
    out->true_server_at_client_recv = server_reading(s3);
    out->true_time_s = s3;
    return true;
  }
}

std::vector<SimulatedExchange> simulate_exchanges(const SimulationOptions& options) {
  ExchangeSimulator sim(options);
  std::vector<SimulatedExchange> out;
  out.reserve(static_cast<std::size_t>(options.duration_s *
                                       std::max(options.rate_hz, options.fast_rate_hz)) +
              1);
  SimulatedExchange x;
  while (sim.next(&x)) out.push_back(x);
  return out;
}

}  // namespace chronoscan::sync
