#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `serve`, `client`, `query`, `restamp` and `loadgen` under `sync`.
void add_net_commands(CLI::App& sync);

}  // namespace chronoscan::cli
