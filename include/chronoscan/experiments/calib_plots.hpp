// The laser-camera extrinsics' reports (thesis sec. 4.2.5-4.2.6): the train/test protocol on
// a session's correspondences, its printed table and JSON, and fig. 4.17 -- every
// correspondence's reprojection error, training and test sets in two colours, each with its
// 1-sigma ellipse and its mean -- as SVG. Here rather than in calib, so that calib stays
// independent of chronoscan::plot.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/extrinsics_io.hpp"
#include "chronoscan/camera/camera_model.hpp"

namespace chronoscan::experiments {

/// Sec. 4.2.6: solve eq. (4.11) on the training poses, score both sets.
struct ExtrinsicsSplit {
  calib::ExtrinsicsResult result;
  std::vector<calib::Correspondence> train, test;
  calib::ReprojectionErrors train_errors, test_errors;  ///< under result.T_camera_laser
  int train_poses = 0, test_poses = 0;
};

/// calib::split_train_test (the last `test_poses` poses are the test set), solve_extrinsics on
/// the rest, reprojection_errors of both. Throws std::invalid_argument as those do.
ExtrinsicsSplit solve_train_test(const std::vector<calib::Correspondence>& all,
                                 const camera::CameraModel& camera,
                                 const calib::ExtrinsicsOptions& options, int test_poses);

/// The extrinsics file of a split (its "test" part when there is a test set).
calib::ExtrinsicsFile extrinsics_file(const ExtrinsicsSplit& split);

/// The expected 1-sigma spread of a set's errors in pixels, for its ellipse. A test error is
/// a new measurement minus a prediction: sigma^2 I + J C J^T. A training residual is smaller
/// than the noise, because the fit has absorbed part of it: sigma^2 I - J C J^T (the hat
/// matrix of linear least squares). Averaged over the set's finite entries.
Eigen::Matrix2d expected_error_covariance(const calib::ReprojectionErrors& errors, double sigma_px,
                                          bool training);

/// The 1-sigma ellipse {c + L u : |u| = 1} of a 2x2 covariance (L L^T = cov) as a closed
/// polyline of segments + 1 points. Throws std::invalid_argument unless cov is symmetric
/// positive semi-definite and segments >= 3.
std::vector<calib::Vec2> sigma_ellipse(const Eigen::Matrix2d& cov, const calib::Vec2& centre,
                                       int segments = 96);

/// The table `calib extrinsics` and the demo print: the solve, T_camera_laser, its 1-sigma,
/// and per set rms, mean bias and the expected 1-sigma.
std::string extrinsics_table(const ExtrinsicsSplit& split);
/// The same as JSON (the CLI's --json and the demo's summary).
nlohmann::json extrinsics_summary_json(const ExtrinsicsSplit& split);

/// Fig. 4.17 as SVG: error x against error y (pixels, equal scales), training and test
/// points, their 1-sigma ellipses about zero, and their means.
std::string reprojection_error_svg(const ExtrinsicsSplit& split);

}  // namespace chronoscan::experiments
