// The extrinsics of thesis sec. 4.2.5-4.2.6 against ground truth: seeded random rigs, 18 poses
// of 8 corners 2-4 m in front of the camera, pixel noise 0.3 px: accuracy, convergence,
// covariance coverage and the Jacobian.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "calib/synthetic_rig.hpp"
#include "chronoscan/calib/extrinsics.hpp"

namespace chronoscan::calib {
namespace {

using namespace test_rig;  // NOLINT(build/namespaces): the shared test rigs

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

TEST(Extrinsics, RecoversTheTruthOnSeededRigs) {
  std::vector<double> rotation_deg, translation_m;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Session s = random_session(seed);
    std::mt19937_64 rng(seed + 1000);
    const auto r =
        solve_extrinsics(s.data, test_camera(), options_from(perturbed(s.truth, rng, 0.1, 0.05)));
    ASSERT_TRUE(r.converged) << r.message;
    const PoseError e = pose_error(r.T_camera_laser, s.truth);
    rotation_deg.push_back(e.rotation_deg);
    translation_m.push_back(e.translation_m);
    EXPECT_LT(e.rotation_deg, 0.1);
    EXPECT_LT(e.translation_m, 0.01);
    EXPECT_LT(mahalanobis_sq(e, r.covariance), 22.46);  // chi2_6(0.999)
    EXPECT_NEAR(r.sigma_px, 0.3, 0.05);  // the residual sigma estimates the pixel noise
    EXPECT_NEAR(r.rms_px, 0.3 * std::sqrt(2.0), 0.08);
    EXPECT_LT(r.final_cost, r.initial_cost);
    EXPECT_GT(r.iterations, 0);
  }
  std::printf(
      "[ extrinsics ] 20 rigs: rotation error median %.4f max %.4f deg, translation "
      "median %.2f max %.2f mm\n",
      median(rotation_deg), *std::max_element(rotation_deg.begin(), rotation_deg.end()),
      1e3 * median(translation_m),
      1e3 * *std::max_element(translation_m.begin(), translation_m.end()));
  EXPECT_LT(median(rotation_deg), 0.05);
  EXPECT_LT(median(translation_m), 0.005);
}

TEST(Extrinsics, ConvergesFromRoughGuesses) {
  // 100 seeded starts +-20 deg (random axis) and +-0.2 m (per axis) from the truth.
  const Session s = random_session(77);
  int success = 0;
  for (int start = 0; start < 100; ++start) {
    std::mt19937_64 rng(5000 + start);
    const auto r = solve_extrinsics(s.data, test_camera(),
                                    options_from(perturbed(s.truth, rng, 20 * kPi / 180, 0.2)));
    const PoseError e = pose_error(r.T_camera_laser, s.truth);
    if (r.converged && e.rotation_deg < 0.05 && e.translation_m < 0.01) ++success;
  }
  RecordProperty("convergence_rate_percent", success);
  std::printf("[ extrinsics ] converged from +-20 deg / +-0.2 m: %d / 100 starts\n", success);
  EXPECT_GE(success, 95);
}

TEST(Extrinsics, CovarianceCoversTheTrueError) {
  // Over 200 seeded noise draws delta^T Cov^-1 delta < chi2_6(0.95) in ~95 % of cases.
  int covered = 0;
  constexpr int kDraws = 200;
  double worst_rotation_deg = 0;
  for (int draw = 0; draw < kDraws; ++draw) {
    const Session s = random_session(9000 + static_cast<std::uint64_t>(draw));
    const auto r = solve_extrinsics(s.data, test_camera(), options_from(s.truth));
    ASSERT_TRUE(r.converged) << "draw " << draw << ": " << r.message;
    const PoseError e = pose_error(r.T_camera_laser, s.truth);
    worst_rotation_deg = std::max(worst_rotation_deg, e.rotation_deg);
    if (mahalanobis_sq(e, r.covariance) < kChi2Six95) ++covered;
  }
  const double coverage = static_cast<double>(covered) / kDraws;
  std::printf("[ extrinsics ] covariance coverage at 95 %%: %.3f (worst rotation %.4f deg)\n",
              coverage, worst_rotation_deg);
  EXPECT_GE(coverage, 0.90);
  EXPECT_LE(coverage, 0.99);
}

TEST(Extrinsics, GivenPixelSigmaScalesTheCovariance) {
  const Session s = random_session(3);
  ExtrinsicsOptions o = options_from(s.truth);
  const auto from_residuals = solve_extrinsics(s.data, test_camera(), o);
  o.pixel_sigma_px = 2 * from_residuals.sigma_px;
  const auto given = solve_extrinsics(s.data, test_camera(), o);
  ASSERT_TRUE(from_residuals.converged && given.converged);
  EXPECT_DOUBLE_EQ(given.sigma_px, o.pixel_sigma_px);
  EXPECT_NEAR((given.covariance - 4 * from_residuals.covariance).norm(), 0,
              1e-9 * given.covariance.norm());
}

TEST(Extrinsics, ProjectionJacobianMatchesNumericalDifferences) {
  std::mt19937_64 rng(11);
  const camera::CameraModel cam = test_camera();
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Isometry3 T = random_rig(rng);
    std::uniform_real_distribution<double> u(-1, 1), z(1.5, 5);
    const Vec3 p_laser = T.inverse() * Vec3(u(rng), u(rng), z(rng));
    const auto J = projection_jacobian(cam, T, p_laser);
    const auto pixel = [&](const Eigen::Matrix<double, 6, 1>& delta) {
      Isometry3 Tp = T;
      const Vec3 w = delta.head<3>();
      Tp.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T.linear();
      Tp.translation() += delta.tail<3>();
      const Vec3 p = Tp * p_laser;
      return Vec2(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy);
    };
    constexpr double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> plus = Eigen::Matrix<double, 6, 1>::Zero(), minus;
      plus(k) = h;
      minus = -plus;
      const Vec2 numeric = (pixel(plus) - pixel(minus)) / (2 * h);
      EXPECT_NEAR((numeric - J.col(k)).norm(), 0, 1e-4 * (1 + J.col(k).norm())) << "column " << k;
    }
  }
}

