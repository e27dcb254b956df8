// Named simulation settings: the network of the network tests, the thesis's chapter-8
// setting, and the upset scenarios of sec. 8.2 used by `chronoscan sync scenarios`, the
// tests and docs/results.md.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::sync {

/// A robot LAN: Weibull(k = 2.52, lambda = 350 us) excess over 0.5 ms each way, 10 Hz,
/// client skew 100 PPM and offset 250 ms.
SimulationOptions lan_scenario(std::uint64_t seed, double seconds);
/// The thesis's chapter-8 setting: as lan_scenario at 5 Hz with a 5 ms minimum delay each
/// way, so that 8 ms resets are smaller than the corridor (2 delta = 10 ms).
SimulationOptions thesis_scenario(std::uint64_t seed, double seconds);
/// The bank of the thesis's figures: 4 estimators at 4, 8, 16 and 32 s (5 Hz).
TicSyncPlusOptions thesis_bank();

struct NamedScenario {
  std::string name;
  std::string description;
  SimulationOptions options;
  double warmup_s = 10;        ///< errors are summarised from here on
  TicSyncPlusOptions ticsync;  ///< the bank TICSync+ runs with in this scenario
};

std::vector<NamedScenario> standard_scenarios();

/// The estimator `name` configured for the scenario (TICSync+ gets its bank options).
std::unique_ptr<ClockEstimator> make_scenario_estimator(const std::string& name,
                                                        const NamedScenario& scenario);

}  // namespace chronoscan::sync
