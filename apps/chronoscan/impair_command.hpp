#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `impair` (the user-space UDP impairment relay) under `sync`.
void add_impair_command(CLI::App& sync);

}  // namespace chronoscan::cli
