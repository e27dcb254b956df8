// `chronoscan laser evaluate-correction` (issue 16): seeded simulated skid-steer runs with
// truth (laser/moving_capture.hpp), each corrected by every method -- the raw odometry, the
// thesis's vertical-plane method (ours, and in the thesis's own configuration) and the ICP
// peers (icp_correction.hpp) -- on the same sub-clouds, scored against the truth: roll and
// pitch RMS error over time, the final yaw error, and the crispness of the re-projected cloud
// (RMS distance of its points to the true surfaces), beside the same cloud built from the
// true trajectory (the floor no method can beat).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/icp_correction.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/motion_correction.hpp"
#include "chronoscan/laser/platform.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::experiments {

/// The methods evaluate_correction knows, in report order.
/// "odometry", "planes" (ours: CorrectionOptions defaults), "planes-thesis"
/// (thesis_correction_options()), "icp-point-to-plane", "icp-gicp".
std::vector<std::string> correction_method_names();

/// IcpOptions with `method` and the settings tuned for it (correction_evaluation.cpp: a 3 x 3
/// grid of max_correspondence_m x voxel_m on tuning seeds 1000-1004, 20 s at 0.5 m/s in
/// "town", best mean of roll RMS + pitch RMS + final |yaw| error; docs/results.md).
IcpOptions tuned_icp_options(IcpMethod method);

