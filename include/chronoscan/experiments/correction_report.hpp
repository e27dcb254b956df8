// The moving-platform correction's report (thesis sec. 4.1), as `chronoscan laser correct`
// writes it (--json) and prints it: sub-clouds, the per-sub-cloud estimates, observability,
// warnings, timings and the corrected trajectory's final pose beside the odometry's.
#pragma once

#include <string>

#include "chronoscan/laser/motion_correction.hpp"

namespace chronoscan::experiments {

/// What the report records about where the result came from (all optional).
struct CorrectionReportContext {
  std::string capture;                                ///< the raw log's path
  std::string calibration;                            ///< the calibration file
  std::string odometry;                               ///< the odometry CSV
  std::string output;                                 ///< the corrected cloud's path
  const laser::CorrectionOptions* options = nullptr;  ///< recorded: smoothing, yaw mode, lambda
};

/// JSON text (2-space indent, trailing newline) with "format": "chronoscan-correction-report":
/// "inputs", "options", "subclouds" (count), "points", "planes" (total), "estimates" (one
/// object per sub-cloud: times, points, lines, planes, roll_deg, pitch_deg, alpha,
/// roll/pitch information and observability, yaw_matches, yaw_correction_deg,
/// yaw_rate_deg_s, and the smoothed roll/pitch at its mid time), "observability"
/// ({"roll", "pitch", "roll_unobservable_subclouds", "pitch_unobservable_subclouds"}),
/// "ranges" (min/max of the smoothed roll_deg, pitch_deg and yaw_rate_deg_s), "warnings",
/// "timings" (seconds per stage), "final_pose" ({"t_s", "corrected": {x_m, y_m, z_m,
/// roll_deg, pitch_deg, heading_deg}, "odometry": {...}, "heading_change_deg",
/// "position_change_m"}; heading = the forward axis' yaw from world +x, as in odometry.hpp;
/// null without a corrected trajectory).
std::string correction_report_json(const laser::CorrectionResult& result,
                                   const CorrectionReportContext& context = {});

/// The short summary `laser correct` prints: sub-clouds, planes, the roll, pitch and
/// yaw-slip ranges, observability, warnings and timings (newline-terminated lines).
std::string correction_summary(const laser::CorrectionResult& result);

}  // namespace chronoscan::experiments
