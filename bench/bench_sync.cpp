// Cost per exchange of the clock estimators, side by side in one run, and the size of
// the hulls over a day of data. Names carry the estimator and N: BM_Update/maxsep/60000.
//
//   build/bin/chronoscan-bench --benchmark_filter=BM_Update
//   build/bin/chronoscan-bench --benchmark_filter=BM_HullSize
#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "chronoscan/sync/batch_lp.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/moon.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace cs = chronoscan::sync;

namespace {

// A robot LAN at 10 Hz (as in the network tests), skew 100 PPM.
const std::vector<cs::Exchange>& exchanges(std::size_t n) {
  static std::vector<cs::Exchange> all;
  if (all.size() < n) {
    cs::SimulationOptions o;
    o.seed = 42;
    o.rate_hz = 10;
    o.duration_s = static_cast<double>(n) / o.rate_hz + 1;
    o.clock.skew = 100e-6;
    o.clock.initial_offset_s = 0.25;
    all.clear();
    for (const auto& x : cs::simulate_exchanges(o)) all.push_back(x.exchange);
  }
  return all;
}

std::unique_ptr<cs::ClockEstimator> make(const std::string& name) {
  if (name == "ticsync+") {
    cs::TicSyncPlusOptions o;
    o.bank_size = 10;  // the bank of Table 8.1
    o.min_window = 20;
    return std::make_unique<cs::TicSyncPlus>(o);
  }
  return cs::make_estimator(name);
}

// Mean cost per exchange of feeding N exchanges to a fresh estimator.
void BM_Update(benchmark::State& state, std::string name) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto& xs = exchanges(n);
  auto est = make(name);
  for (auto _ : state) {
    est->reset();
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(est->update(xs[i]));
    benchmark::DoNotOptimize(est->model());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
  state.counters["ns_per_exchange"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// Cost of one more exchange once N are in: the batch LP's O(N) per update, next to
// the O(1) of the hull algorithms. Times `extra` updates after an untimed warm-up.
void BM_UpdateAt(benchmark::State& state, std::string name) {
  const auto n = static_cast<std::size_t>(state.range(0));
  if (name == "batch-lp") {
    // Feeding the batch LP N exchanges would solve N LPs first; an update at N is one
    // solve of the LP (6.24) on N exchanges, so time exactly that.
    const auto& xs = exchanges(n);
    std::vector<cs::HullPoint> upper, lower;
    cs::ReferenceFrame frame;
    for (std::size_t i = 0; i < n; ++i) {
      const auto p = frame.locate(xs[i]);
      upper.push_back(p->upper);
      lower.push_back(p->lower);
    }
    for (auto _ : state) benchmark::DoNotOptimize(cs::solve_maxsep_lp(upper, lower));
    state.counters["ns_per_exchange"] =
        benchmark::Counter(static_cast<double>(state.iterations()),
                           benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
    return;
  }
  const std::size_t extra = 1000;
  const auto& xs = exchanges(n + extra);
  auto est = make(name);
  for (auto _ : state) {
    state.PauseTiming();
    est->reset();
    for (std::size_t i = 0; i < n; ++i) est->update(xs[i]);
    state.ResumeTiming();
    for (std::size_t i = n; i < n + extra; ++i) benchmark::DoNotOptimize(est->update(xs[i]));
  }
  state.counters["ns_per_exchange"] =
      benchmark::Counter(static_cast<double>(state.iterations() * extra),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// Hull vertex counts of MaxSep over 24 h at 10 Hz (sec. 7.1.2: hulls stay small).
void BM_HullSize24h(benchmark::State& state) {
  const std::size_t n = 24 * 3600 * 10;
  cs::SimulationOptions o;
  o.seed = 7;
  o.rate_hz = 10;
  o.duration_s = 24 * 3600;
  o.clock.skew = 100e-6;
  std::size_t max_upper = 0, max_lower = 0, final_upper = 0, final_lower = 0;
  for (auto _ : state) {
    cs::MaxSepEstimator m;
    cs::ExchangeSimulator sim(o);
    cs::SimulatedExchange x;
    max_upper = max_lower = 0;
    while (sim.next(&x)) {
      m.update(x.exchange);
      max_upper = std::max(max_upper, m.solver().upper_bounds().size());
      max_lower = std::max(max_lower, m.solver().lower_bounds().size());
    }
    final_upper = m.solver().upper_bounds().size();
    final_lower = m.solver().lower_bounds().size();
    state.counters["searches"] = static_cast<double>(m.solver().stats().searches);
    state.counters["sweep_steps"] = static_cast<double>(m.solver().stats().sweep_steps);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
  state.counters["exchanges"] = static_cast<double>(n);
  state.counters["max_upper_hull"] = static_cast<double>(max_upper);
  state.counters["max_lower_hull"] = static_cast<double>(max_lower);
  state.counters["final_upper_hull"] = static_cast<double>(final_upper);
  state.counters["final_lower_hull"] = static_cast<double>(final_lower);
}

void register_all() {
  for (const std::string name : {"maxsep", "moon", "ticsync+", "switching", "kalman",
                                 "least-squares", "midpoint", "batch-lp"}) {
    auto* b = benchmark::RegisterBenchmark(("BM_Update/" + name).c_str(), BM_Update, name);
    b->Arg(1000)->Arg(10000)->Arg(60000);  // batch-lp at 60k: ~2 min for its one pass
    b->Unit(benchmark::kMillisecond);
    if (name == "batch-lp") b->Iterations(1);
    auto* at = benchmark::RegisterBenchmark(("BM_UpdateAt/" + name).c_str(), BM_UpdateAt, name);
    at->Arg(1000)->Arg(10000)->Arg(60000)->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("BM_HullSize24h", BM_HullSize24h)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1);
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
