// `calib evaluate` (docs/calib.md, "Evaluation"): the thesis's target method (sec. 4.2) and
// the chessboard plane method (Zhang and Pless 2004, the peer) on the same seeded simulated
// sessions -- same rig, noise and poses -- scored against the truth. Per session: both methods
// trained on the first poses - test_poses poses from the rough guess; their error against the
// true T_camera_laser and whether the reported covariance covers it; the test-set reprojection
// error of sec. 4.2.6 (both methods scored on the target's held-out corners); the same for
// fewer poses (pose_counts); convergence from far starts; and the locators' corner errors.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/calib/session.hpp"
#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/common/log.hpp"

namespace chronoscan::calib {

struct CalibEvaluationOptions {
  int sessions = 100;
  int poses = 18;          ///< per session (replaces spec.poses)
  int test_poses = 4;      ///< the last poses are the test set (sec. 4.2.6: 14 train / 4 test)
  std::uint64_t seed = 1;  ///< session i is simulated with seed + i
  SessionSpec spec;        ///< the rig, noise and pose distribution
  std::vector<int> pose_counts{6, 10, 18};  ///< the scaling table: train on the first P poses
  int convergence_starts = 100;             ///< start j perturbs session (j mod sessions)'s truth
  double start_rotation_deg = 20;      ///< starts turned by up to this about a random axis, deg
  double start_translation_m = 0.2;    ///< and moved by up to this per axis, m
  double success_rotation_deg = 0.01;  ///< a start succeeds within this of the good solution
  double success_translation_m = 0.001;
  SessionLocatorOptions locator;
  RansacPlaneOptions board_ransac;  ///< the plane method's board plane in the laser crop
  unsigned threads = 0;             ///< 0 = all cores

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// One method trained on one set of poses, against the truth.
struct MethodRun {
  bool converged = false;
  std::string message;
  Isometry3 T_camera_laser = Isometry3::Identity();
  double rotation_error_deg = NAN, translation_error_m = NAN;
  double mahalanobis2 = NAN;            ///< delta^T Cov^-1 delta (chi-square, 6 dof)
  std::array<bool, 6> within_1sigma{};  ///< |delta_i| <= sqrt(Cov_ii)
  std::vector<Vec2> test_errors_px;     ///< on the target's test corners
  double test_rms_px = NAN;
  Vec2 test_mean_px{NAN, NAN};
};

struct SessionResult {
  std::uint64_t seed = 0;
  std::string error;  ///< the session could not be simulated (then nothing else is set)
  int target_poses_found = 0, board_poses_found = 0;
  std::vector<std::string> pose_failures;               ///< "pose 3: laser: ..."
  MethodRun target, plane;                              ///< trained on poses - test_poses poses
  std::vector<std::array<MethodRun, 2>> by_pose_count;  ///< {target, plane} per pose_counts
  std::vector<Vec3> laser_corner_errors_m;              ///< located - true, every found corner
  std::vector<Vec2> image_corner_errors_px;
  /// Convergence starts run on this session: per start, {target ok, plane ok}.
  std::vector<std::array<bool, 2>> starts;
  double simulate_seconds = 0, observe_seconds = 0, solve_seconds = 0;
};

/// A method's figures over the sessions (errors over the converged ones).
struct MethodSummary {
  double rotation_error_deg_p50 = NAN, rotation_error_deg_p95 = NAN;
  double translation_error_m_p50 = NAN, translation_error_m_p95 = NAN;
  double test_rms_px = NAN;  ///< over every test corner of every session
  Vec2 test_mean_px{NAN, NAN};
  double test_rms_px_p95 = NAN;             ///< of the per-session test RMS
  double covariance_coverage = NAN;         ///< fraction with d^2 <= chi2_6(0.95) = 12.59
  std::array<double, 6> coverage_1sigma{};  ///< per axis (expected 0.683)
  double converged_fraction = NAN;
  double convergence_success = NAN;  ///< of the far starts
};

struct PoseCountRow {
  int poses = 0;
  std::array<MethodSummary, 2> methods;  ///< {target, plane}; errors and converged fraction
};

struct DetectionSummary {
  double target_found_fraction = NAN, board_found_fraction = NAN;  ///< of all poses
  double laser_corner_rms_mm = NAN;
  Vec3 laser_corner_mean_mm{NAN, NAN, NAN};
  double image_corner_rms_px = NAN;
  Vec2 image_corner_mean_px{NAN, NAN};
};

struct CalibEvaluation {
  CalibEvaluationOptions options;
  std::vector<SessionResult> sessions;
  std::array<MethodSummary, 2> methods;  ///< {target, plane}
  std::vector<PoseCountRow> pose_count_table;
  DetectionSummary detection;
  std::size_t failed_sessions = 0;
  double seconds = 0;  ///< wall time of the whole evaluation
};

inline constexpr double kChi2Dof6P95 = 12.5916;  ///< chi-square 95 % quantile, 6 dof

/// Runs every session (in parallel); progress ("calib evaluate", sessions) goes to `log`.
/// Throws std::invalid_argument for invalid options.
CalibEvaluation evaluate_calibration_methods(const CalibEvaluationOptions& options,
                                             common::LogSink* log = nullptr);
/// {"options", "target", "plane", "pose_counts", "detection", "sessions"} (2-space JSON text,
/// no trailing newline); per method rotation_error_deg_p50, _p95, translation_error_m_p50,
/// _p95, test_rms_px, test_mean_px [x, y], covariance_coverage, converged_fraction, ...
std::string calib_evaluation_json(const CalibEvaluation& evaluation);
/// The summary table as the CLI prints it.
std::string calib_evaluation_report(const CalibEvaluation& evaluation);

}  // namespace chronoscan::calib
