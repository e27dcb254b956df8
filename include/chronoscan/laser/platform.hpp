// A simulated skid-steer platform for the moving-platform experiments (thesis sec. 4.1): a
// trajectory at 0.3-1 m/s with turns and direction changes, yaw slip that varies over time
// (gravel), roll and pitch oscillations of a few degrees, and the wheel odometry a robot
// would log at its own rate -- integrated from noisy wheel speeds that know nothing of the
// slip, roll or pitch. The truth (6-DOF T_world_vehicle over time) is kept apart from what
// an algorithm may see (the odometry). Roll and pitch are named as in trajectory files:
// roll about the vehicle's x axis (right), pitch about its y axis (forward), R = Rz(yaw)
// Ry(pitch) Rx(roll).
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

struct PlatformSpec {
  double seconds = 20;     ///< length of the run, s (poses cover [-margin, seconds + margin])
  double margin_s = 1;     ///< extra truth and odometry before 0 and after `seconds`, s
  double speed_mps = 0.5;  ///< cruising speed, m/s
  std::uint64_t seed = 1;
  double mean_segment_s = 4;          ///< straight runs and turns last about this long, s
  double turn_rate_deg_s = 25;        ///< commanded yaw rate in a turn, deg/s
  double reverse_probability = 0.15;  ///< chance that a straight run is driven backwards
  double arena_radius_m = 10;         ///< turns steer back towards the origin beyond this, m
  // Skid-steer slip on gravel: the true yaw rate is (1 - s(t)) x the wheels' yaw rate plus
  // a random slip rate r(t); s and r are Ornstein-Uhlenbeck processes.
  double slip_fraction_mean = 0.15;    ///< mean of s
  double slip_fraction_sigma = 0.05;   ///< standard deviation of s
  double slip_rate_sigma_deg_s = 1.0;  ///< standard deviation of r, deg/s
  double slip_correlation_s = 2;       ///< correlation time of s and r, s
  // Roll and pitch: a static tilt (the ground's slope) plus two sinusoids per axis.
  double tilt_offset_deg = 1.0;     ///< each axis' static part drawn from +- this, deg
  double tilt_amplitude_deg = 2.0;  ///< each sinusoid's amplitude drawn from [0.5, 1] x this
  double tilt_min_hz = 0.05;        ///< sinusoid frequencies drawn from [min, max], Hz
  double tilt_max_hz = 0.15;
  // The odometry.
  double odometry_hz = 50;          ///< sample rate of the logged odometry, Hz
  double speed_noise = 0.02;        ///< relative Gaussian noise on each wheel-speed sample
  double speed_scale_error = 0.01;  ///< the wheel radius' relative error (drawn +- this)
  double omega_noise_deg_s = 0.3;   ///< Gaussian noise on each wheel yaw-rate sample, deg/s
  double truth_hz = 200;            ///< sample rate of the true trajectory, Hz

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct PlatformRun {
  Trajectory truth;   ///< true T_world_vehicle, 6-DOF, at truth_hz
  Odometry odometry;  ///< what the robot logs (with v and omega), at odometry_hz
  // The truth's parts, for reports: at the truth's times.
  std::vector<double> yaw_slip_rate_rad_s;  ///< true yaw rate minus the wheels' yaw rate
};

/// The run starts at the origin heading along world +y (yaw = 90 degrees), odometry and
/// truth agreeing at t = 0. Throws std::invalid_argument if spec.validate() is not empty.
PlatformRun simulate_platform(const PlatformSpec& spec);

}  // namespace chronoscan::laser
