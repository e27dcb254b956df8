#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// Registers `sync simulate|replay|bounds|scenarios` on the top-level app.
void add_sync_commands(CLI::App& app);

}  // namespace chronoscan::cli
