// A simulated capture from the moving skid-steer platform (thesis sec. 4.1): the nodding
// laser of simulator.hpp driven along platform.hpp's true trajectory, with what the robot
// logs (the raw log and its wheel odometry) kept apart from the truth (the 6-DOF trajectory,
// the calibration, the noise-free points).
#pragma once

#include <string>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/platform.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {

struct MovingCapture {
  SimulatedCapture capture;   ///< the log and its truth (points in the world frame)
  SimulationOptions options;  ///< what the simulator ran (trajectory = platform.truth)
  PlatformRun platform;       ///< the true trajectory and the odometry
  /// The TRUE calibration: timing (pairing, first scan ID, offset, encoder latency, the
  /// capture's fingerprint), mechanics and T_vehicle_nodder, as the simulator used them.
  LaserCalibration calibration;
};

/// The calibration a simulated capture was made with, from its truth: timing (pairing, first
/// scan ID, offset, encoder latency, the log's fingerprint) and mechanics; the mount is the
/// log header's. Its point times agree with the simulator's host clock (moving_capture.cpp).
LaserCalibration true_calibration(const SimulatedCapture& capture);

/// The spec's scene, seed, timing, mode etc. as `laser simulate` uses them
/// (simulation_options(spec)), with the trajectory replaced by platform.truth (spec.trajectory
/// and spec.speed_mps are ignored). platform.seconds and platform.seed are taken from
/// spec.seconds and spec.seed unless the caller changed them from PlatformSpec's defaults.
/// The capture covers [0, spec.seconds] (the log starts within encoder_lead_s of 0); the
/// platform's truth and odometry cover [-margin_s, seconds + margin_s] on the same clock.
/// Throws std::invalid_argument for an invalid spec (naming the field), std::runtime_error
/// for a scene file that cannot be read.
MovingCapture simulate_moving_capture(const CaptureSpec& spec, const PlatformSpec& platform);

/// DIR/ as write_capture() writes it, plus odometry.csv (what the robot logs, odometry.hpp),
/// truth_trajectory.csv (the true T_world_vehicle, trajectory.hpp's CSV) and
/// truth_calibration.json (format_calibration_json of m.calibration), all or nothing.
/// Throws std::runtime_error naming `dir` on failure.
void write_moving_capture(const std::string& dir, const MovingCapture& m, const CaptureSpec& spec);

}  // namespace chronoscan::laser
