// The peer (Zhang and Pless 2004) against ground truth: board planes seen by both sensors,
// laser points with the LMS200's range noise (sigma 15 mm), camera planes from rendered
// chessboard images.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "chronoscan/calib/plane_method.hpp"
#include "chronoscan/camera/render.hpp"

namespace chronoscan::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double max_angle_rad) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  return Eigen::AngleAxisd(max_angle_rad * u(rng), Vec3(n(rng), n(rng), n(rng)).normalized())
      .toRotationMatrix();
}

Isometry3 random_rig(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> length(0.1, 0.3);
  Isometry3 T = Isometry3::Identity();
  T.linear() = random_rotation(rng, 12 * kPi / 180);
  T.translation() = length(rng) * Vec3(n(rng), n(rng), n(rng)).normalized();
  return T;
}

struct PlaneSession {
  Isometry3 truth;
  std::vector<PlaneObservation> observations;
};

// `poses` boards (1.0 x 0.8 m) 2-4 m in front of the camera, tilted up to 40 deg; a grid of
// laser points on each with noise along the laser's ray. max_tilt_rad = 0: all parallel.
PlaneSession random_plane_session(std::uint64_t seed, int poses = 18, int grid = 12,
                                  double range_sigma_m = 0.015, double max_tilt_rad = 0.7) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0, 1);
  std::uniform_real_distribution<double> depth(2, 4), u(-1, 1);
  PlaneSession s;
  s.truth = random_rig(rng);
  for (int pose = 0; pose < poses; ++pose) {
    const Eigen::Matrix3d R = random_rotation(rng, max_tilt_rad);
    const Vec3 centre(u(rng) * 0.8, u(rng) * 0.5, depth(rng));
    PlaneObservation o;
    o.normal_camera = R * Vec3(0, 0, -1);  // towards the camera
    o.offset_m = o.normal_camera.dot(centre);
    for (int i = 0; i < grid; ++i) {
      for (int j = 0; j < grid; ++j) {
        const Vec3 on_board(1.0 * (i / (grid - 1.0) - 0.5), 0.8 * (j / (grid - 1.0) - 0.5), 0);
        const Vec3 p_laser = s.truth.inverse() * (R * on_board + centre);
        o.points_laser.push_back(p_laser + range_sigma_m * unit(rng) * p_laser.normalized());
      }
    }
    s.observations.push_back(o);
  }
  return s;
}

PlaneMethodOptions from(const Isometry3& guess) {
  PlaneMethodOptions o;
  o.initial_T_camera_laser = guess;
  return o;
}

TEST(PlaneMethod, RecoversTheTruthFromTheClosedForm) {
  double worst_rotation_deg = 0, worst_translation_m = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const PlaneSession s = random_plane_session(seed);
    const auto closed = plane_closed_form(s.observations);
    ASSERT_TRUE(closed.converged) << closed.message;
    const PoseError ec = pose_error(closed.T_camera_laser, s.truth);
    EXPECT_LT(ec.rotation_deg, 1.0);
    EXPECT_LT(ec.translation_m, 0.03);
    const auto r = solve_plane_extrinsics(s.observations, PlaneMethodOptions{});
    ASSERT_TRUE(r.converged) << r.message;
    const PoseError e = pose_error(r.T_camera_laser, s.truth);
    worst_rotation_deg = std::max(worst_rotation_deg, e.rotation_deg);
    worst_translation_m = std::max(worst_translation_m, e.translation_m);
    EXPECT_LT(e.rotation_deg, 0.3);
    EXPECT_LT(e.translation_m, 0.01);
    EXPECT_LE(r.rms_m, closed.rms_m + 1e-12);
    EXPECT_NEAR(r.rms_m, 0.015, 0.002);  // the range noise, seen along the normals
    EXPECT_LT(e.delta.dot(r.covariance.ldlt().solve(e.delta)), 22.46);  // chi2_6(0.999)
  }
  std::printf("[ plane method ] 10 rigs, 18 poses: worst rotation %.3f deg, translation %.2f mm\n",
              worst_rotation_deg, 1e3 * worst_translation_m);
}

