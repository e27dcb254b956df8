// Wheel odometry as a robot logs it: planar poses (and optionally the body velocities they
// were integrated from) at the odometry's own rate, stamped in the laser's host clock (or
// mapped into it with `chronoscan sync restamp`). CSV format (docs/laser-formats.md,
// "Odometry files"):
//   t,x,y,yaw            or            t,x,y,yaw,v,omega
// seconds, metres, metres, radians, m/s (forward), rad/s (anticlockwise about +z); one
// sample per line after that header, strictly increasing t; '#' starts a comment line.
// The pose is T_world_vehicle with the vehicle's forward axis (+y of the vehicle frame,
// nodder.hpp) at heading `yaw` measured from the world +x axis, as ROS's odometry gives it:
// the vehicle frame is turned by yaw - 90 degrees about +z (forward along world +x at
// yaw = 0 means the vehicle's +y points along world +x).
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

class OdometryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OdometrySample {
  double t_s = 0;
  double x_m = 0, y_m = 0;
  double yaw_rad = 0;        ///< heading of the forward axis from world +x (unwrapped in memory)
  double v_mps = NAN;        ///< forward speed (negative when reversing); NaN = not logged
  double omega_rad_s = NAN;  ///< yaw rate; NaN = not logged
};

struct Odometry {
  std::vector<OdometrySample> samples;  ///< strictly increasing t_s

  bool empty() const { return samples.empty(); }
  /// True if every sample carries v and omega.
  bool has_velocities() const;
};

/// T_world_vehicle of the planar pose (x, y, heading yaw of the forward axis +y), z = 0.
Isometry3 planar_pose(double x_m, double y_m, double yaw_rad);
/// The heading (yaw of the forward axis, radians in (-pi, pi]) of T_world_vehicle's rotation.
double heading_rad(const Eigen::Matrix3d& R_world_vehicle);

/// The odometry as a Trajectory of planar poses (roll = pitch = 0, z = 0), one per sample.
/// Throws std::invalid_argument for an empty odometry.
Trajectory odometry_trajectory(const Odometry& odometry);

/// Errors (OdometryError) name `source_name` and the line. Yaw is unwrapped on reading
/// (consecutive samples differ by less than pi).
Odometry parse_odometry_csv(std::string_view text, std::string_view source_name);
Odometry read_odometry_csv(const std::string& path);
/// `t,x,y,yaw` (or with `,v,omega` when has_velocities()), %.17g numbers.
std::string format_odometry_csv(const Odometry& odometry);

}  // namespace chronoscan::laser
