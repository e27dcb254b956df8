// A vehicle trajectory: T_world_vehicle at increasing times, interpolated (position
// linearly, attitude by slerp). CSV format (docs/laser-formats.md, "Trajectory files"):
//   t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg
// one pose per line after that header; '#' starts a comment line.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::laser {

class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Trajectory {
  std::vector<double> times_s;             ///< strictly increasing
  std::vector<Isometry3> T_world_vehicle;  ///< one per time

  bool empty() const { return times_s.empty(); }
  /// The pose at t, clamped to the first/last pose outside the covered interval.
  /// Throws std::invalid_argument on an empty trajectory.
  Isometry3 at(double t_s) const;
};

/// Straight-line motion along the vehicle's +y from the origin at `speed_mps`, sampled every
/// `step_s` over [t0_s, t1_s].
Trajectory straight_line_trajectory(double speed_mps, double t0_s, double t1_s,
                                    double step_s = 0.01);

/// Errors (TrajectoryError) name `source_name` and the line.
Trajectory parse_trajectory_csv(std::string_view text, std::string_view source_name);
Trajectory read_trajectory_csv(const std::string& path);
std::string format_trajectory_csv(const Trajectory& trajectory);

}  // namespace chronoscan::laser
