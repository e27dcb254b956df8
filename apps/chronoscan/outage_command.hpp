#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `outage` (the server-outage measurement, net/outage_experiment.hpp) under `sync`.
void add_outage_command(CLI::App& sync);

}  // namespace chronoscan::cli
