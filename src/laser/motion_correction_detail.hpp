// The motion correction's stages and their state (internal header): motion_correction.cpp
// runs them in order, motion_correction_stages.cpp implements them.
#pragma once

#include <vector>

#include "chronoscan/laser/motion_correction.hpp"

namespace chronoscan::laser::detail {

/// One correction run (thesis sec. 4.1): every stage reads what the earlier ones left here.
struct CorrectionRun {
  const MotionInput& input;
  const Odometry& odometry;
  const CorrectionOptions& options;
  common::LogSink* log = nullptr;

  CorrectionResult result;
  Trajectory odometry_trajectory;  ///< the odometry's planar poses
  Trajectory points_trajectory;    ///< the sub-clouds' points by it (odometry, then corrected)
  double t0_s = 0, t1_s = 0;       ///< the points' time span
  std::vector<std::vector<ScanPlane>> planes;  ///< per sub-cloud, in its frame at t_mid
  YawSlipResult yaw;

  /// The odometry covers [t0, t1]; at least 2 sub-clouds (std::runtime_error otherwise).
  void check_input();
  /// Sec. 4.1.1: each sub-cloud's points at its mid time, lines, planes (in parallel).
  void extract_planes();
  /// Eqs. (4.4)-(4.7) per sub-cloud (in parallel).
  void estimate_tilts();
  /// Sec. 4.1.3: roll(t), pitch(t) through the observable samples; an axis unobservable in
  /// too many sub-clouds is held at zero with a warning.
  void smooth_tilt();
  /// Sec. 4.1.2: the vertical planes in the odometry's world frame, tilt removed, then
  /// estimate_yaw_slip.
  void estimate_yaw();
  /// theta(t): tracks smooth theta_k; pairs smooth omega_k and integrate it (the thesis).
  void smooth_yaw();
  /// Eq. (4.9): the corrected trajectory.
  void integrate();
  /// Another pass: the sub-clouds' points by the corrected trajectory, the estimates reset.
  void begin_pass();
  /// The before/after clouds.
  void reproject_clouds();
};

}  // namespace chronoscan::laser::detail
