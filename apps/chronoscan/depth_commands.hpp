#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// `chronoscan depth synth|densify|eval`.
void add_depth_commands(CLI::App& app);

}  // namespace chronoscan::cli
