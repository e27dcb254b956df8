// The moving-platform correction (thesis sec. 4.1): the corrected trajectory of eq. (4.9)
// against closed forms, re-projection against a direct transform, the options' messages
// and the pipeline's input errors. End-to-end runs on simulated captures are in
// test_motion_correction_e2e.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "chronoscan/laser/motion_correction.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

/// A straight line: heading `heading` rad at `speed` m/s from (x0, y0), sampled at `hz`.
cl::Odometry straight_odometry(double heading, double speed, double seconds, double hz) {
  cl::Odometry o;
  for (int i = 0; i <= static_cast<int>(seconds * hz); ++i) {
    const double t = i / hz;
    o.samples.push_back(
        {t, 2 + speed * t * std::cos(heading), -1 + speed * t * std::sin(heading), heading});
  }
  return o;
}

/// The series a + b t (an exact degree-1 polynomial fit).
cl::SmoothSeries linear_series(double a, double b, double t0, double t1) {
  cl::SmoothingOptions o;
  o.method = cl::SmoothingMethod::kPolynomial;
  o.degree = 1;
  return cl::smooth_series({t0, t1}, {a + b * t0, a + b * t1}, {}, o);
}

std::string message_of(const cl::CorrectionOptions& o) { return o.validate(); }

}  // namespace

// A constant correction rate c on a straight odometry track (heading h, speed v): the true
// heading is h + c t and the true path the arc x(t) = x0 + v/c (sin(h + ct) - sin h),
// y(t) = y0 - v/c (cos(h + ct) - cos h).
TEST(CorrectedTrajectory, ConstantRateOnAStraightLineIsAnArc) {
  const double h = 20 * kDeg, v = 0.8, c = 6 * kDeg;
  const cl::Odometry odo = straight_odometry(h, v, 10, 50);
  const cl::SmoothSeries roll = linear_series(0.02, 0, 0, 10);
  const cl::SmoothSeries pitch = linear_series(-0.01, 0.001, 0, 10);
  const cl::SmoothSeries theta = linear_series(0, c, 0, 10);
  const cl::Trajectory traj = cl::corrected_trajectory(odo, roll, pitch, theta, 0.5, 9.5, 100);
  ASSERT_EQ(traj.times_s.size(), 901u);
  EXPECT_DOUBLE_EQ(traj.times_s.front(), 0.5);
  EXPECT_NEAR(traj.times_s.back(), 9.5, 1e-12);
  const double x0 = 2 + v * 0.5 * std::cos(h), y0 = -1 + v * 0.5 * std::sin(h);
  for (std::size_t j = 0; j < traj.times_s.size(); j += 50) {
    const double t = traj.times_s[j], dt = t - 0.5;
    SCOPED_TRACE("t = " + std::to_string(t));
    const double a0 = h + c * 0.5, a = h + c * t;
    const cl::Vec3 expected(x0 + v / c * (std::sin(a) - std::sin(a0)),
                            y0 - v / c * (std::cos(a) - std::cos(a0)), 0);
    EXPECT_LT((traj.T_world_vehicle[j].translation() - expected).norm(), 1e-5 * (1 + dt));
    // Rotation: Rz(heading - 90 deg) Ry(pitch) Rx(roll), heading = h + c t.
    const Eigen::Matrix3d R_expected = (Eigen::AngleAxisd(a - kPi / 2, cl::Vec3::UnitZ()) *
                                        Eigen::AngleAxisd(-0.01 + 0.001 * t, cl::Vec3::UnitY()) *
                                        Eigen::AngleAxisd(0.02, cl::Vec3::UnitX()))
                                           .toRotationMatrix();
    EXPECT_LT((traj.T_world_vehicle[j].linear() - R_expected).norm(), 1e-9);
  }
}

