// The simulated skid-steer platform (platform.hpp): determinism, the odometry agreeing with
// the truth at t = 0 and drifting later only through slip and its own noise, the slip, the
// tilt's amplitudes, the arena, smooth commands and the covered interval.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/platform.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

double wrap(double a) { return std::remainder(a, 2 * kPi); }

/// Odometry and truth headings at t, and their difference (odometry minus truth), rad.
double heading_error(const cl::PlatformRun& r, double t) {
  const cl::Trajectory odo = cl::odometry_trajectory(r.odometry);
  return wrap(cl::heading_rad(odo.at(t).linear()) - cl::heading_rad(r.truth.at(t).linear()));
}

/// A platform whose odometry has no errors of its own.
cl::PlatformSpec perfect_wheels(cl::PlatformSpec s) {
  s.speed_noise = 0;
  s.speed_scale_error = 0;
  s.omega_noise_deg_s = 0;
  return s;
}

}  // namespace

TEST(Platform, DeterministicPerSeed) {
  cl::PlatformSpec s;
  s.seconds = 8;
  s.seed = 11;
  const cl::PlatformRun a = cl::simulate_platform(s), b = cl::simulate_platform(s);
  ASSERT_EQ(a.truth.times_s, b.truth.times_s);
  for (std::size_t i = 0; i < a.truth.times_s.size(); ++i)
    ASSERT_TRUE(a.truth.T_world_vehicle[i].isApprox(b.truth.T_world_vehicle[i], 0));
  ASSERT_EQ(a.odometry.samples.size(), b.odometry.samples.size());
  for (std::size_t i = 0; i < a.odometry.samples.size(); ++i) {
    EXPECT_EQ(a.odometry.samples[i].t_s, b.odometry.samples[i].t_s);
    EXPECT_EQ(a.odometry.samples[i].x_m, b.odometry.samples[i].x_m);
    EXPECT_EQ(a.odometry.samples[i].yaw_rad, b.odometry.samples[i].yaw_rad);
  }
  s.seed = 12;
  const cl::PlatformRun c = cl::simulate_platform(s);
  EXPECT_GT((c.truth.at(8).translation() - a.truth.at(8).translation()).norm(), 1e-3);
}

TEST(Platform, CoversTheRunAtBothRates) {
  cl::PlatformSpec s;
  s.seconds = 5;
  s.margin_s = 0.7;
  s.truth_hz = 150;
  s.odometry_hz = 37;
  const cl::PlatformRun r = cl::simulate_platform(s);
  const auto& t = r.truth.times_s;
  EXPECT_LE(t.front(), -0.7);
  EXPECT_GE(t.back(), 5.7);
  EXPECT_EQ(r.yaw_slip_rate_rad_s.size(), t.size());
  for (std::size_t i = 1; i < t.size(); ++i) ASSERT_NEAR(t[i] - t[i - 1], 1 / 150.0, 1e-12);
  const auto& o = r.odometry.samples;
  EXPECT_LE(o.front().t_s, -0.7);
  EXPECT_GE(o.back().t_s, 5.7);
  EXPECT_TRUE(r.odometry.has_velocities());
  for (std::size_t i = 1; i < o.size(); ++i) ASSERT_NEAR(o[i].t_s - o[i - 1].t_s, 1 / 37.0, 1e-12);
  // Its own clock: the odometry's samples are not the truth's.
  EXPECT_GT(std::abs(std::remainder(o.front().t_s, 1 / 150.0)), 1e-6);
}

TEST(Platform, OdometryAgreesWithTruthAtZeroAndDriftsLater) {
  std::vector<double> final_error_deg;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    cl::PlatformSpec s;
    s.seed = seed;
    const cl::PlatformRun r = cl::simulate_platform(s);
    const cl::Isometry3 odo0 = cl::odometry_trajectory(r.odometry).at(0);
    const cl::Isometry3 truth0 = r.truth.at(0);
    EXPECT_LT(odo0.translation().norm(), 1e-9);
    EXPECT_LT(truth0.translation().norm(), 1e-9);
    EXPECT_NEAR(cl::heading_rad(odo0.linear()), kPi / 2, 1e-9);
    EXPECT_NEAR(cl::heading_rad(truth0.linear()), kPi / 2, 1e-9);
    final_error_deg.push_back(std::abs(heading_error(r, s.seconds)) / kDeg);
  }
  std::sort(final_error_deg.begin(), final_error_deg.end());
  // Several degrees after 20 s (docs/laser-formats.md: about 8 degrees median over 50 seeds).
  EXPECT_GT(final_error_deg[6], 2);
  EXPECT_LT(final_error_deg[6], 30);
}

