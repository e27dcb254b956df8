// Every estimator by name, for the CLI, the benchmarks and the demo.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/sync/estimator.hpp"

namespace chronoscan::sync {

/// Names accepted by make_estimator, TICSync+ first:
/// ticsync+, maxsep, moon, midpoint, least-squares, kalman, switching, batch-lp.
const std::vector<std::string>& estimator_names();

/// A new estimator with default options, or nullptr for an unknown name.
std::unique_ptr<ClockEstimator> make_estimator(std::string_view name);

/// "a, b, c" of estimator_names(), for messages.
std::string estimator_name_list();

}  // namespace chronoscan::sync
