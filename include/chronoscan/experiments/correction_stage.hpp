// `chronoscan demo`, stage 7: point clouds from a moving platform (thesis sec. 4.1) -- one
// simulated skid-steer run through the town scene with yaw slip and roll and pitch
// oscillations, corrected by the vertical-plane method, and scored with the raw odometry
// against the truth: roll and pitch RMS, the final heading error and the cloud's crispness
// (RMS distance to the true surfaces, beside the cloud from the true trajectory).
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"
#include "chronoscan/laser/motion_correction.hpp"

namespace chronoscan::experiments {

struct CorrectionStageOptions {
  double seconds = 20;     ///< length of the run, s
  double speed_mps = 0.5;  ///< the platform's cruising speed, m/s
  std::uint64_t seed = 7;
  std::string scene = "town";
  laser::CorrectionOptions correction;  ///< the method's options (defaults: ours)
  double max_surface_range_m = 30;      ///< crispness over points up to this range, m

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// Writes correction/corrected.ply, correction/before.ply, correction/corrections.svg (fig.
/// 4.6, with the truth), correction/{plan,oblique}_{before,after}.png (fig. 4.8) and
/// correction/report.json into `dir`; returns the table (.text) and the summary["correction"]
/// entry (.summary: "odometry" and "planes" with roll_rms_deg, pitch_rms_deg,
/// yaw_final_abs_deg, surface_rms_m; truth_surface_rms_m; the reductions; subclouds,
/// planes_found, points, warnings, correction_seconds). Throws std::invalid_argument for invalid
/// options, std::runtime_error if the run cannot be corrected.
StageReport run_correction_stage(const CorrectionStageOptions& o, common::StagedDirectory& dir,
                                 common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
