// Wheel-odometry files (odometry.hpp): the CSV parser's good and bad inputs (table-driven),
// yaw unwrapping, round trips, and the planar pose <-> heading convention.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/laser/odometry.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string error_of(const std::string& text) {
  try {
    cl::parse_odometry_csv(text, "odo.csv");
  } catch (const cl::OdometryError& e) {
    return e.what();
  }
  return "";
}

cl::Odometry random_odometry(std::mt19937_64& rng, bool velocities) {
  std::uniform_real_distribution<double> u(-1, 1);
  cl::Odometry o;
  double t = 100 * u(rng), yaw = 3 * u(rng);
  for (int i = 0; i < 50; ++i) {
    cl::OdometrySample s;
    t += 0.02 * (1.5 + u(rng));
    yaw += 0.5 * u(rng);
    s.t_s = t;
    s.x_m = 50 * u(rng);
    s.y_m = 1e-7 * u(rng);
    s.yaw_rad = yaw;
    if (velocities) {
      s.v_mps = u(rng);
      s.omega_rad_s = 0.3 * u(rng);
    }
    o.samples.push_back(s);
  }
  return o;
}

}  // namespace

TEST(OdometryCsv, ParsesGoodInputs) {
  struct Case {
    const char* name;
    std::string text;
    std::size_t samples;
    bool velocities;
    double last_t, last_x, last_yaw;
  };
  const std::vector<Case> cases = {
      {"plain", "t,x,y,yaw\n0,0,0,1.5\n0.02,0.01,0,1.5\n", 2, false, 0.02, 0.01, 1.5},
      {"velocities", "t,x,y,yaw,v,omega\n0,0,0,0,0.5,0.1\n", 1, true, 0, 0, 0},
      {"comments, blanks, CRLF, spaces",
       "# robot log\r\n\r\n t , x , y , yaw \r\n# a comment\r\n1, 2 ,3,\t-0.5\r\n\n", 1, false, 1,
       2, -0.5},
      {"no final newline", "t,x,y,yaw\n-3,1e3,+2,.25", 1, false, -3, 1000, 0.25},
      {"negative speed", "t,x,y,yaw,v,omega\n0,0,0,0,-0.3,0\n1,-0.3,0,0,-0.3,0\n", 2, true, 1, -0.3,
       0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const cl::Odometry o = cl::parse_odometry_csv(c.text, "odo.csv");
    ASSERT_EQ(o.samples.size(), c.samples);
    EXPECT_EQ(o.has_velocities(), c.velocities);
    EXPECT_EQ(o.samples.back().t_s, c.last_t);
    EXPECT_EQ(o.samples.back().x_m, c.last_x);
    EXPECT_EQ(o.samples.back().yaw_rad, c.last_yaw);
    if (!c.velocities) {
      EXPECT_TRUE(std::isnan(o.samples.back().v_mps));
    }
  }
}

TEST(OdometryCsv, RejectsBadInputsNamingFileAndLine) {
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {"", "odo.csv:1: expected the header 't,x,y,yaw'"},
      {"# only a comment\n\n", "odo.csv:3: expected the header"},
      {"t,x,y,yaw\n", "odo.csv:2: no samples"},
      {"t,x,y\n0,0,0\n", "odo.csv:1: expected the header"},
      {"t,x,y,yaw,v\n0,0,0,0,0\n", "odo.csv:1: expected the header"},
      {"time,x,y,yaw\n", "odo.csv:1: expected the header"},
      {"t,x,y,yaw\n0,0,0\n", "odo.csv:2: expected 4 fields, found 3"},
      {"t,x,y,yaw\n0,0,0,0,1\n", "odo.csv:2: expected 4 fields, found 5"},
      {"t,x,y,yaw,v,omega\n0,0,0,0\n", "odo.csv:2: expected 6 fields, found 4"},
      {"t,x,y,yaw\n0,0,0,0\n1,nan,0,0\n", "odo.csv:3: x: 'nan' is not finite"},
      {"t,x,y,yaw\ninf,0,0,0\n", "odo.csv:2: t: 'inf' is not finite"},
      {"t,x,y,yaw,v,omega\n0,0,0,0,1,-inf\n", "odo.csv:2: omega: '-inf' is not finite"},
      {"t,x,y,yaw\n0,1e999,0,0\n", "odo.csv:2: x: '1e999' is out of range"},
      {"t,x,y,yaw\n0,0,abc,0\n", "odo.csv:2: y: 'abc' is not a number"},
      {"t,x,y,yaw\n0,0,,0\n", "odo.csv:2: y: '' is not a number"},
      {"t,x,y,yaw\n0,0,0,1.5rad\n", "odo.csv:2: yaw: '1.5rad' is not a number"},
      {"t,x,y,yaw\n1,0,0,0\n1,0,0,0\n", "odo.csv:3: t: 1 does not increase (previous 1)"},
      {"t,x,y,yaw\n1,0,0,0\n# c\n0.5,0,0,0\n", "odo.csv:4: t: 0.5 does not increase"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind(c.expected, 0), 0u) << e;
  }
}

TEST(OdometryCsv, UnwrapsYaw) {
  // A log that wraps its heading into (-pi, pi] while turning anticlockwise through it.
  const cl::Odometry o = cl::parse_odometry_csv(
      "t,x,y,yaw\n0,0,0,3.0\n1,0,0,-3.1\n2,0,0,-2.5\n3,0,0,3.1\n4,0,0,9.5\n", "odo.csv");
  ASSERT_EQ(o.samples.size(), 5u);
  EXPECT_EQ(o.samples[0].yaw_rad, 3.0);
  EXPECT_NEAR(o.samples[1].yaw_rad, 2 * kPi - 3.1, 1e-12);
  EXPECT_NEAR(o.samples[2].yaw_rad, 2 * kPi - 2.5, 1e-12);
  EXPECT_NEAR(o.samples[3].yaw_rad, 3.1, 1e-12);  // back the other way
  EXPECT_NEAR(o.samples[4].yaw_rad, 9.5 - 2 * kPi, 1e-12);
  for (std::size_t i = 1; i < o.samples.size(); ++i)
    EXPECT_LE(std::abs(o.samples[i].yaw_rad - o.samples[i - 1].yaw_rad), kPi);
}

