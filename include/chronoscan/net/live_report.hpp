// The reports of `chronoscan sync experiment` (live_experiment.hpp): the results as JSON
// and the table the CLI prints.
#pragma once

#include <string>

#include "chronoscan/net/live_experiment.hpp"

namespace chronoscan::net {

/// results.json: per client the errors at 5/10/60 s, maxima, coverage and detections; the
/// chrony comparison (indented by 2, ending in '\n').
std::string live_json(const LiveResult& result);
/// The table per client, its detections and the chrony line (each line ending in '\n').
std::string live_table(const LiveResult& result);

}  // namespace chronoscan::net
