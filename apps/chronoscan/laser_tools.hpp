// Pieces of `chronoscan laser` shared by its commands and the demo: capture directories,
// reports, plots and the seeded evaluation over many simulated captures.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::cli {

/// What `laser simulate` is asked for, in user units; simulation_options() makes it concrete.
struct SimulationSpec {
  std::string scene = "room";  ///< built-in name or scene file
  double seconds = 10;
  double timing_offset_s = 0.027;
  std::uint64_t seed = 1;
  std::string mode = "0.25";  ///< "1" or "0.25"
  double range_sigma_m = 0.015;
  double laser_jitter_s = 0.003, encoder_jitter_s = 0.002;  ///< means of the exponential jitter
  double encoder_lead_s = 0.05;
  double drop_probability = 0.002;
  double gamma_min_deg = NAN, gamma_max_deg = NAN;  ///< NaN = nominal perturbed (seeded)
  bool nominal_mechanics = false;
  std::string trajectory;  ///< CSV; empty = none
  double speed_mps = 0;    ///< straight-line motion when no trajectory file
  double mount_height_m = 0.6;
  double nod_phase = NAN;     ///< NaN = drawn from the seed
  double nod_period_s = NAN;  ///< NaN = 1.2 s +- 2 %, drawn from the seed (a free-running motor)
};

/// Throws Error for a bad scene, trajectory or option.
laser::SimulationOptions simulation_options(const SimulationSpec& spec);

/// DIR/raw.cslog, truth.json, truth_points.ply, truth_poses.csv, scene.txt, all or nothing.
void write_capture(const std::string& dir, const laser::SimulatedCapture& capture,
                   const laser::SimulationOptions& options, const SimulationSpec& spec);
nlohmann::json truth_json(const laser::SimulatedCapture& capture,
                          const laser::SimulationOptions& options, const SimulationSpec& spec);

/// DIR/raw.cslog for a directory, else the path itself.
std::string log_path(const std::string& input);
/// Reads a raw log; a RawLogError becomes Error; a truncated tail is noted on stderr.
laser::RawLog load_log(const std::string& path, laser::RawLogReadStats* stats);
void write_calibration_or_throw(const std::string& path, const laser::LaserCalibration& cal);

nlohmann::json timing_report_json(const laser::TimingCalibrationResult& r);
nlohmann::json mechanics_report_json(const laser::MechanicalCalibrationResult& r);
/// Thesis fig. 3.6 as a plot: |signed area| against the trial offset, discrete pairings and
/// the continuous curve around the minimum.
std::string area_curve_svg(const laser::TimingCalibrationResult& r);
/// The mid-beam stripe under the nominal and the calibrated mechanics, and the cost curve.
std::string mechanics_svg(const laser::RawLog& log, const laser::LaserCalibration& cal,
                          const laser::MechanicalCalibrationResult& r);

/// `laser evaluate`: seeded captures with random offsets, jitter and mechanics.
struct EvaluationSpec {
  int trials = 100;
  std::uint64_t seed = 1;
  double seconds = 10;  ///< the survey capture (timing + points)
  std::string scene = "street";
  double calibration_seconds = 30;  ///< the calibration-room capture (timing + mechanics)
  std::string calibration_scene = "room";
  double max_offset_s = 0.04;
  double jitter_min_s = 0.002, jitter_max_s = 0.005;
  std::vector<double> timing_errors_s{0.001, 0.005, 0.010, 0.020};
};
/// Every trial and the summary (docs/laser.md, "Evaluation").
nlohmann::json evaluate_calibration(const EvaluationSpec& spec,
                                    const std::function<void(std::size_t)>& progress = {});
void print_evaluation(const nlohmann::json& evaluation);

}  // namespace chronoscan::cli
