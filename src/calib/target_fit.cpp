// Fitting the wireframe model to the classified laser points (thesis sec. 4.2.3, "Fitting the
// Target Model"): Levenberg-Marquardt on eq. (4.12) with Ceres, and the pose covariance.
#include "target_fit.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <memory>

#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace {

/// Eq. (4.12) for one point: (R n) . (x - R c - T), R = exp([aa]x).
struct PlaneResidual {
  Vec3 x, c, n;  // laser point; model plane point and normal (target frame)

  template <typename T>
  bool operator()(const T* aa, const T* t, T* residual) const {
    const T n_t[3] = {T(n.x()), T(n.y()), T(n.z())};
    const T c_t[3] = {T(c.x()), T(c.y()), T(c.z())};
    T Rn[3], Rc[3];
    ceres::AngleAxisRotatePoint(aa, n_t, Rn);
    ceres::AngleAxisRotatePoint(aa, c_t, Rc);
    residual[0] = Rn[0] * (T(x.x()) - Rc[0] - t[0]) + Rn[1] * (T(x.y()) - Rc[1] - t[1]) +
                  Rn[2] * (T(x.z()) - Rc[2] - t[2]);
    return true;
  }

  static ceres::CostFunction* create(const Vec3& x, const ModelPlane& plane) {
    return new ceres::AutoDiffCostFunction<PlaneResidual, 1, 3, 3>(
        new PlaneResidual{x, plane.point, plane.normal});
  }
};

}  // namespace

TargetPose pose_vector(const Isometry3& T) {
  const Eigen::AngleAxisd aa(T.linear());
  TargetPose p;
  p.head<3>() = aa.angle() * aa.axis();
  p.tail<3>() = T.translation();
  return p;
}

Isometry3 pose_isometry(const TargetPose& p) {
  Isometry3 T = Isometry3::Identity();
  const double angle = p.head<3>().norm();
  if (angle > 0) T.linear() = Eigen::AngleAxisd(angle, p.head<3>() / angle).toRotationMatrix();
  T.translation() = p.tail<3>();
  return T;
}

double target_fit_residual(const TargetPose& pose, const ModelPlane& plane, const Vec3& x_laser,
                           Eigen::Matrix<double, 1, 6>* jacobian) {
  std::unique_ptr<ceres::CostFunction> cost(PlaneResidual::create(x_laser, plane));
  const double aa[3] = {pose[0], pose[1], pose[2]}, t[3] = {pose[3], pose[4], pose[5]};
  const double* params[2] = {aa, t};
  double residual = 0, j_aa[3] = {0, 0, 0}, j_t[3] = {0, 0, 0};
  double* jacobians[2] = {j_aa, j_t};
  cost->Evaluate(params, &residual, jacobian ? jacobians : nullptr);
  if (jacobian) *jacobian << j_aa[0], j_aa[1], j_aa[2], j_t[0], j_t[1], j_t[2];
  return residual;
}

namespace detail {

Eigen::Matrix3d rotation_from_directions(const std::vector<Vec3>& model_normals,
                                         const std::vector<Vec3>& laser_directions,
                                         const std::vector<double>& weights) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < model_normals.size(); ++i)
    H += weights[i] * laser_directions[i].normalized() * model_normals[i].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Isometry3 initial_pose(const TargetModel& model, const PlanePoints& points,
                       const Eigen::Matrix3d& R_laser_target) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = R_laser_target;
  const auto planes = target_planes(model);
  Eigen::Matrix<double, kTargetPlanes, 3> A;
  Eigen::Matrix<double, kTargetPlanes, 1> b;
  for (int i = 0; i < kTargetPlanes; ++i) {
    const Vec3 m = T.linear() * planes[i].normal;
    if (points[i].empty()) {  // no equation from a plane without points
      A.row(i).setZero();
      b[i] = 0;
      continue;
    }
    double mean = 0;
    for (const Vec3& p : points[i]) mean += m.dot(p);
    mean /= static_cast<double>(points[i].size());
    A.row(i) = m.transpose();
    b[i] = mean - planes[i].normal.dot(planes[i].point);
  }
  T.translation() = A.colPivHouseholderQr().solve(b);
  return T;
}

ModelFit fit_model(const TargetModel& model, const PlanePoints& points, const Isometry3& initial,
                   int max_iterations) {
  const auto planes = target_planes(model);
  TargetPose pose = pose_vector(initial);
  double aa[3] = {pose[0], pose[1], pose[2]}, t[3] = {pose[3], pose[4], pose[5]};
  ceres::Problem problem;
  std::size_t n = 0;
  for (int i = 0; i < kTargetPlanes; ++i)
    for (const Vec3& x : points[i]) {
      problem.AddResidualBlock(PlaneResidual::create(x, planes[i]), nullptr, aa, t);
      ++n;
    }
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  ModelFit fit;
  fit.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  for (int k = 0; k < 3; ++k) pose[k] = aa[k], pose[3 + k] = t[k];
  fit.T_laser_target = pose_isometry(pose);
  fit.rms_m = std::sqrt(2 * summary.final_cost / static_cast<double>(std::max<std::size_t>(n, 1)));
  if (summary.termination_type != ceres::CONVERGENCE) {
    fit.message = "the model fit did not converge in " + std::to_string(fit.iterations) +
                  " iterations (" + summary.message + ")";
    return fit;
  }
  // sigma^2 (J^T J)^-1 from the residual Jacobian at the optimum (Ceres evaluates it; the
  // inverse is ours, so that a singular J^T J is a message here rather than a glog line on
  // stderr from ceres::Covariance).
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {aa, t};
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  const double sigma2 = 2 * summary.final_cost / static_cast<double>(n > 6 ? n - 6 : 1);
  const auto cov = covariance_from_jacobian(J, std::sqrt(sigma2));
  if (!cov) {
    fit.message = "the model fit's covariance could not be computed (J^T J is singular)";
    return fit;
  }
  fit.covariance = *cov;
  fit.converged = true;
  return fit;
}

}  // namespace detail
}  // namespace chronoscan::calib