TEST(PlaneMethod, ConvergesFromRoughGuesses) {
  const PlaneSession s = random_plane_session(21, 18, 8);
  const auto reference = solve_plane_extrinsics(s.observations, PlaneMethodOptions{});
  ASSERT_TRUE(reference.converged);
  int success = 0;
  for (int start = 0; start < 30; ++start) {
    std::mt19937_64 rng(700 + start);
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    Isometry3 guess = s.truth;
    guess.linear() = random_rotation(rng, 20 * kPi / 180) * s.truth.linear();
    guess.translation() += Vec3(u(rng), u(rng), u(rng));
    const auto r = solve_plane_extrinsics(s.observations, from(guess));
    if (r.converged && pose_error(r.T_camera_laser, reference.T_camera_laser).rotation_deg < 1e-4)
      ++success;
  }
  EXPECT_GE(success, 29);
}

TEST(PlaneMethod, CovarianceCoversTheTrueError) {
  int covered = 0;
  constexpr int kDraws = 60;
  for (int draw = 0; draw < kDraws; ++draw) {
    const PlaneSession s = random_plane_session(3000 + static_cast<std::uint64_t>(draw), 18, 8);
    const auto r = solve_plane_extrinsics(s.observations, from(s.truth));
    ASSERT_TRUE(r.converged) << r.message;
    const PoseError e = pose_error(r.T_camera_laser, s.truth);
    if (e.delta.dot(r.covariance.ldlt().solve(e.delta)) < 12.5916) ++covered;
  }
  const double coverage = static_cast<double>(covered) / kDraws;
  std::printf("[ plane method ] covariance coverage at 95 %%: %.3f\n", coverage);
  EXPECT_GE(coverage, 0.85);
  EXPECT_LE(coverage, 1.0);
}

TEST(PlaneMethod, DegenerateOrTooLittleDataIsNotConverged) {
  struct Case {
    const char* name;
    std::vector<PlaneObservation> observations;
    const char* message_part;
  };
  std::vector<Case> cases;
  cases.push_back(
      {"parallel", random_plane_session(31, 18, 6, 0.015, 0).observations, "degenerate"});
  // All normals in one pencil (boards turned about the camera's y axis only).
  PlaneSession pencil = random_plane_session(32, 8, 6);
  for (std::size_t i = 0; i < pencil.observations.size(); ++i) {
    auto& o = pencil.observations[i];
    const double a = 0.1 * static_cast<double>(i) - 0.4;
    const Vec3 point = o.normal_camera * o.offset_m;
    o.normal_camera = Vec3(std::sin(a), 0, -std::cos(a));
    o.offset_m = o.normal_camera.dot(point);
  }
  cases.push_back({"pencil", pencil.observations, "degenerate"});
  const PlaneSession s = random_plane_session(33, 18, 6);
  cases.push_back({"two", {s.observations[0], s.observations[1]}, "too few"});
  auto few_points = s.observations;
  few_points[4].points_laser.resize(2);
  cases.push_back({"two points", few_points, "laser points"});
  auto nan_point = s.observations;
  nan_point[2].points_laser[5].z() = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"nan point", nan_point, "non-finite"});
  auto bad_normal = s.observations;
  bad_normal[1].normal_camera *= 2;
  cases.push_back({"non-unit normal", bad_normal, "unit normal"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const auto r = solve_plane_extrinsics(c.observations, PlaneMethodOptions{});
    EXPECT_FALSE(r.converged);
    EXPECT_NE(r.message.find(c.message_part), std::string::npos) << r.message;
    EXPECT_FALSE(plane_closed_form(c.observations).converged);
  }
}

TEST(PlaneMethod, InvalidOptionsNameTheField) {
  PlaneMethodOptions o;
  EXPECT_EQ(o.validate(), "");
  o.max_iterations = 0;
  EXPECT_NE(o.validate().find("PlaneMethodOptions.max_iterations"), std::string::npos);
  const PlaneSession s = random_plane_session(41, 6, 5);
  EXPECT_THROW(solve_plane_extrinsics(s.observations, o), std::invalid_argument);
  Isometry3 bad = Isometry3::Identity();
  bad.linear()(2, 2) = std::numeric_limits<double>::quiet_NaN();
  o = from(bad);
  EXPECT_NE(o.validate().find("PlaneMethodOptions.initial_T_camera_laser"), std::string::npos);
  EXPECT_THROW(solve_plane_extrinsics(s.observations, o), std::invalid_argument);
}

}  // namespace
}  // namespace chronoscan::calib
