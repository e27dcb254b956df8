// Private helpers of the extrinsics and the plane method: rotation vectors and the
// covariance of a pose perturbation delta = [d_omega, d_t] (R <- exp([d_omega]x) R,
// T <- T + d_t) from a residual Jacobian.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "chronoscan/calib/extrinsics.hpp"

namespace chronoscan::calib::detail {

/// log of a rotation matrix as a rotation vector (angle * axis, rad).
Vec3 rotation_vector(const Eigen::Matrix3d& R);
/// exp of a rotation vector.
Eigen::Matrix3d rotation_from_vector(const Vec3& omega);
/// Finite, orthonormal to 1e-6 and det +1.
bool is_rigid(const Isometry3& T);

/// sigma^2 (J^T J)^-1 for a (residuals x 6) Jacobian J; nullopt when J^T J is singular or
/// too badly conditioned (reciprocal condition < 1e-12) for its inverse to mean anything.
std::optional<Matrix6> covariance_from_jacobian(const Eigen::MatrixXd& J, double sigma);

}  // namespace chronoscan::calib::detail
