// The MRF solvers (thesis ch. 5, mrf2 with the default weights, sigma_c = 1) side by side on
// the Dome scene: the thesis's 518 x 259 image and a 1155 x 866 (1.0 megapixel) one, laser
// stripes every 10 rows with a measurement every 10 columns (~1 % of the pixels). Each case
// reports wall time per solve and, as counters, the CG iterations, the relative residual,
// the memory the solver reports, its setup and solve seconds, the largest difference to a
// tight reference solve (mg to 1e-11, computed once per size) and the RMSE against the truth.
//
//   build/bin/chronoscan-bench-depth                         # everything (CG at 1 MP: ~1 min)
//   build/bin/chronoscan-bench-depth --benchmark_filter='Dome/518'
//   build/bin/chronoscan-bench-depth --benchmark_filter='Multigrid|MgCg'
//   CHRONOSCAN_BENCH_DEFLATION="4 8 0.5" ...   # mg_deflation, _tile, _threshold (0 = off)
//   CHRONOSCAN_BENCH_THREADS=1 ...             # common::set_default_threads
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <utility>

#include "chronoscan/common/parallel.hpp"
#include "chronoscan/depth/mrf.hpp"
#include "chronoscan/depth/synthetic.hpp"

namespace cd = chronoscan::depth;

namespace {

const cd::SyntheticScene& scene(int w, int h) {
  static std::map<std::pair<int, int>, cd::SyntheticScene> cache;
  auto it = cache.find({w, h});
  if (it != cache.end()) return it->second;
  cd::SyntheticOptions so;
  so.width = w;
  so.height = h;
  so.stripe_spacing = 10;
  so.stripe_step = 10;
  return cache.emplace(std::make_pair(w, h), cd::dome(so)).first->second;
}

cd::MrfOptions options(cd::MrfSolver solver) {
  cd::MrfOptions o;
  o.sigma_c = 1.0;  // the synthetic colours differ by 140 per channel
  o.solver = solver;
  // CHRONOSCAN_BENCH_DEFLATION="basis tile threshold" overrides kMultigrid's coarse space.
  if (const char* d = std::getenv("CHRONOSCAN_BENCH_DEFLATION")) {
    char* end = nullptr;
    o.mg_deflation = static_cast<int>(std::strtol(d, &end, 10));
    if (end && *end) o.mg_deflation_tile = static_cast<int>(std::strtol(end, &end, 10));
    if (end && *end) o.mg_deflation_threshold = std::strtod(end, &end);
  }
  // CHRONOSCAN_BENCH_THREADS=n sets the thread pool's default (0 = all cores), which
  // solve_mrf() uses when it is not given a thread count.
  if (const char* t = std::getenv("CHRONOSCAN_BENCH_THREADS"))
    chronoscan::common::set_default_threads(static_cast<unsigned>(std::strtoul(t, nullptr, 10)));
  return o;
}

const cd::Image& reference(int w, int h) {
  static std::map<std::pair<int, int>, cd::Image> cache;
  auto it = cache.find({w, h});
  if (it != cache.end()) return it->second;
  const auto& s = scene(w, h);
  cd::MrfOptions o = options(cd::MrfSolver::kMultigrid);
  o.cg_tolerance = 1e-11;
  o.cg_max_iterations = 5000;
  return cache.emplace(std::make_pair(w, h), cd::solve_mrf(s.image, s.nodes, o).range)
      .first->second;
}

void run(benchmark::State& state, cd::MrfSolver solver) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const auto& s = scene(w, h);
  const auto& ref = reference(w, h);
  const cd::MrfOptions o = options(solver);
  cd::MrfResult r;
  for (auto _ : state) {
    r = cd::solve_mrf(s.image, s.nodes, o);
    benchmark::DoNotOptimize(r.range.data.data());
  }
  double worst = 0, se = 0;
  for (std::size_t i = 0; i < ref.pixels(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs(r.range.data[i] - ref.data[i])));
    const double e = static_cast<double>(r.range.data[i]) - s.truth.data[i];
    se += e * e;
  }
  const auto& m = r.summary;
  state.counters["iterations"] = m.cg_iterations;
  state.counters["levels"] = m.multigrid_levels;
  state.counters["residual"] = m.residual;
  state.counters["memory_MB"] = static_cast<double>(m.memory_bytes) / 1e6;
  state.counters["setup_s"] = m.seconds_factor;
  state.counters["solve_s"] = m.seconds_solve;
  state.counters["assemble_s"] = m.seconds_assemble;
  state.counters["max_diff_mm"] = 1e3 * worst;
  state.counters["rmse_mm"] = 1e3 * std::sqrt(se / static_cast<double>(ref.pixels()));
  state.counters["converged"] = m.converged ? 1 : 0;
  state.SetLabel(m.solver);
}

void BM_Dome_Cholesky(benchmark::State& s) { run(s, cd::MrfSolver::kCholesky); }
void BM_Dome_Cg(benchmark::State& s) { run(s, cd::MrfSolver::kCg); }
void BM_Dome_MgCg(benchmark::State& s) { run(s, cd::MrfSolver::kMgCg); }
void BM_Dome_Multigrid(benchmark::State& s) { run(s, cd::MrfSolver::kMultigrid); }
void BM_Dome_Auto(benchmark::State& s) { run(s, cd::MrfSolver::kAuto); }

}  // namespace

// Slow solvers run once; the multigrid repeats for a steadier figure.
BENCHMARK(BM_Dome_Cholesky)
    ->Args({518, 259})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(BM_Dome_Cg)
    ->Args({518, 259})
    ->Args({1155, 866})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(BM_Dome_MgCg)
    ->Args({518, 259})
    ->Args({1155, 866})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(BM_Dome_Multigrid)
    ->Args({518, 259})
    ->Args({1155, 866})
    ->Iterations(5)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(BM_Dome_Auto)
    ->Args({518, 259})
    ->Args({1155, 866})
    ->Iterations(3)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

BENCHMARK_MAIN();
