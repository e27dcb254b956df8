// `chronoscan calib ...`: laser-camera calibration (thesis sec. 4.2) -- intrinsics from
// chessboards, the target in laser data and images, the extrinsics, colouring, simulated
// sessions and their evaluation against the chessboard plane method.
#pragma once

#include <CLI/CLI.hpp>

namespace chronoscan::cli {

void add_calib_commands(CLI::App& app);
/// `calib intrinsics` (calib_intrinsics_command.cpp).
void add_calib_intrinsics_command(CLI::App& calib);
/// `calib target-laser`, `target-image`, `extrinsics`, `colourize` (calib_pipeline_commands.cpp).
void add_calib_pipeline_commands(CLI::App& calib);
/// `calib simulate`, `calib evaluate` (calib_simulation_commands.cpp).
void add_calib_simulation_commands(CLI::App& calib);

}  // namespace chronoscan::cli
