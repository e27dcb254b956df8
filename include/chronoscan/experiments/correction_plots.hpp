// Pictures of the moving-platform correction (thesis sec. 4.1): fig. 4.6 (roll, pitch and
// yaw-slip rate over time, the raw per-sub-cloud estimates and the smoothed curves) as SVG,
// and fig. 4.8 (the cloud before and after the correction, in plan and oblique view) as PNG.
// Here rather than in the laser library, so that laser stays independent of chronoscan::plot.
#pragma once

#include <string>

#include "chronoscan/laser/motion_correction.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::experiments {

/// Fig. 4.6: three stacked panels sharing the time axis -- roll [deg], pitch [deg] and the
/// yaw correction's rate [deg/s] -- each with the per-sub-cloud estimates as points (those
/// the planes could not observe in grey) and the smoothed series as a line. With `truth` (a
/// simulated run's true T_world_vehicle), also the true roll, pitch and slip rate (dashed):
/// the slip rate is d/dt of the true heading minus the odometry's.
std::string correction_svg(const laser::CorrectionResult& result,
                           const laser::Trajectory* truth = nullptr);

struct CorrectionViewOptions {
  int width = 900;               ///< pixels
  int height = 700;              ///< pixels
  int splat = 1;                 ///< half size of each point's square, pixels
  double plan_min_z_m = 0.25;    ///< plan view: points lower than this (the ground) left out, m
  double clip_fraction = 0.005;  ///< extents and heights from the [f, 1-f] quantiles
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// Fig. 4.8's four pictures (PNG bytes). Before and after share one scale and one height
/// colour ramp per view, so that the pictures can be compared pixel for pixel.
struct CorrectionViews {
  std::string plan_before, plan_after;        ///< from above, world +y up
  std::string oblique_before, oblique_after;  ///< from above and behind-left
};

/// Throws std::invalid_argument for bad options or an empty before or after cloud.
CorrectionViews correction_views(const laser::CorrectionResult& result,
                                 const CorrectionViewOptions& options = {});

}  // namespace chronoscan::experiments
