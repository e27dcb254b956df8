// The laser-camera extrinsics (thesis sec. 4.2.5): T_camera_laser (R, T of eq. 4.10, X_C =
// R X_L + T) minimising the reprojection error of eq. (4.11) over every pose's corner
// correspondences, by Levenberg-Marquardt (Ceres) from a rough guess; the covariance of the
// six parameters from the Jacobian at the optimum; and the test-set errors of sec. 4.2.6.
#pragma once

#include <string>
#include <vector>

#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/camera/camera_model.hpp"

namespace chronoscan::calib {

using Matrix6 = Eigen::Matrix<double, 6, 6>;

/// One corner seen by both sensors.
struct Correspondence {
  Vec3 point_laser;  ///< the corner in the laser frame (from locate_target_in_laser)
  Vec2 pixel;        ///< the corner in the rectified image (from locate_target_in_image)
  int pose = 0;      ///< which pose of the session
  int corner = 0;    ///< 0-7, model order
  /// The laser corner's uncertainty as F xi, xi ~ N(0, I6) shared by every corner of the
  /// pose (the target pose's error moves its 8 corners together): corner_error_factors() of
  /// the laser result. Zero = the laser corner is taken as exact.
  Eigen::Matrix<double, 3, 6> laser_error_factor = Eigen::Matrix<double, 3, 6>::Zero();
};

struct ExtrinsicsOptions {
  Isometry3 initial_T_camera_laser = Isometry3::Identity();  ///< the rough guess
  double pixel_sigma_px = 0;  ///< corner noise for the covariance; 0 = from the residuals
  int max_iterations = 200;
  double huber_px = 0;  ///< robust loss scale; 0 = plain least squares

  std::string validate() const;  ///< empty, or names the field
};

struct ExtrinsicsResult {
  bool converged = false;
  std::string message;  ///< the solver's report, or why it failed
  Isometry3 T_camera_laser = Isometry3::Identity();
  /// Covariance of the pose perturbation delta = [d_omega (rad), d_t (m)] about the estimate,
  /// R = exp([d_omega]x) R_est (a left, camera-frame rotation vector) and T = T_est + d_t:
  /// sigma^2 (J^T J)^-1, J the residuals' Jacobian w.r.t. delta at the optimum
  /// (projection_jacobian). pose_error() measures an estimate's error in the same
  /// parametrisation (delta = [log(R_est R_true^T), T_est - T_true]), so
  /// delta^T covariance^-1 delta is chi-square with 6 degrees of freedom.
  Matrix6 covariance = Matrix6::Zero();
  double rms_px = 0;    ///< training residual RMS, sqrt(mean |error|^2)
  double sigma_px = 0;  ///< the image corner noise the covariance assumes
  /// chi^2 / dof of the residuals under the modelled noise (image sigma_px and the laser
  /// corners' error factors), when the data carry laser errors; the covariance is scaled up
  /// by it when it exceeds 1.
  double noise_scale = 1;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
};

/// Throws std::invalid_argument for invalid options or camera; too few correspondences
/// (< 3 poses' worth or < 6 total), non-finite data and failed convergence are
/// !converged + message.
ExtrinsicsResult solve_extrinsics(const std::vector<Correspondence>& train,
                                  const camera::CameraModel& camera,
                                  const ExtrinsicsOptions& options);

/// d(predicted rectified pixel)/d(delta) of a laser point under the perturbation of
/// ExtrinsicsResult::covariance (R <- exp([d_omega]x) R, T <- T + d_t), at delta = 0. The
/// point must be in front of the camera (Z > 0).
Eigen::Matrix<double, 2, 6> projection_jacobian(const camera::CameraModel& camera,
                                                const Isometry3& T_camera_laser,
                                                const Vec3& point_laser);

/// Per-correspondence reprojection errors (measured - predicted, pixels) in the rectified
/// image, with each prediction's 1-sigma covariance propagated from `covariance`
/// (fig. 4.17's ellipses), J_pix covariance J_pix^T. A point behind the camera gets NaN
/// entries and is left out of rms_px and mean_px.
struct ReprojectionErrors {
  std::vector<Vec2> error_px;
  std::vector<Eigen::Matrix2d> predicted_covariance;
  double rms_px = 0;  ///< sqrt(mean |error|^2)
  Vec2 mean_px{0, 0};
};
ReprojectionErrors reprojection_errors(const std::vector<Correspondence>& data,
                                       const camera::CameraModel& camera,
                                       const Isometry3& T_camera_laser, const Matrix6& covariance);

/// The error of an estimate against the truth: rotation angle of R_est R_true^T (deg),
/// translation distance (m), and the 6-vector [rotation vector (rad), dT (m)] in the
/// parametrisation of ExtrinsicsResult::covariance.
struct PoseError {
  double rotation_deg = 0;
  double translation_m = 0;
  Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
};
PoseError pose_error(const Isometry3& estimate, const Isometry3& truth);

/// The thesis's train/test split of sec. 4.2.6: the last `test_poses` poses (by pose index)
/// are the test set (test_poses >= the number of poses: all). Returns {train, test}; throws
/// std::invalid_argument for test_poses < 0.
std::pair<std::vector<Correspondence>, std::vector<Correspondence>> split_train_test(
    const std::vector<Correspondence>& all, int test_poses);

}  // namespace chronoscan::calib
