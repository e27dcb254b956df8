#include "chronoscan/sync/monte_carlo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "chronoscan/sync/error_model.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/simulation.hpp"

namespace chronoscan::sync {

namespace {

constexpr std::size_t kBlockRuns = 50;  // runs per work item; the unit of the fixed-order sum

// Sums for one block of runs: [estimator][exchange].
struct Sums {
  std::vector<std::vector<double>> skew, offset;
  std::vector<std::vector<std::size_t>> count;
  Sums(std::size_t e, std::size_t n)
      : skew(e, std::vector<double>(n)),
        offset(e, std::vector<double>(n)),
        count(e, std::vector<std::size_t>(n)) {}
  void add(const Sums& o) {
    for (std::size_t k = 0; k < skew.size(); ++k) {
      for (std::size_t i = 0; i < skew[k].size(); ++i) {
        skew[k][i] += o.skew[k][i];
        offset[k][i] += o.offset[k][i];
        count[k][i] += o.count[k][i];
      }
    }
  }
};

// One run: its clocks and delays come from its own stream (sec. 7.6: random skew up to
// +-1000 PPM and offset up to +-200 ms per run).
void simulate_run(const MonteCarloOptions& a, std::size_t r, std::size_t n,
                  std::vector<std::unique_ptr<ClockEstimator>>& est, Sums& s) {
  Rng pick(a.seed * 0x9E3779B97F4A7C15ull + r);
  SimulationOptions o;
  o.duration_s = a.seconds;
  o.rate_hz = a.rate_hz;
  o.seed = pick.next_u64();
  o.clock.skew = (2 * pick.uniform() - 1) * a.max_skew_ppm * 1e-6;
  o.clock.initial_offset_s = (2 * pick.uniform() - 1) * a.max_offset_ms * 1e-3;
  o.link.up.min_delay_s = o.link.down.min_delay_s = a.min_delay_s;
  o.link.up.excess = o.link.down.excess = a.delay;
  for (auto& e : est) e->reset();
  ExchangeSimulator sim(o);
  SimulatedExchange x;
  for (std::size_t i = 0; i < n && sim.next(&x); ++i) {
    const double true_offset_ns =
        static_cast<double>(x.exchange.client_recv.ns() - x.true_server_at_client_recv.ns());
    for (std::size_t k = 0; k < est.size(); ++k) {
      est[k]->update(x.exchange);
      const auto m = est[k]->model();
      if (!m) continue;
      const double off_ns = static_cast<double>((m->anchor_offset).count()) +
                            m->offset_residual_ns(x.true_server_at_client_recv);
      s.offset[k][i] += std::fabs(off_ns - true_offset_ns) * 1e-9;
      s.skew[k][i] += std::fabs(m->skew - o.clock.skew);
      ++s.count[k][i];
    }
  }
}

double finite_or_nan(double v) { return std::isfinite(v) ? v : NAN; }

}  // namespace

void serial_for(std::size_t n, const std::function<void(std::size_t)>& body) {
  for (std::size_t i = 0; i < n; ++i) body(i);
}

std::size_t MonteCarloOptions::exchanges() const {
  return static_cast<std::size_t>(std::ceil(seconds * rate_hz - 1e-9));
}

std::string MonteCarloOptions::validate() const {
  if (auto m = delay.validate(); !m.empty()) return "delay: " + m;
  if (estimators.empty()) return "estimators: at least one estimator is needed";
  for (const auto& n : estimators) {
    if (!make_estimator(n)) {
      return "estimators: unknown estimator '" + n + "' (known: " + estimator_name_list() + ")";
    }
  }
  if (runs == 0) return "runs must be at least 1";
  if (!(seconds > 0)) return "seconds must be > 0";
  if (!(rate_hz > 0)) return "rate_hz must be > 0";
  if (!(min_delay_s >= 0)) return "min_delay_s must be >= 0";
  if (!(max_skew_ppm >= 0)) return "max_skew_ppm must be >= 0";
  if (!(max_offset_ms >= 0)) return "max_offset_ms must be >= 0";
  return "";
}

MonteCarloResult run_monte_carlo(const MonteCarloOptions& a, const ParallelFor& parallel,
                                 const MonteCarloProgress& progress) {
  if (auto m = a.validate(); !m.empty()) throw std::invalid_argument("MonteCarloOptions." + m);
  const std::size_t n = a.exchanges(), ne = a.estimators.size();
  const std::size_t blocks = (a.runs + kBlockRuns - 1) / kBlockRuns;
  std::vector<std::unique_ptr<Sums>> sums(blocks);
  std::mutex progress_mutex;
  std::size_t done_runs = 0;
  const auto t_start = std::chrono::steady_clock::now();
  parallel(blocks, [&](std::size_t b) {
    std::vector<std::unique_ptr<ClockEstimator>> est;
    for (const auto& nm : a.estimators) est.push_back(make_estimator(nm));
    auto s = std::make_unique<Sums>(ne, n);
    const std::size_t end = std::min(a.runs, (b + 1) * kBlockRuns);
    for (std::size_t r = b * kBlockRuns; r < end; ++r) simulate_run(a, r, n, est, *s);
    sums[b] = std::move(s);
    std::lock_guard<std::mutex> lock(progress_mutex);
    done_runs += end - b * kBlockRuns;
    if (progress) progress(done_runs, a.runs);
  });
  MonteCarloResult out;
  out.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // Combine the blocks in a fixed order: results do not depend on the thread count.
  Sums total(ne, n);
  for (const auto& s : sums) total.add(*s);
  for (std::size_t i = 0; i < n; ++i) out.time_s.push_back(static_cast<double>(i) / a.rate_hz);
  for (std::size_t k = 0; k < ne; ++k) {
    MonteCarloCurve c{a.estimators[k], {}, {}, total.count[k]};
    for (std::size_t i = 0; i < n; ++i) {
      const double cnt = static_cast<double>(total.count[k][i]);
      c.skew_abs_error_mean.push_back(cnt > 0 ? total.skew[k][i] / cnt : NAN);
      c.offset_abs_error_mean.push_back(cnt > 0 ? total.offset[k][i] / cnt : NAN);
    }
    out.curves.push_back(std::move(c));
  }
  // Expected skew errors of Eqs. (7.56) and (7.58) after i + 1 exchanges.
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t samples = i + 1;
    const bool some = samples >= 2;
    out.maxsep_expected_skew.push_back(
        some ? finite_or_nan(maxsep_expected_skew_error(samples, 1.0 / a.rate_hz, a.delay)) : NAN);
    out.moon_expected_skew.push_back(
        some ? finite_or_nan(moon_expected_skew_error(samples, 1.0 / a.rate_hz, a.delay)) : NAN);
  }
  return out;
}

}  // namespace chronoscan::sync