// Oracle: with no slip and perfect wheels the odometry is the truth's heading and position
// (both integrate the same commands), so any drift comes from the slip and the wheels.
TEST(Platform, WithoutSlipAndNoiseOdometryIsTheTruth) {
  cl::PlatformSpec s = perfect_wheels(cl::PlatformSpec{});
  s.seconds = 15;
  s.slip_fraction_mean = 0;
  s.slip_fraction_sigma = 0;
  s.slip_rate_sigma_deg_s = 0;
  const cl::PlatformRun r = cl::simulate_platform(s);
  const cl::Trajectory odo = cl::odometry_trajectory(r.odometry);
  for (double t = -1; t <= 16; t += 0.25) {
    SCOPED_TRACE("t " + std::to_string(t));
    EXPECT_LT(std::abs(heading_error(r, t)), 0.02 * kDeg);
    EXPECT_LT((odo.at(t).translation() - r.truth.at(t).translation()).norm(), 2e-3);
  }
  for (double x : r.yaw_slip_rate_rad_s) ASSERT_EQ(x, 0);
}

// The true heading changes by the wheels' yaw rate plus the slip rate (trapezoidal sums
// over the truth's samples; the wheels' rate from a noise-free odometry).
TEST(Platform, SlipIsPresentAndAccountsForTheHeadingDifference) {
  cl::PlatformSpec s = perfect_wheels(cl::PlatformSpec{});
  s.seconds = 12;
  s.seed = 5;
  const cl::PlatformRun r = cl::simulate_platform(s);
  const auto& t = r.truth.times_s;
  double slip = 0, mean_sq = 0;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    slip += 0.5 * (t[i + 1] - t[i]) * (r.yaw_slip_rate_rad_s[i] + r.yaw_slip_rate_rad_s[i + 1]);
    mean_sq += r.yaw_slip_rate_rad_s[i] * r.yaw_slip_rate_rad_s[i];
  }
  EXPECT_GT(std::sqrt(mean_sq / static_cast<double>(t.size())), 0.2 * kDeg);
  const double truth_turn = wrap(cl::heading_rad(r.truth.T_world_vehicle.back().linear()) -
                                 cl::heading_rad(r.truth.T_world_vehicle.front().linear()));
  const cl::Trajectory odo = cl::odometry_trajectory(r.odometry);
  const double wheel_turn =
      cl::heading_rad(odo.at(t.back()).linear()) - cl::heading_rad(odo.at(t.front()).linear());
  EXPECT_NEAR(wrap(truth_turn - wheel_turn - slip), 0, 0.05 * kDeg);
  EXPECT_GT(std::abs(slip), 0.2 * kDeg);
}

TEST(Platform, RollAndPitchStayWithinTheirSpec) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    cl::PlatformSpec s;
    s.seed = seed;
    s.tilt_offset_deg = 1.5;
    s.tilt_amplitude_deg = 2.5;
    const cl::PlatformRun r = cl::simulate_platform(s);
    double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
    for (const cl::Isometry3& T : r.truth.T_world_vehicle) {
      EXPECT_EQ(T.translation().z(), 0);
      const cl::Vec3 rpy = cl::rpy_deg_from_rotation(T.linear());
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], rpy[a]);
        hi[a] = std::max(hi[a], rpy[a]);
      }
    }
    for (int a = 0; a < 2; ++a) {
      EXPECT_GE(lo[a], -(1.5 + 2 * 2.5) - 1e-9);
      EXPECT_LE(hi[a], 1.5 + 2 * 2.5 + 1e-9);
      EXPECT_GT(hi[a] - lo[a], 1.0);  // it does oscillate
    }
  }
  cl::PlatformSpec flat;
  flat.tilt_offset_deg = 0;
  flat.tilt_amplitude_deg = 0;
  const cl::PlatformRun r = cl::simulate_platform(flat);
  // Untilted, the truth is planar_pose of its own position and heading.
  for (std::size_t i = 0; i < r.truth.times_s.size(); i += 97) {
    const cl::Isometry3& T = r.truth.T_world_vehicle[i];
    const cl::Isometry3 p =
        cl::planar_pose(T.translation().x(), T.translation().y(), cl::heading_rad(T.linear()));
    EXPECT_TRUE(T.isApprox(p, 1e-12)) << i;
  }
}

