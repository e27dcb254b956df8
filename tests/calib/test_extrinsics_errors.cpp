// The extrinsics' failure cases, options, train/test split, pose error and reprojection
// errors (thesis sec. 4.2.5-4.2.6).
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

TEST(Extrinsics, TooLittleOrBadDataIsNotConverged) {
  const Session s = random_session(51);
  const camera::CameraModel cam = test_camera();
  const ExtrinsicsOptions o = options_from(s.truth);
  struct Case {
    const char* name;
    std::vector<Correspondence> data;
    const char* message_part;
  };
  std::vector<Case> cases;
  cases.push_back({"empty", {}, "too few"});
  cases.push_back({"five", {s.data.begin(), s.data.begin() + 5}, "too few"});
  cases.push_back({"two poses", {s.data.begin(), s.data.begin() + 16}, "2 poses"});
  std::vector<Correspondence> nan_data = s.data;
  nan_data[7].point_laser.y() = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"nan point", nan_data, "not finite"});
  std::vector<Correspondence> inf_data = s.data;
  inf_data[3].pixel.x() = std::numeric_limits<double>::infinity();
  cases.push_back({"inf pixel", inf_data, "not finite"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const auto r = solve_extrinsics(c.data, cam, o);
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find(c.message_part), std::string::npos) << r.message;
  }
}

TEST(Extrinsics, PointsBehindTheCameraAtTheOptimumAreNotConverged) {
  // -X projects to the same pixel as X: laser points at the mirror image of the truth,
  // solved from the truth's rotation, reach zero cost with every point behind the camera.
  const Session s = random_session(52, 18, 0.0);
  std::vector<Correspondence> behind = s.data;
  for (auto& c : behind) c.point_laser = s.truth.inverse() * (-(s.truth * c.point_laser));
  const auto r = solve_extrinsics(behind, test_camera(), options_from(s.truth));
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("behind the camera"), std::string::npos) << r.message;
}

TEST(Extrinsics, InvalidOptionsNameTheField) {
  struct Case {
    const char* field;
    ExtrinsicsOptions options;
  };
  std::vector<Case> cases;
  ExtrinsicsOptions o;
  o.pixel_sigma_px = -1;
  cases.push_back({"pixel_sigma_px", o});
  o = {};
  o.pixel_sigma_px = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"pixel_sigma_px", o});
  o = {};
  o.max_iterations = 0;
  cases.push_back({"max_iterations", o});
  o = {};
  o.huber_px = -0.5;
  cases.push_back({"huber_px", o});
  o = {};
  o.initial_T_camera_laser.linear() *= 2;
  cases.push_back({"initial_T_camera_laser", o});
  o = {};
  o.initial_T_camera_laser.translation().x() = std::numeric_limits<double>::infinity();
  cases.push_back({"initial_T_camera_laser", o});
  EXPECT_EQ(ExtrinsicsOptions{}.validate(), "");
  const Session s = random_session(61);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    EXPECT_NE(c.options.validate().find(std::string("ExtrinsicsOptions.") + c.field),
              std::string::npos)
        << c.options.validate();
    EXPECT_THROW(solve_extrinsics(s.data, test_camera(), c.options), std::invalid_argument);
  }
  camera::CameraModel bad = test_camera();
  bad.fx = 0;
  EXPECT_THROW(solve_extrinsics(s.data, bad, ExtrinsicsOptions{}), std::invalid_argument);
}

TEST(Extrinsics, SplitKeepsTheLastPosesForTesting) {
  const Session s = random_session(71);
  const auto [train, test] = split_train_test(s.data, 4);
  EXPECT_EQ(train.size(), 14u * 8u);  // the thesis's 112 / 32
  EXPECT_EQ(test.size(), 4u * 8u);
  for (const auto& c : train) EXPECT_LT(c.pose, 14);
  for (const auto& c : test) EXPECT_GE(c.pose, 14);
  EXPECT_EQ(split_train_test(s.data, 0).first.size(), s.data.size());
  EXPECT_EQ(split_train_test(s.data, 100).second.size(), s.data.size());
  EXPECT_THROW(split_train_test(s.data, -1), std::invalid_argument);
  // Pose indices need not be contiguous or sorted.
  std::vector<Correspondence> sparse = {s.data[0], s.data[8], s.data[16]};
  sparse[0].pose = 40;
  sparse[1].pose = 3;
  sparse[2].pose = 17;
  const auto split = split_train_test(sparse, 1);
  ASSERT_EQ(split.second.size(), 1u);
  EXPECT_EQ(split.second[0].pose, 40);
}

TEST(Extrinsics, PoseErrorOfAKnownPerturbation) {
  std::mt19937_64 rng(81);
  const Isometry3 truth = random_rig(rng);
  Isometry3 estimate = truth;
  const Vec3 w(0.01, -0.02, 0.005);
  estimate.linear() =
      Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * truth.linear();
  estimate.translation() += Vec3(0.003, 0, -0.004);
  const PoseError e = pose_error(estimate, truth);
  EXPECT_NEAR((e.delta.head<3>() - w).norm(), 0, 1e-12);
  EXPECT_NEAR((e.delta.tail<3>() - Vec3(0.003, 0, -0.004)).norm(), 0, 1e-12);
  EXPECT_NEAR(e.rotation_deg, w.norm() * 180 / kPi, 1e-10);
  EXPECT_NEAR(e.translation_m, 0.005, 1e-12);
  EXPECT_NEAR(pose_error(truth, truth).rotation_deg, 0,
              1e-12);  // exact 0 with GCC, 2e-16 with clang
}

TEST(Extrinsics, ReprojectionErrorsOfTheTruthAreTheNoise) {
  const Session s = random_session(91);
  const auto e = reprojection_errors(s.data, test_camera(), s.truth, Matrix6::Identity() * 1e-6);
  ASSERT_EQ(e.error_px.size(), s.data.size());
  Vec2 mean(0, 0);
  double sum_sq = 0;
  for (std::size_t i = 0; i < s.data.size(); ++i) {
    EXPECT_NEAR((e.error_px[i] - (s.data[i].pixel - s.exact_pixel[i])).norm(), 0, 1e-9);
    mean += e.error_px[i] / static_cast<double>(s.data.size());
    sum_sq += e.error_px[i].squaredNorm();
    EXPECT_GT(e.predicted_covariance[i].determinant(), 0);
  }
  EXPECT_NEAR((e.mean_px - mean).norm(), 0, 1e-12);
  EXPECT_NEAR(e.rms_px, std::sqrt(sum_sq / s.data.size()), 1e-12);
}

}  // namespace
}  // namespace chronoscan::calib