TEST(Extrinsics, GradientVanishesAtTheOptimum) {
  // J^T r = 0 at a least-squares optimum: ties the solver's optimum to the Jacobian that the
  // covariance uses.
  const Session s = random_session(21);
  const camera::CameraModel cam = test_camera();
  const auto r = solve_extrinsics(s.data, cam, options_from(s.truth));
  ASSERT_TRUE(r.converged);
  Eigen::Matrix<double, 6, 1> gradient = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> scale = Eigen::Matrix<double, 6, 1>::Zero();
  const auto errors = reprojection_errors(s.data, cam, r.T_camera_laser, r.covariance);
  for (std::size_t i = 0; i < s.data.size(); ++i) {
    const auto J = projection_jacobian(cam, r.T_camera_laser, s.data[i].point_laser);
    gradient += J.transpose() * errors.error_px[i];
    scale += (J.transpose() * errors.error_px[i]).cwiseAbs();
  }
  for (int k = 0; k < 6; ++k) EXPECT_LT(std::abs(gradient(k)), 1e-6 * scale(k)) << k;
}

TEST(Extrinsics, PredictedPixelCovarianceMatchesMonteCarlo) {
  // One rig, one test corner; 200 noise draws of the training pixels. The spread of the
  // predicted pixel of an unseen corner is what predicted_covariance states.
  const Session base = random_session(31, 18, 0.0);
  const camera::CameraModel cam = test_camera();
  Correspondence probe;
  probe.point_laser = base.truth.inverse() * Vec3(0.6, -0.4, 3.0);
  probe.pixel = Vec2(0, 0);
  std::vector<Vec2> predictions;
  Eigen::Matrix2d stated = Eigen::Matrix2d::Zero();
  std::mt19937_64 rng(32);
  std::normal_distribution<double> noise(0, 0.5);
  constexpr int kDraws = 200;
  for (int draw = 0; draw < kDraws; ++draw) {
    std::vector<Correspondence> data = base.data;
    for (std::size_t i = 0; i < data.size(); ++i) {
      data[i].pixel = base.exact_pixel[i] + Vec2(noise(rng), noise(rng));
    }
    ExtrinsicsOptions o = options_from(base.truth);
    o.pixel_sigma_px = 0.5;
    const auto r = solve_extrinsics(data, cam, o);
    ASSERT_TRUE(r.converged) << r.message;
    const auto e = reprojection_errors({probe}, cam, r.T_camera_laser, r.covariance);
    predictions.push_back(-e.error_px[0]);  // error = 0 - predicted
    stated += e.predicted_covariance[0] / kDraws;
  }
  Vec2 mean(0, 0);
  for (const Vec2& p : predictions) mean += p / kDraws;
  Eigen::Matrix2d sample = Eigen::Matrix2d::Zero();
  for (const Vec2& p : predictions) sample += (p - mean) * (p - mean).transpose() / (kDraws - 1);
  // Variances within ~25 % (a sample variance of 200 draws has ~10 % relative spread).
  EXPECT_NEAR(sample(0, 0) / stated(0, 0), 1.0, 0.25);
  EXPECT_NEAR(sample(1, 1) / stated(1, 1), 1.0, 0.25);
  const double stated_corr = stated(0, 1) / std::sqrt(stated(0, 0) * stated(1, 1));
  const double sample_corr = sample(0, 1) / std::sqrt(sample(0, 0) * sample(1, 1));
  EXPECT_NEAR(sample_corr, stated_corr, 0.2);
}

TEST(Extrinsics, HuberLossResistsOutliers) {
  Session s = random_session(41);
  for (std::size_t i = 0; i < s.data.size(); i += 12) s.data[i].pixel += Vec2(25, -18);
  ExtrinsicsOptions plain = options_from(s.truth), robust = plain;
  robust.huber_px = 1.0;
  const auto a = solve_extrinsics(s.data, test_camera(), plain);
  const auto b = solve_extrinsics(s.data, test_camera(), robust);
  ASSERT_TRUE(a.converged && b.converged);
  const PoseError ea = pose_error(a.T_camera_laser, s.truth);
  const PoseError eb = pose_error(b.T_camera_laser, s.truth);
  EXPECT_LT(eb.rotation_deg, 0.5 * ea.rotation_deg);
  EXPECT_LT(eb.rotation_deg, 0.1);
}

}  // namespace
}  // namespace chronoscan::calib
