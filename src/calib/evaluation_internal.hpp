// Private parts of `calib evaluate` (evaluation.cpp runs the sessions, evaluation_summary.cpp
// summarises them, evaluation_report.cpp writes the JSON and the table).
#pragma once

#include <vector>

#include "chronoscan/calib/evaluation.hpp"

namespace chronoscan::calib::detail {

/// delta^T covariance^-1 delta; NaN when the covariance is not positive definite.
double mahalanobis2(const Eigen::Matrix<double, 6, 1>& delta, const Matrix6& covariance);
/// Linear-interpolated quantile q of a sample (NaN when empty).
double quantile(std::vector<double> v, double q);
/// Fills evaluation.methods, pose_count_table, detection and failed_sessions.
void summarise(CalibEvaluation& evaluation);

}  // namespace chronoscan::calib::detail
