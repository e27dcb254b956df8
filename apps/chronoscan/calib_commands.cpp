#include "calib_commands.hpp"

namespace chronoscan::cli {

void add_calib_commands(CLI::App& app) {
  auto* calib = app.add_subcommand(
      "calib", "laser-camera calibration with the truncated-pyramid target (thesis sec. 4.2)");
  calib->require_subcommand(1);
  add_calib_intrinsics_command(*calib);
  add_calib_pipeline_commands(*calib);
  add_calib_simulation_commands(*calib);
}

}  // namespace chronoscan::cli
