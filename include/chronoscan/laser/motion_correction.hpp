// Point clouds from a moving platform (thesis sec. 4.1): a capture's points re-projected
// with a trajectory corrected for roll, pitch and yaw slip, each point at its own time.
// Stages (motion_correction.cpp): prepare (sub-clouds, subclouds.hpp) -> planes per
// sub-cloud (scan_lines.hpp, scan_planes.hpp) -> roll and pitch per sub-cloud
// (verticality.hpp) -> yaw slip across sub-clouds (yaw_slip.hpp) -> smoothing
// (smoothing.hpp) -> the corrected trajectory, eq. (4.9) -> re-projection. With passes > 1
// the stages from the planes on run again on sub-clouds built with the previous pass's
// corrected trajectory, which removes the motion within a half nod (a turn's slip, a roll
// rate) that biases the planes of the first pass.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/scan_lines.hpp"
#include "chronoscan/laser/scan_planes.hpp"
#include "chronoscan/laser/smoothing.hpp"
#include "chronoscan/laser/subclouds.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "chronoscan/laser/verticality.hpp"
#include "chronoscan/laser/yaw_slip.hpp"

namespace chronoscan::laser {

struct CorrectionOptions {
  PointOptions points;
  SubCloudOptions subclouds;
  LineOptions lines;
  PlaneOptions planes;
  VerticalityOptions tilt;
  YawOptions yaw;
  SmoothingOptions tilt_smoothing;  ///< roll(t), pitch(t)
  /// The yaw correction theta(t) (pairs: omega(t)); knots every 0.6 s (about T_S): the
  /// tracks' theta_k are already regularised, and slip changes within a turn.
  SmoothingOptions yaw_smoothing{SmoothingMethod::kSpline, 4, 0.6, -1};
  bool correct_tilt = true;     ///< estimate roll and pitch (else zero)
  bool correct_yaw = true;      ///< estimate yaw slip (else the odometry's heading)
  bool extrapolate_yaw = true;  ///< theta(t) continued at its end rates before the first
                                ///< and after the last sub-cloud's mid time (else held),
                                ///< then anchored at theta = 0 at the capture's start
  double trajectory_hz = 100;   ///< sample rate of the corrected trajectory, Hz
  std::size_t passes = 2;       ///< estimation passes (>= 1; thesis: 1): each after the
                                ///< first re-extracts the planes with the previous pass's
                                ///< corrected trajectory (the motion within a half nod)
  double max_unobservable_fraction = 0.5;  ///< more sub-clouds than this without roll (or
                                           ///< pitch) information: a warning, and that axis
                                           ///< is held at zero
  double max_unobservable_gap_s = 2;       ///< a stretch longer than this of sub-clouds without
                                           ///< roll (or pitch) information: a warning naming it
                                           ///< (the axis is interpolated across it), s
  int threads = 0;                         ///< 0 = all cores

  /// Empty if usable; else a message naming the first bad field (nested options' fields
  /// prefixed, e.g. "lines.min_points: ...").
  std::string validate() const;
};

/// The thesis's configuration: polynomial smoothing of degree 4, yaw by pairs (eq. 4.8),
/// lambda = 1, one pass.
CorrectionOptions thesis_correction_options();

struct SubCloudEstimate {
  double t_begin_s = 0, t_mid_s = 0, t_end_s = 0;
  std::size_t points = 0, lines = 0, planes = 0;
  VerticalityResult tilt;  ///< raw per-sub-cloud estimate (before smoothing)
  std::size_t yaw_matches = 0;
  double yaw_correction_rad = 0;  ///< theta_k before smoothing
  double yaw_rate_rad_s = 0;      ///< omega_k before smoothing
};

struct CorrectionTimings {
  double prepare_s = 0, planes_s = 0, tilt_s = 0, yaw_s = 0, smooth_s = 0, reproject_s = 0;
  double total_s = 0;
};

struct CorrectionResult {
  Trajectory odometry;   ///< the odometry's planar trajectory (roll = pitch = 0)
  Trajectory corrected;  ///< 6-DOF T_world_vehicle at trajectory_hz over the capture
  std::vector<SubCloudEstimate> subclouds;
  /// Radians over time. yaw_correction is theta(t) over the capture (anchored at 0 at its
  /// start), a dense near-interpolating spline through the smoothed (tracks) or integrated
  /// (pairs) estimate whatever yaw_smoothing's method.
  SmoothSeries roll, pitch, yaw_correction;
  cloud::PointCloud before;  ///< points in the world frame by the odometry
  cloud::PointCloud after;   ///< the same points by the corrected trajectory
  bool roll_observable = true, pitch_observable = true;  ///< over the capture
  std::vector<std::string> warnings;  ///< e.g. "roll unobservable in 80% of sub-clouds: ..."
  CorrectionTimings timings;
};

/// Throws std::invalid_argument for invalid options or a calibration generate_points
/// refuses, std::runtime_error if the odometry does not cover the capture or the capture has
/// fewer than 2 sub-clouds. Progress ("correct", sub-clouds done) goes to `log`.
CorrectionResult correct_capture(const RawLog& log, const LaserCalibration& calibration,
                                 const Odometry& odometry, const CorrectionOptions& options = {},
                                 common::LogSink* log_sink = nullptr);

/// The same on a prepared input (the evaluation prepares once and corrects with several
/// option sets).
CorrectionResult correct_motion(const MotionInput& input, const Odometry& odometry,
                                const CorrectionOptions& options = {},
                                common::LogSink* log_sink = nullptr);

/// Eq. (4.9): the odometry's increments re-integrated with the heading corrected by
/// theta(t), roll(t) and pitch(t) applied; poses at `hz` over [t0, t1]. Position increments
/// are the odometry's, turned by the accumulated correction.
Trajectory corrected_trajectory(const Odometry& odometry, const SmoothSeries& roll,
                                const SmoothSeries& pitch, const SmoothSeries& yaw_correction,
                                double t0_s, double t1_s, double hz);

/// p_world = T(t_i) p_i for every point of `vehicle` (times required); viewpoints moved too.
cloud::PointCloud reproject(const cloud::PointCloud& vehicle, const Trajectory& trajectory,
                            int threads = 0);

}  // namespace chronoscan::laser