TEST(Platform, StaysInTheArenaTurnsAndReverses) {
  bool reversed = false, turned = false;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    cl::PlatformSpec s;
    s.seed = seed;
    s.seconds = 40;
    s.speed_mps = 1;
    const cl::PlatformRun r = cl::simulate_platform(s);
    double far = 0;
    for (const cl::Isometry3& T : r.truth.T_world_vehicle)
      far = std::max(far, T.translation().head<2>().norm());
    EXPECT_LT(far, s.arena_radius_m + 2.5);
    for (const cl::OdometrySample& o : r.odometry.samples) {
      reversed = reversed || o.v_mps < -0.5;
      turned = turned || std::abs(o.omega_rad_s) > 20 * kDeg;
    }
  }
  EXPECT_TRUE(reversed);
  EXPECT_TRUE(turned);
}

// Commands ramp: no jump in the wheels' speed or yaw rate between odometry samples.
TEST(Platform, CommandsChangeSmoothly) {
  cl::PlatformSpec s = perfect_wheels(cl::PlatformSpec{});
  s.seconds = 30;
  s.speed_mps = 0.8;
  const cl::PlatformRun r = cl::simulate_platform(s);
  const auto& o = r.odometry.samples;
  double accel = 0, yaw_accel = 0;
  for (std::size_t i = 1; i < o.size(); ++i) {
    const double dt = o[i].t_s - o[i - 1].t_s;
    accel = std::max(accel, std::abs(o[i].v_mps - o[i - 1].v_mps) / dt);
    yaw_accel = std::max(yaw_accel, std::abs(o[i].omega_rad_s - o[i - 1].omega_rad_s) / dt);
  }
  // A smoothstep over 0.5 s peaks at 1.5 x change / 0.5 s; the largest change is
  // 1.5 x speed (a turn at half speed into a reversed run) or 2 x the turn rate.
  EXPECT_LE(accel, 3 * 1.5 * 0.8 * 1.01);
  EXPECT_LE(yaw_accel, 3 * 2 * s.turn_rate_deg_s * kDeg * 1.01);
  EXPECT_GT(accel, 0.1);
}

TEST(Platform, ValidateNamesTheField) {
  struct Case {
    void (*set)(cl::PlatformSpec&);
    const char* field;
  };
  const std::vector<Case> cases = {
      {[](cl::PlatformSpec& s) { s.seconds = 0; }, "PlatformSpec.seconds"},
      {[](cl::PlatformSpec& s) { s.speed_mps = -1; }, "PlatformSpec.speed_mps"},
      {[](cl::PlatformSpec& s) { s.margin_s = NAN; }, "PlatformSpec.margin_s"},
      {[](cl::PlatformSpec& s) { s.reverse_probability = 1.5; },
       "PlatformSpec.reverse_probability"},
      {[](cl::PlatformSpec& s) { s.slip_correlation_s = 0; }, "PlatformSpec.slip_correlation_s"},
      {[](cl::PlatformSpec& s) { s.tilt_max_hz = 0.01; }, "PlatformSpec.tilt_max_hz"},
      {[](cl::PlatformSpec& s) { s.odometry_hz = 0; }, "PlatformSpec.odometry_hz"},
      {[](cl::PlatformSpec& s) { s.truth_hz = INFINITY; }, "PlatformSpec.truth_hz"},
  };
  EXPECT_EQ(cl::PlatformSpec{}.validate(), "");
  for (const Case& c : cases) {
    cl::PlatformSpec s;
    c.set(s);
    SCOPED_TRACE(c.field);
    EXPECT_EQ(s.validate().rfind(c.field, 0), 0u) << s.validate();
    try {
      cl::simulate_platform(s);
      FAIL();
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), s.validate());
    }
  }
}
