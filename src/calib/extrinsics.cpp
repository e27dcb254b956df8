// The laser-camera extrinsics (thesis sec. 4.2.5): R, T of eq. (4.10), X_C = R X_L + T,
// minimising the reprojection error of eq. (4.11) by Levenberg-Marquardt (Ceres), from the
// user's rough guess; the covariance of the six parameters at the optimum; and the train/test
// split of sec. 4.2.6.
#include "chronoscan/calib/extrinsics.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace {

// Eq. (4.11)'s residual of one correspondence: measured pixel - pinhole projection of
// R X_L + T (the rectified image's camera: no distortion). Parameters: angle-axis of R, T.
struct ReprojectionCost {
  Vec3 point_laser;
  Vec2 pixel;
  double fx, fy, cx, cy;

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const T x_laser[3] = {T(point_laser.x()), T(point_laser.y()), T(point_laser.z())};
    T x_camera[3];
    ceres::AngleAxisRotatePoint(pose, x_laser, x_camera);  // Eq. (4.10)
    for (int i = 0; i < 3; ++i) x_camera[i] += pose[3 + i];
    residual[0] = T(pixel.x()) - (T(fx) * x_camera[0] / x_camera[2] + T(cx));
    residual[1] = T(pixel.y()) - (T(fy) * x_camera[1] / x_camera[2] + T(cy));
    return true;
  }
};

// The solve's state: the data's checks, the Ceres problem, then the result's statistics.
struct ExtrinsicsSolve {
  const std::vector<Correspondence>& data;
  const camera::CameraModel& camera;
  const ExtrinsicsOptions& options;
  ExtrinsicsResult result;
  double pose[6] = {0, 0, 0, 0, 0, 0};  // angle-axis (rad), T (m)

  bool check_data() {
    std::set<int> poses;
    for (const Correspondence& c : data) {
      if (!c.point_laser.allFinite() || !c.pixel.allFinite()) {
        result.message = "correspondence " + std::to_string(&c - data.data()) + " (pose " +
                         std::to_string(c.pose) + ") is not finite";
        return false;
      }
      poses.insert(c.pose);
    }
    if (data.size() < 6 || poses.size() < 3) {
      result.message = "too few correspondences: " + std::to_string(data.size()) + " from " +
                       std::to_string(poses.size()) + " poses (need >= 6 from >= 3 poses)";
      return false;
    }
    return true;
  }

