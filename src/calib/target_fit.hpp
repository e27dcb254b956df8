// Internal to the calib module: the model fit of eq. (4.12) (target_fit.cpp), used by
// locate_target_in_laser (target_laser.cpp).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "chronoscan/calib/target_laser.hpp"

namespace chronoscan::calib::detail {

/// The laser points classified to each plane of the model.
using PlanePoints = std::array<std::vector<Vec3>, kTargetPlanes>;

struct ModelFit {
  bool converged = false;
  std::string message;  ///< why not
  Isometry3 T_laser_target = Isometry3::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rms_m = 0;
  int iterations = 0;
};

/// The rotation R (target to laser) that best turns each model normal onto its measured
/// direction, R model_normals[i] ~ laser_directions[i], weighted (Kabsch / SVD); at least two
/// non-parallel pairs.
Eigen::Matrix3d rotation_from_directions(const std::vector<Vec3>& model_normals,
                                         const std::vector<Vec3>& laser_directions,
                                         const std::vector<double>& weights);

/// The starting pose from the classified planes and the rotation R_laser_target: the
/// translation solves (R n_i) . t = mean_j (R n_i) . x_j - n_i . c_i over the planes that have
/// points, in the least-squares sense.
Isometry3 initial_pose(const TargetModel& model, const PlanePoints& points,
                       const Eigen::Matrix3d& R_laser_target);

/// Levenberg-Marquardt (Ceres) on eq. (4.12) from `initial`, then the covariance of the six
/// pose parameters: sigma^2 (J^T J)^-1 at the optimum, sigma^2 = SSR / (N - 6).
ModelFit fit_model(const TargetModel& model, const PlanePoints& points, const Isometry3& initial,
                   int max_iterations);

}  // namespace chronoscan::calib::detail
