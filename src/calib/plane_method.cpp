// The peer: plane-correspondence extrinsics with a chessboard (Zhang and Pless 2004). Every
// laser point x on the board must lie on the camera's board plane: n_c . (R x + T) = d_c.
// Closed-form initialisation, then Levenberg-Marquardt (Ceres) on the point-to-plane
// distances, and the covariance in the parametrisation of ExtrinsicsResult::covariance.
#include "chronoscan/calib/plane_method.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace {

// Smallest eigenvalue of mean(n n^T) below which the normals do not fix T in every
// direction (about sin^2(1.8 deg): boards all within ~2 deg of one pencil of planes).
constexpr double kMinNormalSpread = 1e-3;

// One laser point's signed distance from the camera's plane: n_c . (R x + T) - d_c.
struct PointToPlaneCost {
  Vec3 point_laser;
  Vec3 normal_camera;
  double offset_m;

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    const T x[3] = {T(point_laser.x()), T(point_laser.y()), T(point_laser.z())};
    T y[3];
    ceres::AngleAxisRotatePoint(pose, x, y);
    residual[0] = T(-offset_m);
    for (int i = 0; i < 3; ++i) residual[0] += T(normal_camera(i)) * (y[i] + pose[3 + i]);
    return true;
  }
};

struct LaserPlane {
  Vec3 normal;    // towards the laser's origin
  Vec3 centroid;  // of the points
};

// The data's checks and each observation's laser plane.
bool check_observations(const std::vector<PlaneObservation>& observations,
                        std::vector<LaserPlane>* planes, std::string* message) {
  if (observations.size() < 3) {
    *message = "too few board observations: " + std::to_string(observations.size()) +
               " (need >= 3 with non-parallel normals)";
    return false;
  }
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const PlaneObservation& o = observations[i];
    const std::string which = "board observation " + std::to_string(i);
    if (!o.normal_camera.allFinite() || !std::isfinite(o.offset_m) ||
        std::abs(o.normal_camera.norm() - 1) > 1e-6) {
      *message = which + ": the camera plane is not a finite unit normal and offset";
      return false;
    }
    if (o.points_laser.size() < 3) {
      *message =
          which + " has " + std::to_string(o.points_laser.size()) + " laser points (need >= 3)";
      return false;
    }
    Vec3 centroid = Vec3::Zero();
    for (const Vec3& p : o.points_laser) {
      if (!p.allFinite()) {
        *message = which + " has a non-finite laser point";
        return false;
      }
      centroid += p / static_cast<double>(o.points_laser.size());
    }
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const Vec3& p : o.points_laser) scatter += (p - centroid) * (p - centroid).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    Vec3 normal = eig.eigenvectors().col(0);
    if (normal.dot(centroid) > 0) normal = -normal;  // towards the laser at the origin
    planes->push_back({normal, centroid});
    spread +=
        o.normal_camera * o.normal_camera.transpose() / static_cast<double>(observations.size());
  }
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(spread).eigenvalues()(0);
  if (!(smallest > kMinNormalSpread)) {
    *message =
        "degenerate board poses: the camera-plane normals do not span three directions "
        "(all parallel, or all in one pencil), so the translation is not observable";
    return false;
  }
  return true;
}

Isometry3 closed_form(const std::vector<PlaneObservation>& observations,
                      const std::vector<LaserPlane>& planes) {
  // R: argmin sum |n_c - R n_l|^2 (Kabsch): H = sum n_l n_c^T = U S V^T, R = V D U^T.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < planes.size(); ++i) {
    H += planes[i].normal * observations[i].normal_camera.transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() > 0 ? 1 : -1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  // T: n_c . T = d_c - n_c . R c_l for every observation, by least squares.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Vec3 b = Vec3::Zero();
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const Vec3& n = observations[i].normal_camera;
    A += n * n.transpose();
    b += n * (observations[i].offset_m - n.dot(R * planes[i].centroid));
  }
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = A.ldlt().solve(b);
  return T;
}

