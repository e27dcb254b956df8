// `laser evaluate` (docs/laser.md, "Evaluation"): the temporal and mechanical calibrations
// over many seeded simulated captures, checked against the truth. Each trial draws one set of
// hardware (the true nod limits) and two captures: the calibration room (timing +
// mechanics, a one-time step) and the survey (timing + points), each with its own offset.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/common/log.hpp"

namespace chronoscan::laser {

struct CalibrationEvaluationOptions {
  int trials = 100;
  std::uint64_t seed = 1;           ///< trial i uses seed + i
  double seconds = 10;              ///< the survey capture (timing + points), s
  std::string scene = "street";     ///< survey scene: built-in name or scene file
  double calibration_seconds = 30;  ///< the calibration-room capture (timing + mechanics), s
  std::string calibration_scene = "room";
  double max_offset_s = 0.04;   ///< true offsets drawn from +- this, s
  double jitter_min_s = 0.002;  ///< mean host jitter drawn from [min, max], s
  double jitter_max_s = 0.005;  ///< s
  std::vector<double> timing_errors_s{0.001, 0.005, 0.010, 0.020};  ///< the error table's rows

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// The temporal calibration of one capture against its truth.
struct TimingTrial {
  double true_offset_s = 0;
  int true_pairing = 0;
  double seconds = 0;  ///< run time of the calibration
  bool ok = false;
  std::string error;  ///< when !ok
  int pairing = 0;
  bool pairing_correct = false;
  double offset_error_s = 0;             ///< the continuous offset's (the result's) error
  double offset_timestamps_error_s = 0;  ///< from the time axes alone
  double offset_area_root_error_s = 0;   ///< at the area's root
  double area_margin = 0;                ///< runner-up |area| / best |area|
};

/// One row of the error table: points made with a known timing error, 5-10 m.
struct TimingErrorRow {
  double timing_error_s = 0;
  double rms_m = 0;
  double predicted_rms_m = 0;       ///< the thesis's r sin(tau dgamma/dt)
  double predicted_axis_rms_m = 0;  ///< r sin(theta) in place of r
};

struct CalibrationTrial {
  std::uint64_t seed = 0;
  double true_gamma_min_deg = 0, true_gamma_max_deg = 0;
  double simulation_seconds = 0;  ///< run time of both simulations
  TimingTrial calibration_capture, survey_capture;
  std::string error;  ///< a mechanical calibration failure ("mechanics: ...")
  bool mechanics_ran = false;
  double mechanics_seconds = 0;
  // Mechanics (when it succeeded).
  bool mechanics_ok = false;
  double gamma_min_deg = 0, gamma_max_deg = 0;
  double delta_error_deg = 0, delta_sigma_deg = 0, gamma_min_error_deg = 0;
  std::optional<double> stripe_delta_error_deg, stripe_gamma_min_error_deg;  ///< thesis method
  // Points of the survey (when the mechanics succeeded).
  double points_per_second = 0;
  double calibrated_rms_m = 0, range_noise_rms_m = 0;
  std::size_t points_5_10m = 0;
  int uncalibrated_pairing = 0;  ///< nearest-timestamp pairing (sec. 3.3.2)
  double uncalibrated_timing_error_s = 0;
  double uncalibrated_rms_m = 0, uncalibrated_predicted_rms_m = 0,
         uncalibrated_predicted_axis_rms_m = 0;
  std::vector<TimingErrorRow> timing_error_table;
};

/// median, 95th percentile and maximum of a sample (NaN when empty).
struct SampleStats {
  double median = NAN, p95 = NAN, max = NAN;
};

struct CalibrationSummary {
  std::size_t failures = 0;
  std::size_t timing_calibrations = 0;
  double pairing_correct_fraction = NAN;
  double offset_within_0_5ms_fraction = NAN;
  double offset_timestamps_within_0_5ms_fraction = NAN;
  SampleStats offset_abs_error_s, offset_timestamps_abs_error_s, offset_area_root_abs_error_s;
  double delta_within_0_05deg_fraction = NAN;
  SampleStats delta_abs_error_deg, delta_sigma_deg, stripe_delta_abs_error_deg,
      stripe_gamma_min_abs_error_deg, gamma_min_abs_error_deg;
  double rms_ratio_within_1_5_fraction = NAN;
  SampleStats rms_ratio_calibrated_to_range_noise, uncalibrated_measured_to_predicted,
      uncalibrated_measured_to_predicted_axis;
  std::vector<TimingErrorRow> timing_error_table_5_10m;  ///< RMS over the trials
  double mean_simulation_seconds = NAN, mean_timing_calibration_survey_seconds = NAN,
         mean_mechanical_calibration_seconds = NAN;
  double points_per_second_median = NAN;
};

struct CalibrationEvaluation {
  CalibrationEvaluationOptions options;
  std::vector<CalibrationTrial> trials;
  CalibrationSummary summary;
};

/// Runs every trial; progress ("laser evaluate", trials done) goes to `log`. Throws
/// std::invalid_argument for invalid options.
CalibrationEvaluation evaluate_calibration(const CalibrationEvaluationOptions& options,
                                           common::LogSink* log = nullptr);
/// {"summary": {...}, "trials": [...]} (2-space JSON text, no trailing newline).
std::string evaluation_json(const CalibrationEvaluation& e);
/// The summary as the CLI prints it.
std::string evaluation_report(const CalibrationEvaluation& e);

}  // namespace chronoscan::laser
