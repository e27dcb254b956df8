// Plots of the nodding laser's calibrations (thesis ch. 3), as SVG text. Here rather than in
// the laser library, so that laser stays independent of chronoscan::plot.
#pragma once

#include <string>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::experiments {

/// Thesis fig. 3.6 as a plot: |signed area| against the trial offset, discrete pairings and
/// the continuous curve around the minimum.
std::string area_curve_svg(const laser::TimingCalibrationResult& r);
/// The mid-beam stripe under the nominal and the calibrated mechanics, and the cost curve.
std::string mechanics_svg(const laser::RawLog& log, const laser::LaserCalibration& cal,
                          const laser::MechanicalCalibrationResult& r);

}  // namespace chronoscan::experiments
