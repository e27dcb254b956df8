// The upset scenarios of sec. 8.2 (Figures 8.2-8.7) over several seeds for each estimator, and
// the ablation of TICSync+'s threshold rules: `chronoscan sync scenarios [--ablation]`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/sync/monte_carlo.hpp"

namespace chronoscan::sync {

struct ScenarioStudyOptions {
  std::size_t seeds = 5;   ///< runs per scenario (per threshold rule in the ablation)
  std::uint64_t seed = 1;  ///< first seed; run k uses seed + k
  std::vector<std::string> estimators{"ticsync+",      "maxsep",  "switching", "kalman",
                                      "least-squares", "midpoint"};  ///< make_estimator names
  double hours = 1;  ///< ablation only: length of the quiet runs, h
  /// "" or a message naming the first bad field.
  std::string validate() const;
};

/// One scenario x estimator, averaged over the seeds.
struct ScenarioStudyRow {
  std::string scenario, description, estimator;
  std::size_t seeds = 0;
  double mean_abs_error_us = 0;  ///< mean over the seeds of each run's mean |error| after warm-up
  double p95_abs_error_us = 0;   ///< the same for the 95th percentile
  double max_abs_error_us = 0;   ///< worst over the seeds
  double bound_coverage = 0;     ///< mean over runs with a bound; NaN if none had one
  bool detects = false;          ///< the estimator reports upsets (TICSync+)
  bool has_upsets = false;       ///< the scenario has steps, skew changes or drifts
  std::size_t false_alarms = 0;
  std::vector<double> detection_delays_s;  ///< sorted when detects && has_upsets
  std::size_t missed = 0;
};

/// Throws std::invalid_argument naming the field if the options do not validate. `progress`
/// gets (runs done, runs in all).
std::vector<ScenarioStudyRow> run_scenario_study(const ScenarioStudyOptions& options,
                                                 const MonteCarloProgress& progress = {});

/// One threshold rule of TICSync+ over the seeds: long quiet runs, the same with the network
/// slowing x4 halfway, and detection of 50 and -20 PPM frequency changes.
struct AblationRow {
  std::string thresholds;
  std::size_t false_alarms_quiet = 0, false_alarms_load_x4 = 0;
  double mean_delay_s = 0, worst_delay_s = 0;  ///< of the detected skew changes
  std::size_t missed = 0;
};

/// The table-8.1 (N) and eq-7.52 (N-1) forms at two confidences and with window delay
/// scaling (the default). Uses seeds, seed and hours; throws std::invalid_argument naming the
/// field if they are not > 0.
std::vector<AblationRow> run_threshold_ablation(const ScenarioStudyOptions& options,
                                                const MonteCarloProgress& progress = {});

}  // namespace chronoscan::sync