// Point-to-plane residuals at T: their RMS, and the Jacobian w.r.t. the left perturbation
// (d/dw of n . (exp([w]x) y) = (y x n)^T, d/dd_t = n^T).
double residual_rms(const std::vector<PlaneObservation>& observations, const Isometry3& T,
                    Eigen::MatrixXd* J) {
  std::size_t count = 0;
  for (const auto& o : observations) count += o.points_laser.size();
  if (J) J->resize(static_cast<Eigen::Index>(count), 6);
  double sum_sq = 0;
  Eigen::Index row = 0;
  for (const auto& o : observations) {
    for (const Vec3& x : o.points_laser) {
      const Vec3 y = T.linear() * x;
      const double r = o.normal_camera.dot(y + T.translation()) - o.offset_m;
      sum_sq += r * r;
      if (J) {
        J->block<1, 3>(row, 0) = y.cross(o.normal_camera).transpose();
        J->block<1, 3>(row, 3) = o.normal_camera.transpose();
      }
      ++row;
    }
  }
  return std::sqrt(sum_sq / static_cast<double>(count));
}

}  // namespace

std::string PlaneMethodOptions::validate() const {
  if (initial_T_camera_laser && !detail::is_rigid(*initial_T_camera_laser)) {
    return "PlaneMethodOptions.initial_T_camera_laser must be a finite rigid transform";
  }
  if (max_iterations < 1) return "PlaneMethodOptions.max_iterations must be >= 1";
  return "";
}

PlaneMethodResult plane_closed_form(const std::vector<PlaneObservation>& observations) {
  PlaneMethodResult result;
  std::vector<LaserPlane> planes;
  if (!check_observations(observations, &planes, &result.message)) return result;
  result.T_camera_laser = closed_form(observations, planes);
  result.rms_m = residual_rms(observations, result.T_camera_laser, nullptr);
  result.converged = true;
  result.message = "closed form";
  return result;
}

PlaneMethodResult solve_plane_extrinsics(const std::vector<PlaneObservation>& observations,
                                         const PlaneMethodOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw std::invalid_argument(why);
  PlaneMethodResult result;
  std::vector<LaserPlane> planes;
  if (!check_observations(observations, &planes, &result.message)) return result;
  const Isometry3 start = options.initial_T_camera_laser ? *options.initial_T_camera_laser
                                                         : closed_form(observations, planes);
  double pose[6];
  const Vec3 omega = detail::rotation_vector(start.linear());
  for (int i = 0; i < 3; ++i) {
    pose[i] = omega(i);
    pose[3 + i] = start.translation()(i);
  }
  ceres::Problem problem;
  for (const auto& o : observations) {
    for (const Vec3& x : o.points_laser) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointToPlaneCost, 1, 6>(
                                   new PointToPlaneCost{x, o.normal_camera, o.offset_m}),
                               nullptr, pose);
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-12;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  result.iterations = static_cast<int>(summary.iterations.size());
  result.message = summary.BriefReport();
  result.T_camera_laser.linear() = detail::rotation_from_vector(Vec3(pose[0], pose[1], pose[2]));
  result.T_camera_laser.translation() = Vec3(pose[3], pose[4], pose[5]);
  if (summary.termination_type != ceres::CONVERGENCE || !summary.IsSolutionUsable()) {
    result.message = "Levenberg-Marquardt did not converge: " + result.message;
    return result;
  }
  Eigen::MatrixXd J;
  result.rms_m = residual_rms(observations, result.T_camera_laser, &J);
  const double n = static_cast<double>(J.rows());
  const double sigma_m = result.rms_m * std::sqrt(n / std::max(1.0, n - 6));
  const auto covariance = detail::covariance_from_jacobian(J, sigma_m);
  if (!covariance) {
    result.message = "the board planes do not constrain all six parameters (J^T J singular)";
    return result;
  }
  result.covariance = *covariance;
  result.converged = true;
  return result;
}

}  // namespace chronoscan::calib
