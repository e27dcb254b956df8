// The extrinsics' train/test reports and fig. 4.17: the 1-sigma ellipse's geometry, the
// expected error spreads against Monte Carlo on a synthetic rig (the fraction of errors
// inside a 2-D 1-sigma ellipse is 1 - e^-1/2 = 39.3 %), the split, table, JSON and SVG.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <string>

#include "chronoscan/calib/session.hpp"
#include "chronoscan/experiments/calib_plots.hpp"

namespace cc = chronoscan::calib;
namespace ex = chronoscan::experiments;
using chronoscan::camera::CameraModel;

namespace {

CameraModel test_camera() {
  CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

struct Rig {
  cc::Isometry3 T_camera_laser;
  std::vector<cc::Correspondence> data;
};

// `poses` x 8 corners of a 0.8 x 0.6 x 0.2 m target 2-4 m ahead, pixels with noise sigma_px.
Rig synthetic_rig(std::uint64_t seed, int poses, double sigma_px) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, sigma_px);
  Rig rig;
  rig.T_camera_laser =
      cc::to_isometry({{0.05 + 0.02 * u(rng), 0.1, -0.05}, {-90 + u(rng), u(rng), u(rng)}});
  const CameraModel cam = test_camera();
  for (int p = 0; p < poses; ++p) {
    const cc::Vec3 centre(0.8 * u(rng), 0.5 * u(rng), 3 + u(rng));
    for (int k = 0; k < 8; ++k) {
      const cc::Vec3 Xc =
          centre + cc::Vec3((k % 4 < 2 ? -0.4 : 0.4) * (k < 4 ? 0.5 : 1),
                            ((k % 4 == 0 || k % 4 == 3) ? -0.3 : 0.3) * (k < 4 ? 0.5 : 1),
                            k < 4 ? -0.2 : 0.0);
      const cc::Vec2 px =
          *chronoscan::camera::project_rectified(cam, Xc) + cc::Vec2(noise(rng), noise(rng));
      rig.data.push_back({rig.T_camera_laser.inverse() * Xc, px, p, k});
    }
  }
  return rig;
}

ex::ExtrinsicsSplit split_of(const Rig& rig, int test_poses, std::uint64_t seed) {
  cc::ExtrinsicsOptions o;
  std::mt19937_64 rng(seed + 1000);
  std::uniform_real_distribution<double> u(-1, 1);
  o.initial_T_camera_laser =
      rig.T_camera_laser * cc::to_isometry({{0.03 * u(rng), 0.03 * u(rng), 0.03 * u(rng)},
                                            {3 * u(rng), 3 * u(rng), 3 * u(rng)}});
  return ex::solve_train_test(rig.data, test_camera(), o, test_poses);
}

// Errors whose Mahalanobis distance under `cov` is at most 1.
int inside(const cc::ReprojectionErrors& e, const Eigen::Matrix2d& cov) {
  int n = 0;
  for (const auto& v : e.error_px) n += v.dot(cov.inverse() * v) <= 1.0;
  return n;
}

}  // namespace

TEST(CalibPlots, SigmaEllipseLiesOnTheUnitMahalanobisCurve) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    SCOPED_TRACE("seed 3, trial " + std::to_string(trial));
    Eigen::Matrix2d A;
    A << u(rng), u(rng), u(rng), u(rng);
    const Eigen::Matrix2d cov = A * A.transpose() + 0.01 * Eigen::Matrix2d::Identity();
    const cc::Vec2 c(u(rng), u(rng));
    const std::vector<cc::Vec2> e = ex::sigma_ellipse(cov, c, 40);
    ASSERT_EQ(e.size(), 41u);
    EXPECT_EQ(e.front(), e.back());  // closed
    for (const auto& p : e) EXPECT_NEAR((p - c).dot(cov.inverse() * (p - c)), 1.0, 1e-9);
  }
  // Degenerate (a line) is allowed; invalid input is not.
  EXPECT_NO_THROW(ex::sigma_ellipse(Eigen::Vector2d(1, 0).asDiagonal(), cc::Vec2::Zero()));
  EXPECT_THROW(ex::sigma_ellipse(Eigen::Matrix2d::Identity(), cc::Vec2::Zero(), 2),
               std::invalid_argument);
  Eigen::Matrix2d bad;
  bad << 1, 0.5, 0, 1;
  EXPECT_THROW(ex::sigma_ellipse(bad, cc::Vec2::Zero()), std::invalid_argument);
  EXPECT_THROW(ex::sigma_ellipse(-Eigen::Matrix2d::Identity(), cc::Vec2::Zero()),
               std::invalid_argument);
}

