// The laser corners' uncertainty, for the extrinsics' covariance: the fitted target pose's
// covariance (eq. 4.12's fit) pushed through corner = R(pose) c_model + T(pose). The 8 corners
// of one pose share that error, so it is handed on as a factor F with corner error = F xi,
// xi ~ N(0, I6), rather than as 8 independent 3x3 covariances.
#include <Eigen/Cholesky>

#include "chronoscan/calib/target_laser.hpp"

namespace chronoscan::calib {

std::array<Eigen::Matrix<double, 3, 6>, kTargetCorners> corner_error_factors(
    const TargetLaserResult& result) {
  std::array<Eigen::Matrix<double, 3, 6>, kTargetCorners> factors;
  for (auto& f : factors) f.setZero();
  if (!result.covariance.allFinite() || result.covariance.isZero(0)) return factors;
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(result.covariance);
  if (llt.info() != Eigen::Success) return factors;
  const Eigen::Matrix<double, 6, 6> L = llt.matrixL();
  const TargetPose pose = pose_vector(result.T_laser_target);
  const Isometry3 target_from_laser = result.T_laser_target.inverse();
  for (int k = 0; k < kTargetCorners; ++k) {
    const Vec3 c_model = target_from_laser * result.corners_laser[k];
    // d corner / d pose by central differences (the rotation-vector map has no simple
    // closed form away from the identity); steps far below the pose's uncertainty.
    Eigen::Matrix<double, 3, 6> J;
    for (int j = 0; j < 6; ++j) {
      const double h = 1e-7;
      TargetPose plus = pose, minus = pose;
      plus(j) += h;
      minus(j) -= h;
      J.col(j) = (pose_isometry(plus) * c_model - pose_isometry(minus) * c_model) / (2 * h);
    }
    factors[k] = J * L;
  }
  return factors;
}

}  // namespace chronoscan::calib
