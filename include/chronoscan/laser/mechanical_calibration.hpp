// Mechanical calibration (thesis sec. 3.3.1): the nodder's elevation limits from a stationary
// capture facing a flat wall on a flat floor. Delta = gamma_max - gamma_min makes the wall's
// mid-beam stripe straight (least-squares line residual, hierarchical search); then gamma_min
// makes the floor's line horizontal. Wall and floor points are chosen by regions of the
// stripe under the starting mechanics (the thesis's GUI step) or proposed by RANSAC lines.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/stripe.hpp"

namespace chronoscan::laser {

/// A box in the stripe's (y, z) plane, metres, nodder frame, under the starting mechanics.
struct StripeRegion {
  double y_min = 0, y_max = 0, z_min = 0, z_max = 0;
  bool contains(double y, double z) const {
    return y >= y_min && y <= y_max && z >= z_min && z <= z_max;
  }
};

/// kStripe: the thesis's method, the mid-beam stripe's wall line and floor line. kPlane (beyond
/// the thesis): the stripe's result refined with every return of the beams within
/// band_half_width_deg of straight ahead, fitting the wall and floor planes -- hundreds of
/// times more returns, for a Delta within a few hundredths of a degree at 15 mm noise.
enum class MechanicsMethod { kStripe, kPlane };

struct MechanicalCalibrationOptions {
  MechanicsMethod method = MechanicsMethod::kPlane;
  double band_half_width_deg = 40;    ///< kPlane: beams used, degrees either side of 90
  NodderMechanics start;              ///< starting point; its voltages are replaced by
                                      ///< the encoder's observed extremes
  std::optional<StripeRegion> wall;   ///< none = RANSAC proposal
  std::optional<StripeRegion> floor;  ///< none = RANSAC proposal
  StripeOptions stripe{90, 0.3, 0.3, 31.9};
  double search_half_width_deg = 10;  ///< Delta searched in start +- this
  double tolerance_deg = 1e-4;        ///< final step of the hierarchical search
  double ransac_threshold_m = 0.08;   ///< inlier distance for the proposal
  int ransac_iterations = 400;
  double refine_threshold_m = 0.05;  ///< re-selection distance after the first fit
  bool range_space_residual = true;  ///< measure the wall residual along the rays (unbiased
                                     ///< under range noise); false = across the line (thesis)
  double end_trim_m = 0.2;           ///< leave out this much of each end of the wall stretch
  std::uint64_t seed = 1;

  /// Empty if usable; else a message naming the first bad field ("starting mechanics: ...").
  std::string validate() const;
};

struct MechanicalCalibrationResult {
  bool ok = false;
  std::string message;
  NodderMechanics mechanics;
  std::size_t wall_points = 0, floor_points = 0;
  double wall_rms_m = 0;            ///< wall residual at the optimum (along the rays for kPlane)
  double delta_sigma_deg = 0;       ///< kPlane: standard error of Delta from the fit
  double floor_tilt_start_deg = 0;  ///< the floor's slope under the starting mechanics
  std::vector<std::pair<double, double>> cost_curve;  ///< (Delta deg, wall SSE m^2), coarse level
  int levels = 0;                                     ///< hierarchical search levels
  std::vector<std::size_t> wall_selection, floor_selection;  ///< into the paired stripe points
};

/// `pairing_offset_scans` from the temporal calibration (encoder index of the first scan).
MechanicalCalibrationResult calibrate_mechanics(const RawLog& log, int pairing_offset_scans,
                                                const MechanicalCalibrationOptions& options = {});

/// Sum of squared perpendicular distances from the points to their least-squares line
/// (the smaller eigenvalue of the scatter matrix); 0 for fewer than 2 points.
double line_residual(const std::vector<double>& y, const std::vector<double>& z);

}  // namespace chronoscan::laser