// A constant correction turns the whole odometry path about its start by that angle.
TEST(CorrectedTrajectory, ConstantCorrectionTurnsThePathAboutItsStart) {
  cl::Odometry odo;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  double x = 0, y = 0, yaw = 1;
  for (int i = 0; i <= 300; ++i) {  // a wandering path at 30 Hz
    odo.samples.push_back({i / 30.0, x, y, yaw});
    yaw += 0.02 * g(rng);
    x += 0.02 * std::cos(yaw);
    y += 0.02 * std::sin(yaw);
  }
  const double c = -0.3;
  const cl::SmoothSeries zero = linear_series(0, 0, 0, 10);
  const cl::Trajectory traj =
      cl::corrected_trajectory(odo, zero, zero, linear_series(c, 0, 0, 10), 0, 10, 77);
  const Eigen::Rotation2Dd R(c);
  const cl::Trajectory plain = cl::odometry_trajectory(odo);
  for (std::size_t j = 0; j < traj.times_s.size(); ++j) {
    const Eigen::Vector2d p = plain.at(traj.times_s[j]).translation().head<2>();
    const Eigen::Vector2d expected = R * p;  // the path starts at the origin
    ASSERT_LT((traj.T_world_vehicle[j].translation().head<2>() - expected).norm(), 1e-9) << j;
    const double heading = cl::heading_rad(traj.T_world_vehicle[j].linear());
    const double plain_heading = cl::heading_rad(plain.at(traj.times_s[j]).linear());
    EXPECT_NEAR(std::remainder(heading - plain_heading - c, 2 * kPi), 0, 1e-9);
  }
}

TEST(CorrectedTrajectory, RejectsBadArguments) {
  const cl::Odometry odo = straight_odometry(0, 1, 2, 10);
  const cl::SmoothSeries z = linear_series(0, 0, 0, 1);
  EXPECT_THROW(cl::corrected_trajectory({}, z, z, z, 0, 1, 10), std::invalid_argument);
  EXPECT_THROW(cl::corrected_trajectory(odo, z, z, z, 0, 1, 0), std::invalid_argument);
  EXPECT_THROW(cl::corrected_trajectory(odo, z, z, z, 1, 0, 10), std::invalid_argument);
  EXPECT_EQ(cl::corrected_trajectory(odo, z, z, z, 1, 1, 10).times_s.size(), 1u);
}

TEST(Reproject, MatchesTheDirectTransformOfEveryPoint) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  cl::Trajectory traj;
  for (int i = 0; i <= 40; ++i) {
    traj.times_s.push_back(0.25 * i);
    traj.T_world_vehicle.push_back(cl::pose_from_xyz_rpy(cl::Vec3(u(rng), u(rng), u(rng)) * 5,
                                                         cl::Vec3(u(rng), u(rng), u(rng)) * 30));
  }
  chronoscan::cloud::PointCloud c;
  for (int i = 0; i < 5000; ++i) {
    c.points.emplace_back(u(rng) * 10, u(rng) * 10, u(rng) * 3);
    c.viewpoints.emplace_back(0, 0, 0.6);
    c.normals.push_back(cl::Vec3(u(rng), u(rng), 1).normalized());
    c.times.push_back(5 + 6 * u(rng));  // some before and after the trajectory: clamped
  }
  c.extra.push_back({"beam", "double", std::vector<double>(c.size(), 3.0)});
  for (int threads : {1, 0}) {
    const auto out = cl::reproject(c, traj, threads);
    ASSERT_EQ(out.size(), c.size());
    ASSERT_EQ(out.extra.size(), 1u);
    for (std::size_t i = 0; i < c.size(); ++i) {
      // Independent interpolation: lerp the translation, slerp the rotation.
      const double t = std::clamp(c.times[i], 0.0, 10.0);
      const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(t / 0.25), 39);
      const double s = (t - 0.25 * static_cast<double>(k)) / 0.25;
      const auto& A = traj.T_world_vehicle[k];
      const auto& B = traj.T_world_vehicle[k + 1];
      const Eigen::Quaterniond q =
          Eigen::Quaterniond(A.linear()).slerp(s, Eigen::Quaterniond(B.linear()));
      const cl::Vec3 tr = (1 - s) * A.translation() + s * B.translation();
      ASSERT_LT((out.points[i] - (q * c.points[i] + tr)).norm(), 1e-9) << i;
      ASSERT_LT((out.viewpoints[i] - (q * c.viewpoints[i] + tr)).norm(), 1e-9) << i;
      ASSERT_LT((out.normals[i] - q * c.normals[i]).norm(), 1e-9) << i;
    }
  }
  chronoscan::cloud::PointCloud untimed;
  untimed.points.emplace_back(1, 2, 3);
  EXPECT_THROW(cl::reproject(untimed, traj), std::invalid_argument);
  EXPECT_THROW(cl::reproject(c, cl::Trajectory{}), std::invalid_argument);
}