struct CorrectionEvaluationOptions {
  std::size_t runs = 100;
  double seconds = 20;     ///< length of each run, s
  double seconds_max = 0;  ///< > seconds: each run's length drawn from [seconds, seconds_max]
  double speed_mps = 0.5;
  std::uint64_t seed = 1;  ///< run i uses seed + i
  std::string scene = "town";
  std::vector<std::string> methods = correction_method_names();
  laser::PlatformSpec platform;     ///< seconds, speed and seed are set per run
  laser::CaptureSpec capture;       ///< scene, seconds and seed are set per run
  laser::CorrectionOptions planes;  ///< "planes"
  /// The ICP peers' settings, each tuned with the same budget on seeds 1000-1004 (20 s,
  /// 0.5 m/s, town; tuned_icp_options). threads = 0 runs the peer on one thread (the runs go
  /// in parallel).
  IcpOptions icp_point_to_plane = tuned_icp_options(IcpMethod::kPointToPlane);
  IcpOptions icp_gicp = tuned_icp_options(IcpMethod::kGeneralized);
  std::string icp_peer;             ///< "" = chronoscan-icp-peers next to this executable
  double max_surface_range_m = 30;  ///< crispness over points up to this range
  int threads = 0;                  ///< runs in parallel (0 = all cores)
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct MethodScore {
  std::string method;
  bool ok = true;
  std::string message;      ///< why not ok (a peer failed, too few sub-clouds, ...)
  double roll_rms_deg = 0;  ///< RMS over the run of estimated minus true roll
  double pitch_rms_deg = 0;
  double yaw_final_abs_deg = 0;       ///< |heading error| at the end of the run
  double surface_rms_m = 0;           ///< RMS point-to-true-surface distance (tangent plane)
  double point_rms_m = 0;             ///< RMS distance to the point's true (noise-free) position
  double seconds = 0;                 ///< the method's own time (the peer's registration time)
  std::vector<std::string> warnings;  ///< e.g. unobservable roll/pitch
};

struct RunScore {
  std::uint64_t seed = 0;
  double seconds = 0, speed_mps = 0;
  std::size_t points = 0, subclouds = 0;
  double truth_surface_rms_m = 0;  ///< the cloud from the true trajectory
  double truth_point_rms_m = 0;
  std::vector<MethodScore> methods;  ///< in options.methods order
};

struct Quantiles {
  double p50 = 0, p95 = 0, mean = 0;
};

struct MethodSummary {
  std::string method;
  std::size_t runs_ok = 0, runs_failed = 0;
  Quantiles roll_rms_deg, pitch_rms_deg, yaw_final_abs_deg, surface_rms_m, point_rms_m, seconds;
  /// 1 - (this method's p50) / (odometry's p50), per figure (NaN without odometry).
  double roll_reduction = 0, pitch_reduction = 0, yaw_reduction = 0;
  std::size_t runs_with_warnings = 0;
};

struct CorrectionEvaluation {
  CorrectionEvaluationOptions options;
  std::vector<RunScore> runs;
  std::vector<MethodSummary> methods;
  Quantiles truth_surface_rms_m, truth_point_rms_m;
  bool icp_available = false;  ///< the peer executable was found
  std::string icp_peer;        ///< its path
  double seconds = 0;          ///< wall time of the whole evaluation
};

/// Throws std::invalid_argument for bad options (naming the field). ICP methods without the
/// peer executable are reported as not ok in every run (message says why), not thrown.
/// Progress ("runs") to `log`.
CorrectionEvaluation evaluate_correction(const CorrectionEvaluationOptions& options,
                                         common::LogSink* log = nullptr);

// The scoring, on its own (tests; other experiments).

/// Roll and pitch RMS error of `estimate` against `truth` over a uniform grid of `grid_hz` on
/// [0, seconds] (attitude by rpy_deg_from_rotation: roll about the vehicle's x, pitch about
/// its y; differences wrapped to [-180, 180]) and the heading error at t = seconds:
/// roll_rms_deg, pitch_rms_deg and yaw_final_abs_deg of the result (`method` and the
/// crispness fields are left as they are). Throws std::invalid_argument for an empty
/// trajectory or seconds <= 0.
MethodScore score_trajectory(const laser::Trajectory& estimate, const laser::Trajectory& truth,
                             double seconds, double grid_hz = 20);

/// What a re-projected cloud is scored against, per point of the prepared vehicle cloud
/// (laser::MotionInput::vehicle): its true noise-free position and the true surface's normal
/// there (laser::raycast_hit from the true origin towards the true point), or not scored
/// (no truth entry by scan_id/beam, a mixed return, a true range beyond max_range_m, or a
/// ray that finds no surface).
struct SurfaceTruth {
  std::vector<char> scored;         ///< per vehicle point: 1 if scored
  std::vector<laser::Vec3> point;   ///< true position (world), where scored
  std::vector<laser::Vec3> normal;  ///< unit true surface normal (world), where scored
  std::size_t points = 0;           ///< scored points
};
/// Throws std::invalid_argument if `vehicle` lacks the scan_id/beam properties.
SurfaceTruth surface_truth(const cloud::PointCloud& vehicle, const laser::TruePoints& truth,
                           const laser::Scene& scene, double max_range_m);

struct SurfaceScore {
  double surface_rms_m = 0;  ///< RMS of |(p - p_true) . n_true| over the scored points
  double point_rms_m = 0;    ///< RMS of |p - p_true|
  std::size_t points = 0;
};
/// `world` is the vehicle cloud re-projected (laser::reproject: same points, same order).
/// NaN figures when nothing is scored. Throws std::invalid_argument on a size mismatch.
SurfaceScore score_surface(const cloud::PointCloud& world, const SurfaceTruth& truth);

/// p50 and p95 (linear interpolation between order statistics) and the mean of `values`;
/// NaN for an empty sample.
Quantiles quantiles(std::vector<double> values);

/// The evaluation as JSON text (2-space indent, trailing newline): options, per method
/// summaries ({"roll_rms_deg": {"p50","p95","mean"}, "pitch_rms_deg", "yaw_final_abs_deg",
/// "surface_rms_m", ...}), "truth_surface_rms_m", and every run.
std::string correction_evaluation_json(const CorrectionEvaluation& evaluation);
/// The summary table, as the CLI prints it.
std::string correction_evaluation_table(const CorrectionEvaluation& evaluation);

}  // namespace chronoscan::experiments