TEST(CalibPlots, ExpectedCovarianceAddsOrRemovesThePrediction) {
  cc::ReprojectionErrors e;
  Eigen::Matrix2d a, b;
  a << 0.02, 0.01, 0.01, 0.04;
  b << 0.04, -0.01, -0.01, 0.02;
  e.predicted_covariance = {a, b, Eigen::Matrix2d::Constant(NAN)};  // NaN: behind the camera
  const Eigen::Matrix2d mean = 0.5 * (a + b);
  EXPECT_TRUE(ex::expected_error_covariance(e, 0.5, false)
                  .isApprox(0.25 * Eigen::Matrix2d::Identity() + mean, 1e-12));
  EXPECT_TRUE(ex::expected_error_covariance(e, 0.5, true)
                  .isApprox(0.25 * Eigen::Matrix2d::Identity() - mean, 1e-12));
  // A noise smaller than the prediction cannot give a negative spread.
  const Eigen::Matrix2d c = ex::expected_error_covariance(e, 0.01, true);
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c).eigenvalues().minCoeff(), 0.0);
}

TEST(CalibPlots, EllipsesHoldTheirShareOfTheErrors) {
  // Over 20 seeded rigs of 18 poses, 14 train / 4 test (sec. 4.2.6), sigma 0.5 px.
  int train_in = 0, train_n = 0, test_in = 0, test_n = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Rig rig = synthetic_rig(seed, 18, 0.5);
    const ex::ExtrinsicsSplit s = split_of(rig, 4, seed);
    ASSERT_TRUE(s.result.converged) << s.result.message;
    EXPECT_EQ(s.train_poses, 14);
    EXPECT_EQ(s.test_poses, 4);
    EXPECT_EQ(s.train.size(), 112u);
    EXPECT_EQ(s.test.size(), 32u);
    train_in += inside(s.train_errors,
                       ex::expected_error_covariance(s.train_errors, s.result.sigma_px, true));
    test_in += inside(s.test_errors,
                      ex::expected_error_covariance(s.test_errors, s.result.sigma_px, false));
    train_n += static_cast<int>(s.train.size());
    test_n += static_cast<int>(s.test.size());
  }
  const double expected = 1 - std::exp(-0.5);  // 0.393
  // Binomial standard errors: 0.010 (2240 training errors), 0.019 (640 test errors).
  EXPECT_NEAR(static_cast<double>(train_in) / train_n, expected, 0.04);
  EXPECT_NEAR(static_cast<double>(test_in) / test_n, expected, 0.07);
}

TEST(CalibPlots, TableJsonFileAndSvg) {
  const Rig rig = synthetic_rig(7, 18, 0.3);
  const ex::ExtrinsicsSplit s = split_of(rig, 4, 7);
  ASSERT_TRUE(s.result.converged);
  const std::string t = ex::extrinsics_table(s);
  EXPECT_NE(t.find("converged"), std::string::npos) << t;
  EXPECT_NE(t.find("  train     14      112"), std::string::npos) << t;
  EXPECT_NE(t.find("  test       4       32"), std::string::npos) << t;
  const nlohmann::json j = ex::extrinsics_summary_json(s);
  EXPECT_EQ(j["train"]["poses"], 14);
  EXPECT_EQ(j["test"]["correspondences"], 32);
  EXPECT_NEAR(j["test"]["rms_px"].get<double>(), s.test_errors.rms_px, 0);
  const cc::ExtrinsicsFile f = ex::extrinsics_file(s);
  ASSERT_TRUE(f.test.has_value());
  EXPECT_EQ(f.test->poses, 4);
  EXPECT_EQ(f.poses, 14);
  EXPECT_EQ(f.T_camera_laser.matrix(), s.result.T_camera_laser.matrix());
  const std::string svg = ex::reprojection_error_svg(s);
  EXPECT_EQ(svg.rfind("<?xml", 0) == 0 || svg.rfind("<svg", 0) == 0, true);
  for (const char* label :
       {"training 1-sigma", "test 1-sigma", "training mean", "test mean", "test, 4 poses"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  // Without a test set: no test row, no test series.
  const ex::ExtrinsicsSplit all = split_of(rig, 0, 7);
  EXPECT_EQ(all.test.size(), 0u);
  EXPECT_EQ(ex::extrinsics_table(all).find("  test "), std::string::npos);
  EXPECT_EQ(ex::reprojection_error_svg(all).find("test 1-sigma"), std::string::npos);
  EXPECT_FALSE(ex::extrinsics_file(all).test.has_value());
}
