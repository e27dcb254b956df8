// The Monte Carlo of sec. 7.6 (Figure 7.17): many independent runs, each with its own random
// skew and offset, every estimator fed the same exchanges; the mean absolute skew and offset
// errors after each exchange, against the expected skew errors of Eqs. (7.56) and (7.58).
// Results depend only on the options (seed included), never on the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

/// Runs body(i) for every i in [0, n), possibly from several threads at once; returns when all
/// have finished and rethrows the first exception a body threw. The sync library stays
/// standard-library only: callers pass their thread pool (the CLI: common::parallel_for).
using ParallelFor = std::function<void(std::size_t n, const std::function<void(std::size_t)>&)>;

/// Calls body(0), body(1), ... in order on the calling thread.
void serial_for(std::size_t n, const std::function<void(std::size_t)>& body);

struct MonteCarloOptions {
  std::size_t runs = 3000;                                ///< independent runs
  double seconds = 60;                                    ///< length of each run, s
  double rate_hz = 10;                                    ///< exchanges per second
  WeibullParams delay{0.4, 1.35e-3, 0};                   ///< one-way excess delay, s
  double min_delay_s = 5e-3;                              ///< minimum one-way delay delta, s
  std::uint64_t seed = 1;                                 ///< seed of the whole experiment
  std::vector<std::string> estimators{"moon", "maxsep"};  ///< make_estimator names
  double max_skew_ppm = 1000;  ///< each run's skew is drawn from +-this, PPM
  double max_offset_ms = 200;  ///< each run's offset is drawn from +-this, ms

  /// "" or a message naming the first bad field.
  std::string validate() const;
  /// Exchanges per run: ceil(seconds * rate_hz).
  std::size_t exchanges() const;
};

/// One estimator's curves, indexed by exchange (NaN where no run had an estimate yet).
struct MonteCarloCurve {
  std::string estimator;
  std::vector<double> skew_abs_error_mean;    ///< dimensionless (1e-6 = 1 PPM)
  std::vector<double> offset_abs_error_mean;  ///< s
  std::vector<std::size_t> runs_with_estimate;
};

struct MonteCarloResult {
  std::vector<double> time_s;           ///< of each exchange: i / rate_hz
  std::vector<MonteCarloCurve> curves;  ///< in the order of MonteCarloOptions::estimators
  /// Expected skew errors after i + 1 exchanges, Eqs. (7.56) and (7.58); NaN for i = 0 or
  /// where the expectation is not finite.
  std::vector<double> maxsep_expected_skew, moon_expected_skew;
  double wall_time_s = 0;  ///< elapsed real time of the runs
};

/// Called with (runs done, runs in all) as runs finish, from any thread but never from two
/// at once.
using MonteCarloProgress = std::function<void(std::size_t done, std::size_t total)>;

/// Runs the Monte Carlo. Throws std::invalid_argument naming the field if the options do not
/// validate; rethrows what an estimator throws.
MonteCarloResult run_monte_carlo(const MonteCarloOptions& options,
                                 const ParallelFor& parallel = serial_for,
                                 const MonteCarloProgress& progress = {});

}  // namespace chronoscan::sync
