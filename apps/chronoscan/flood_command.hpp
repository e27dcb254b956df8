#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `flood` (the rate-limit flood measurement, net/flood_experiment.hpp) under `sync`.
void add_flood_command(CLI::App& sync);

}  // namespace chronoscan::cli
