// `chronoscan laser ...` on a moving platform (thesis sec. 4.1): correct, evaluate-correction,
// lines, and `laser simulate --motion skid-steer`'s platform flags.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/platform.hpp"

namespace chronoscan::cli {

/// `laser correct`, `laser evaluate-correction`, `laser lines`.
void add_laser_motion_commands(CLI::App* laser);

/// `laser simulate`'s --motion and skid-steer platform flags (bound into `platform`).
struct MotionFlags {
  std::string motion = "none";  ///< none (the capture's own trajectory) or skid-steer
  laser::PlatformSpec platform;
  const CLI::Option* scene = nullptr;  ///< was --scene given (else skid-steer uses town)
  const CLI::Option* speed = nullptr;  ///< was --speed given (else the platform's speed)
};
/// Adds the flags to `simulate` (call after its --scene and --speed exist).
void add_motion_flags(CLI::App* simulate, MotionFlags& flags);
/// With --motion skid-steer: simulates the moving capture, writes `out` and prints (JSON with
/// `json_out`); returns false (doing nothing) without it.
bool run_motion_simulate(const MotionFlags& flags, laser::CaptureSpec spec, const std::string& out,
                         bool json_out);

}  // namespace chronoscan::cli
