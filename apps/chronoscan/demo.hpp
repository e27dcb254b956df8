#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `demo`.
void add_demo_command(CLI::App& app);

}  // namespace chronoscan::cli
