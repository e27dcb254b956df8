// Frames and the nodder's angle model (docs/laser.md, "Frames and sign conventions").
//
//  scanner frame S  origin at the mirror; beam at angle theta points along
//                   (cos theta, sin theta, 0): theta = 0 is the scanner's right (+x),
//                   90 degrees straight ahead (+y). The mirror turns theta from 0 to 180.
//  nodder frame N   x along the nod axis (to the right), y forward, z up at zero
//                   elevation; the scanner origin lies on the axis. Elevation gamma turns S
//                   about +x: p_N = Rx(gamma) p_S, so gamma > 0 tilts the fan upwards.
//  vehicle frame V  x right, y forward, z up (thesis sec. 3.3.2): p_V = T_vehicle_nodder p_N.
//  world frame W    p_W = T_world_vehicle(t) p_V, from a trajectory (trajectory.hpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "chronoscan/laser/raw_log.hpp"

namespace chronoscan::laser {

using Vec3 = Eigen::Vector3d;
using Isometry3 = Eigen::Isometry3d;

/// The mechanical calibration (sec. 3.3.1): the elevation limits and the encoder voltages
/// they correspond to. The encoder is linear: gamma(v) = gamma_min + (v - v_min) /
/// (v_max - v_min) * (gamma_max - gamma_min).
struct NodderMechanics {
  double gamma_min_deg = -26;  ///< elevation at the lowest point of the nod, degrees
  double gamma_max_deg = 44;   ///< elevation at the highest point, degrees
  double encoder_v_min = 0.5;  ///< encoder voltage at gamma_min, volts
  double encoder_v_max = 4.5;  ///< encoder voltage at gamma_max, volts

  double elevation_deg(double volts) const {
    return gamma_min_deg + (volts - encoder_v_min) / (encoder_v_max - encoder_v_min) *
                               (gamma_max_deg - gamma_min_deg);
  }
  /// Empty if finite with gamma_min < gamma_max and v_min != v_max; else a message.
  std::string validate() const;
};

/// The thesis's nominal nodder: +44 to -26 degrees, period 1.2 s (sec. 3.2).
inline NodderMechanics nominal_mechanics() { return {}; }

/// A point measured by a beam at angle theta with range r, with the nodder at elevation gamma,
/// in the nodder frame: Rx(gamma) (r cos theta, r sin theta, 0).
inline Vec3 nodder_point(double range_m, double theta_rad, double gamma_rad) {
  const double h = range_m * std::sin(theta_rad);
  return {range_m * std::cos(theta_rad), h * std::cos(gamma_rad), h * std::sin(gamma_rad)};
}

/// T_vehicle_nodder from a header's mount fields.
Isometry3 mount_transform(const SensorHeader& header);
/// R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees; the pose's translation in metres.
Isometry3 pose_from_xyz_rpy(const Vec3& xyz_m, const Vec3& rpy_deg);
/// (roll, pitch, yaw) in degrees with R = Rz(yaw) Ry(pitch) Rx(roll): the inverse of
/// pose_from_xyz_rpy's rotation (at pitch = +-90 degrees, where only yaw -+ roll is defined,
/// the split between them is arbitrary but reproduces R).
Vec3 rpy_deg_from_rotation(const Eigen::Matrix3d& R);

}  // namespace chronoscan::laser