TEST(CorrectionOptions, ValidateNamesTheBadFieldWithItsPrefix) {
  EXPECT_EQ(message_of({}), "");
  EXPECT_EQ(message_of(cl::thesis_correction_options()), "");
  cl::CorrectionOptions o;
  o.lines.min_points = 0;
  EXPECT_EQ(message_of(o).rfind("lines.", 0), 0u) << message_of(o);
  o = {};
  o.planes.distance_m = -1;
  EXPECT_EQ(message_of(o).rfind("planes.distance_m", 0), 0u) << message_of(o);
  o = {};
  o.yaw.match_angle_deg = 0;
  EXPECT_EQ(message_of(o).rfind("yaw.match_angle_deg", 0), 0u) << message_of(o);
  o = {};
  o.yaw_smoothing.degree = -1;
  EXPECT_EQ(message_of(o).rfind("yaw_smoothing.degree", 0), 0u) << message_of(o);
  o = {};
  o.tilt_smoothing.knot_spacing_s = 0;
  EXPECT_EQ(message_of(o).rfind("tilt_smoothing.", 0), 0u) << message_of(o);
  o = {};
  o.subclouds.min_fraction = 2;
  EXPECT_EQ(message_of(o).rfind("subclouds.min_fraction", 0), 0u) << message_of(o);
  o = {};
  o.tilt.lambda = -1;
  EXPECT_EQ(message_of(o).rfind("tilt.", 0), 0u) << message_of(o);
  o = {};
  o.points.max_range_m = 0;
  EXPECT_EQ(message_of(o).rfind("points.max_range_m", 0), 0u) << message_of(o);
  o = {};
  o.trajectory_hz = 0;
  EXPECT_EQ(message_of(o).rfind("trajectory_hz", 0), 0u) << message_of(o);
  o = {};
  o.max_unobservable_fraction = 1.5;
  EXPECT_EQ(message_of(o).rfind("max_unobservable_fraction", 0), 0u) << message_of(o);
  o = {};
  o.max_unobservable_gap_s = 0;
  EXPECT_EQ(message_of(o).rfind("max_unobservable_gap_s", 0), 0u) << message_of(o);
  o = {};
  o.passes = 0;
  EXPECT_EQ(message_of(o).rfind("passes", 0), 0u) << message_of(o);
  o = {};
  o.threads = -2;
  EXPECT_EQ(message_of(o).rfind("threads", 0), 0u) << message_of(o);
  try {
    cl::correct_motion(cl::MotionInput{}, cl::Odometry{}, o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "CorrectionOptions.threads must be >= 0");
  }
}

TEST(CorrectionOptions, ThesisConfiguration) {
  const cl::CorrectionOptions t = cl::thesis_correction_options();
  EXPECT_EQ(t.tilt_smoothing.method, cl::SmoothingMethod::kPolynomial);
  EXPECT_EQ(t.tilt_smoothing.degree, 4);
  EXPECT_EQ(t.yaw_smoothing.method, cl::SmoothingMethod::kPolynomial);
  EXPECT_EQ(t.yaw_smoothing.degree, 4);
  EXPECT_EQ(t.yaw.mode, cl::YawMode::kPairs);
  EXPECT_EQ(t.tilt.lambda, 1.0);
  EXPECT_EQ(t.passes, 1u);
}

TEST(CorrectMotion, InputErrorsAreRuntimeErrors) {
  cl::MotionInput input;
  input.vehicle.points.emplace_back(1, 0, 0);
  input.vehicle.times.push_back(0.5);
  input.subclouds.resize(1);
  const cl::Odometry odo = straight_odometry(0, 1, 2, 10);
  EXPECT_THROW(cl::correct_motion(input, odo), std::runtime_error);  // one sub-cloud
  input.subclouds.resize(2);
  input.vehicle.times[0] = 3;  // after the odometry
  try {
    cl::correct_motion(input, odo);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("does not cover"), std::string::npos) << e.what();
  }
}
