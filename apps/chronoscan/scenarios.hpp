// The named upset scenarios of sec. 8.2 used by `chronoscan sync scenarios`, the demo
// and docs/results.md.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::cli {

struct NamedScenario {
  std::string name;
  std::string description;
  sync::SimulationOptions options;
  double warmup_s = 10;              ///< errors are summarised from here on
  sync::TicSyncPlusOptions ticsync;  ///< the bank TICSync+ runs with in this scenario
};

std::vector<NamedScenario> standard_scenarios();

/// The estimator `name` configured for the scenario (TICSync+ gets its bank options).
std::unique_ptr<sync::ClockEstimator> make_scenario_estimator(const std::string& name,
                                                              const NamedScenario& scenario);

}  // namespace chronoscan::cli
