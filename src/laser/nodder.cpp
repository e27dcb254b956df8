// The nodder's mechanical model and the frame helpers (thesis sec. 3.2, 3.3.1, 3.3.3).
#include "chronoscan/laser/nodder.hpp"

#include <cmath>

namespace chronoscan::laser {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}  // namespace

// sec. 3.3.1: the calibration maps the encoder's voltage range linearly onto [gamma_min,
// gamma_max]; only a non-empty elevation range and distinct voltages make that invertible.
std::string NodderMechanics::validate() const {
  if (!std::isfinite(gamma_min_deg)) return "gamma_min_deg is not finite";
  if (!std::isfinite(gamma_max_deg)) return "gamma_max_deg is not finite";
  if (!std::isfinite(encoder_v_min)) return "encoder_v_min is not finite";
  if (!std::isfinite(encoder_v_max)) return "encoder_v_max is not finite";
  if (!(gamma_min_deg < gamma_max_deg)) return "gamma_min_deg must be less than gamma_max_deg";
  if (encoder_v_min == encoder_v_max) return "encoder_v_min must differ from encoder_v_max";
  return {};
}

Isometry3 pose_from_xyz_rpy(const Vec3& xyz_m, const Vec3& rpy_deg) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(rpy_deg.z() * kDegToRad, Vec3::UnitZ()) *
                             Eigen::AngleAxisd(rpy_deg.y() * kDegToRad, Vec3::UnitY()) *
                             Eigen::AngleAxisd(rpy_deg.x() * kDegToRad, Vec3::UnitX()))
                                .toRotationMatrix();
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = xyz_m;
  return T;
}

// Yaw from the first column; roll and pitch from Rz(yaw)^T R = Ry(pitch) Rx(roll), which
// stays well conditioned near pitch = +-90 degrees (a yaw error there is absorbed by roll).
Vec3 rpy_deg_from_rotation(const Eigen::Matrix3d& r) {
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  const Eigen::Matrix3d m =
      Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix().transpose() * r;
  const double roll = std::atan2(-m(1, 2), m(1, 1));
  const double pitch = std::atan2(-m(2, 0), m(0, 0));
  return Vec3(roll, pitch, yaw) / kDegToRad;
}

Isometry3 mount_transform(const SensorHeader& header) {
  return pose_from_xyz_rpy(
      Vec3(header.mount_xyz_m[0], header.mount_xyz_m[1], header.mount_xyz_m[2]),
      Vec3(header.mount_rpy_deg[0], header.mount_rpy_deg[1], header.mount_rpy_deg[2]));
}

}  // namespace chronoscan::laser
