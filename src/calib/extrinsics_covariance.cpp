// The extrinsics' uncertainty (thesis sec. 4.2.5-4.2.6, fig. 4.17): the Jacobian of a
// projection w.r.t. the pose perturbation, the covariance sigma^2 (J^T J)^-1, the predicted
// pixel covariances of the test-set correspondences, and errors against the truth in the
// same parametrisation.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "chronoscan/calib/extrinsics.hpp"
#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace detail {

Vec3 rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotation_from_vector(const Vec3& omega) {
  const double angle = omega.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
}

bool is_rigid(const Isometry3& T) {
  const Eigen::Matrix3d R = T.linear();
  if (!R.allFinite() || !T.translation().allFinite()) return false;
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0;
}

std::optional<Matrix6> covariance_from_jacobian(const Eigen::MatrixXd& J, double sigma) {
  if (J.cols() != 6 || J.rows() < 6 || !J.allFinite()) return std::nullopt;
  const Matrix6 information = J.transpose() * J;
  const Eigen::SelfAdjointEigenSolver<Matrix6> eig(information);
  const auto& values = eig.eigenvalues();  // ascending
  if (!(values(0) > 1e-12 * values(5))) return std::nullopt;
  const Matrix6 inverse =
      eig.eigenvectors() * values.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  return Matrix6(sigma * sigma * inverse);
}

}  // namespace detail

Eigen::Matrix<double, 2, 6> projection_jacobian(const camera::CameraModel& camera,
                                                const Isometry3& T_camera_laser,
                                                const Vec3& point_laser) {
  // X_C = exp([w]x) R X_L + T + d_t, so dX_C/dw = -[R X_L]x and dX_C/dd_t = I at delta = 0.
  const Vec3 rotated = T_camera_laser.linear() * point_laser;
  const Vec3 p = rotated + T_camera_laser.translation();
  const double inv_z = 1.0 / p.z();
  Eigen::Matrix<double, 2, 3> d_pixel_d_point;
  d_pixel_d_point << camera.fx * inv_z, 0, -camera.fx * p.x() * inv_z * inv_z,  //
      0, camera.fy * inv_z, -camera.fy * p.y() * inv_z * inv_z;
  Eigen::Matrix3d skew;
  skew << 0, -rotated.z(), rotated.y(),  //
      rotated.z(), 0, -rotated.x(),      //
      -rotated.y(), rotated.x(), 0;
  Eigen::Matrix<double, 2, 6> J;
  J.leftCols<3>() = -d_pixel_d_point * skew;
  J.rightCols<3>() = d_pixel_d_point;
  return J;
}

ReprojectionErrors reprojection_errors(const std::vector<Correspondence>& data,
                                       const camera::CameraModel& camera,
                                       const Isometry3& T_camera_laser, const Matrix6& covariance) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  ReprojectionErrors out;
  out.error_px.reserve(data.size());
  out.predicted_covariance.reserve(data.size());
  double sum_sq = 0;
  Vec2 sum(0, 0);
  std::size_t counted = 0;
  for (const Correspondence& c : data) {
    const Vec3 p = T_camera_laser * c.point_laser;
    if (!(p.z() > 0)) {
      out.error_px.emplace_back(kNaN, kNaN);
      out.predicted_covariance.push_back(Eigen::Matrix2d::Constant(kNaN));
      continue;
    }
    const Vec2 predicted(camera.fx * p.x() / p.z() + camera.cx,
                         camera.fy * p.y() / p.z() + camera.cy);
    const Vec2 error = c.pixel - predicted;
    const Eigen::Matrix<double, 2, 6> J =
        projection_jacobian(camera, T_camera_laser, c.point_laser);
    out.error_px.push_back(error);
    out.predicted_covariance.push_back(J * covariance * J.transpose());
    if (error.allFinite()) {
      sum_sq += error.squaredNorm();
      sum += error;
      ++counted;
    }
  }
  if (counted > 0) {
    out.rms_px = std::sqrt(sum_sq / static_cast<double>(counted));
    out.mean_px = sum / static_cast<double>(counted);
  }
  return out;
}

PoseError pose_error(const Isometry3& estimate, const Isometry3& truth) {
  PoseError e;
  const Eigen::Matrix3d dR = estimate.linear() * truth.linear().transpose();
  e.delta.head<3>() = detail::rotation_vector(dR);
  e.delta.tail<3>() = estimate.translation() - truth.translation();
  constexpr double kPi = 3.14159265358979323846;
  e.rotation_deg = e.delta.head<3>().norm() * 180.0 / kPi;
  e.translation_m = e.delta.tail<3>().norm();
  return e;
}

}  // namespace chronoscan::calib
