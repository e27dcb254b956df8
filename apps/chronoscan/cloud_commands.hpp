#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

/// `chronoscan cloud info|normals|mesh|compare|evaluate`.
void add_cloud_commands(CLI::App& app);

}  // namespace chronoscan::cli