TEST(OdometryCsv, RoundTripsExactly) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const bool velocities = seed % 2 == 0;
    const cl::Odometry a = random_odometry(rng, velocities);
    const std::string text = cl::format_odometry_csv(a);
    EXPECT_EQ(text.substr(0, text.find('\n')), velocities ? "t,x,y,yaw,v,omega" : "t,x,y,yaw");
    const cl::Odometry b = cl::parse_odometry_csv(text, "again");
    ASSERT_EQ(b.samples.size(), a.samples.size());
    EXPECT_EQ(b.has_velocities(), velocities);
    for (std::size_t i = 0; i < a.samples.size(); ++i) {
      EXPECT_EQ(b.samples[i].t_s, a.samples[i].t_s);
      EXPECT_EQ(b.samples[i].x_m, a.samples[i].x_m);
      EXPECT_EQ(b.samples[i].y_m, a.samples[i].y_m);
      EXPECT_EQ(b.samples[i].yaw_rad, a.samples[i].yaw_rad);
      if (velocities) {
        EXPECT_EQ(b.samples[i].v_mps, a.samples[i].v_mps);
        EXPECT_EQ(b.samples[i].omega_rad_s, a.samples[i].omega_rad_s);
      }
    }
  }
}

TEST(OdometryCsv, ReadsFilesAndNamesMissingOnes) {
  chronoscan::testing::TempDir dir("odometry");
  const std::string path = dir.file("odo.csv");
  std::ofstream(path) << "t,x,y,yaw\n0,1,2,0.5\n";
  const cl::Odometry o = cl::read_odometry_csv(path);
  ASSERT_EQ(o.samples.size(), 1u);
  EXPECT_EQ(o.samples[0].y_m, 2);
  try {
    cl::read_odometry_csv(dir.file("missing.csv"));
    FAIL();
  } catch (const cl::OdometryError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.csv"), std::string::npos);
  }
  std::ofstream(path) << "t,x,y,yaw\n0,1\n";
  try {
    cl::read_odometry_csv(path);
    FAIL();
  } catch (const cl::OdometryError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ":2:", 0), 0u) << e.what();
  }
}

// The vehicle's forward axis (+y) points at the heading; heading_rad inverts planar_pose,
// also for tilted poses Rz(heading - 90) Ry(pitch) Rx(roll).
TEST(PlanarPose, HeadingRoundTripProperty) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 500; ++i) {
    SCOPED_TRACE("case " + std::to_string(i));
    const double x = 20 * u(rng), y = 20 * u(rng), yaw = kPi * u(rng);
    const cl::Isometry3 p = cl::planar_pose(x, y, yaw);
    EXPECT_NEAR(cl::heading_rad(p.linear()), yaw, 1e-12);
    const cl::Vec3 forward = p.linear() * cl::Vec3::UnitY();
    EXPECT_NEAR(forward.x(), std::cos(yaw), 1e-12);
    EXPECT_NEAR(forward.y(), std::sin(yaw), 1e-12);
    EXPECT_NEAR(forward.z(), 0, 1e-15);
    EXPECT_NEAR((p.translation() - cl::Vec3(x, y, 0)).norm(), 0, 0);
    // Unwrapped headings give the same pose; the heading comes back in (-pi, pi].
    const double h = cl::heading_rad(cl::planar_pose(x, y, yaw + 4 * kPi).linear());
    EXPECT_NEAR(h, yaw, 1e-11);
    EXPECT_GT(h, -kPi);
    EXPECT_LE(h, kPi);
    const double roll = 0.1 * u(rng), pitch = 0.1 * u(rng);
    const Eigen::Matrix3d tilted = p.linear() * Eigen::AngleAxisd(pitch, cl::Vec3::UnitY()) *
                                   Eigen::AngleAxisd(roll, cl::Vec3::UnitX());
    EXPECT_NEAR(cl::heading_rad(tilted), yaw, 1e-12);
  }
  // At heading 90 degrees the vehicle frame is the world frame.
  EXPECT_TRUE(cl::planar_pose(0, 0, kPi / 2).isApprox(cl::Isometry3::Identity(), 1e-15));
  EXPECT_NEAR(cl::heading_rad(Eigen::Matrix3d::Identity()), kPi / 2, 1e-15);
}

TEST(PlanarPose, OdometryTrajectoryHasOnePlanarPosePerSample) {
  const cl::Odometry o = cl::parse_odometry_csv("t,x,y,yaw\n0,0,0,1\n1,1,2,1.5\n", "odo.csv");
  const cl::Trajectory tr = cl::odometry_trajectory(o);
  ASSERT_EQ(tr.times_s.size(), 2u);
  EXPECT_EQ(tr.times_s[1], 1);
  EXPECT_TRUE(tr.T_world_vehicle[1].isApprox(cl::planar_pose(1, 2, 1.5), 1e-15));
  EXPECT_NEAR(cl::heading_rad(tr.at(0.5).linear()), 1.25, 1e-12);
  EXPECT_THROW(cl::odometry_trajectory(cl::Odometry{}), std::invalid_argument);
  EXPECT_FALSE(cl::Odometry{}.has_velocities());
}