  bool optimise() {
    const Isometry3& guess = options.initial_T_camera_laser;
    const Vec3 omega = detail::rotation_vector(guess.linear());
    for (int i = 0; i < 3; ++i) {
      pose[i] = omega(i);
      pose[3 + i] = guess.translation()(i);
    }
    ceres::Problem problem;
    for (const Correspondence& c : data) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6>(
          new ReprojectionCost{c.point_laser, c.pixel, camera.fx, camera.fy, camera.cx, camera.cy});
      ceres::LossFunction* loss =
          options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px) : nullptr;
      problem.AddResidualBlock(cost, loss, pose);
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver.max_num_iterations = options.max_iterations;
    solver.function_tolerance = 1e-12;
    solver.parameter_tolerance = 1e-12;
    solver.gradient_tolerance = 1e-12;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;  // libraries never print
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    result.iterations = static_cast<int>(summary.iterations.size());
    result.initial_cost = summary.initial_cost;
    result.final_cost = summary.final_cost;
    result.message = summary.BriefReport();
    if (summary.termination_type != ceres::CONVERGENCE || !summary.IsSolutionUsable()) {
      result.message = "Levenberg-Marquardt did not converge: " + result.message;
      return false;
    }
    const Vec3 w(pose[0], pose[1], pose[2]);
    result.T_camera_laser = Isometry3::Identity();
    result.T_camera_laser.linear() = detail::rotation_from_vector(w);
    result.T_camera_laser.translation() = Vec3(pose[3], pose[4], pose[5]);
    return true;
  }

  bool statistics() {
    const Isometry3& T = result.T_camera_laser;
    const auto n = static_cast<Eigen::Index>(data.size());
    Eigen::MatrixXd J(2 * n, 6);
    double sum_sq = 0;
    std::size_t behind = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Correspondence& c = data[static_cast<std::size_t>(i)];
      const Vec3 p = T * c.point_laser;
      if (!(p.z() > 0)) {
        ++behind;
        continue;
      }
      const Vec2 predicted(camera.fx * p.x() / p.z() + camera.cx,
                           camera.fy * p.y() / p.z() + camera.cy);
      sum_sq += (c.pixel - predicted).squaredNorm();
      J.middleRows<2>(2 * i) = projection_jacobian(camera, T, c.point_laser);
    }
    if (behind > 0) {
      result.message = std::to_string(behind) + " of " + std::to_string(n) +
                       " points are behind the camera at the optimum (a wrong initial guess?)";
      return false;
    }
    result.rms_px = std::sqrt(sum_sq / static_cast<double>(n));
    // The dof-corrected residual sigma per pixel coordinate: 2n residuals, 6 parameters.
    result.sigma_px = options.pixel_sigma_px > 0
                          ? options.pixel_sigma_px
                          : std::sqrt(sum_sq / static_cast<double>(2 * n - 6));
    const auto covariance = detail::covariance_from_jacobian(J, result.sigma_px);
    if (!covariance) {
      result.message = "the correspondences do not constrain all six parameters (J^T J singular)";
      return false;
    }
    result.covariance = *covariance;
    if (has_laser_errors()) laser_aware_covariance(J, sum_sq);
    return true;
  }

  bool has_laser_errors() const {
    for (const Correspondence& c : data)
      if (!c.laser_error_factor.isZero(0)) return true;
    return false;
  }

  // The covariance when the laser corners carry errors (our addition to sec. 4.2.5: the
  // thesis treats them as exact, which makes the stated covariance several times too small,
  // since a pose's 8 corners move together with its fitted pose). Per pose p the residuals'
  // covariance is C_p = sigma^2 I + A_p A_p^T, A_p stacking d pixel / d X_L F of its corners;
  // the least-squares estimate's covariance is the sandwich (J^T J)^-1 (sum J_p^T C_p J_p)
  // (J^T J)^-1, scaled up by chi^2 / dof when the residuals exceed the modelled noise.
  void laser_aware_covariance(const Eigen::MatrixXd& J, double sum_sq) {
    const Isometry3& T = result.T_camera_laser;
    const auto n = static_cast<Eigen::Index>(data.size());
    std::map<int, std::vector<Eigen::Index>> rows_of_pose;
    Eigen::MatrixXd A(2 * n, 6);
    Eigen::VectorXd r(2 * n);
    double laser_var = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Correspondence& c = data[static_cast<std::size_t>(i)];
      const Vec3 p = T * c.point_laser;
      Eigen::Matrix<double, 2, 3> D;  // d pixel / d X_camera
      D << camera.fx / p.z(), 0, -camera.fx * p.x() / (p.z() * p.z()), 0, camera.fy / p.z(),
          -camera.fy * p.y() / (p.z() * p.z());
      A.middleRows<2>(2 * i) = D * T.linear() * c.laser_error_factor;
      r.segment<2>(2 * i) = c.pixel - Vec2(camera.fx * p.x() / p.z() + camera.cx,
                                           camera.fy * p.y() / p.z() + camera.cy);
      laser_var += A.middleRows<2>(2 * i).squaredNorm();
      rows_of_pose[c.pose].push_back(i);
    }
    // The image corners' own noise: what the residuals hold beyond the laser's share (method
    // of moments), unless the caller states it; never below 0.01 px.
    const double dof = static_cast<double>(2 * n - 6);
    double sigma2 =
        options.pixel_sigma_px > 0
            ? options.pixel_sigma_px * options.pixel_sigma_px
            : (sum_sq * static_cast<double>(2 * n) / dof - laser_var) / static_cast<double>(2 * n);
    sigma2 = std::max(sigma2, 1e-4);
    Matrix6 meat = Matrix6::Zero();
    double chi2 = 0;
    for (const auto& [pose, idx] : rows_of_pose) {
      const auto m = static_cast<Eigen::Index>(idx.size());
      Eigen::MatrixXd Jp(2 * m, 6), Ap(2 * m, 6);
      Eigen::VectorXd rp(2 * m);
      for (Eigen::Index k = 0; k < m; ++k) {
        Jp.middleRows<2>(2 * k) = J.middleRows<2>(2 * idx[k]);
        Ap.middleRows<2>(2 * k) = A.middleRows<2>(2 * idx[k]);
        rp.segment<2>(2 * k) = r.segment<2>(2 * idx[k]);
      }
      const Eigen::MatrixXd Cp =
          sigma2 * Eigen::MatrixXd::Identity(2 * m, 2 * m) + Ap * Ap.transpose();
      meat += Jp.transpose() * Cp * Jp;
      chi2 += rp.dot(Cp.ldlt().solve(rp));
    }
    const Matrix6 bread = (J.transpose() * J).inverse();
    result.sigma_px = std::sqrt(sigma2);
    result.noise_scale = chi2 / dof;
    result.covariance = std::max(1.0, result.noise_scale) * bread * meat * bread;
  }
};

}  // namespace

std::string ExtrinsicsOptions::validate() const {
  if (!detail::is_rigid(initial_T_camera_laser)) {
    return "ExtrinsicsOptions.initial_T_camera_laser must be a finite rigid transform";
  }
  if (!std::isfinite(pixel_sigma_px) || pixel_sigma_px < 0) {
    return "ExtrinsicsOptions.pixel_sigma_px must be >= 0";
  }
  if (max_iterations < 1) return "ExtrinsicsOptions.max_iterations must be >= 1";
  if (!std::isfinite(huber_px) || huber_px < 0) return "ExtrinsicsOptions.huber_px must be >= 0";
  return "";
}

ExtrinsicsResult solve_extrinsics(const std::vector<Correspondence>& train,
                                  const camera::CameraModel& camera,
                                  const ExtrinsicsOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  ExtrinsicsSolve solve{train, camera, options, {}};
  solve.result.T_camera_laser = options.initial_T_camera_laser;
  if (!solve.check_data() || !solve.optimise()) return solve.result;
  if (!solve.statistics()) return solve.result;
  solve.result.converged = true;
  return solve.result;
}

std::pair<std::vector<Correspondence>, std::vector<Correspondence>> split_train_test(
    const std::vector<Correspondence>& all, int test_poses) {
  if (test_poses < 0) throw std::invalid_argument("split_train_test: test_poses must be >= 0");
  std::set<int> poses;
  for (const Correspondence& c : all) poses.insert(c.pose);
  std::set<int> test;
  for (auto it = poses.rbegin(); it != poses.rend() && static_cast<int>(test.size()) < test_poses;
       ++it) {
    test.insert(*it);
  }
  std::pair<std::vector<Correspondence>, std::vector<Correspondence>> split;
  for (const Correspondence& c : all)
    (test.count(c.pose) ? split.second : split.first).push_back(c);
  return split;
}

}  // namespace chronoscan::calib
