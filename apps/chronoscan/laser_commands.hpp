// `chronoscan laser ...`: the nodding laser (thesis ch. 3) -- simulate, info,
// calibrate-timing, calibrate-mechanics, cloud, evaluate; and the moving platform (sec. 4.1,
// laser_motion_commands.hpp) -- correct, evaluate-correction, lines.
#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

void add_laser_commands(CLI::App& app);

}  // namespace chronoscan::cli
