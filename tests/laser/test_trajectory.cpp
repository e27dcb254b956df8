// Trajectories: interpolation (position lerp, attitude slerp, clamping), the straight-line
// generator, and the CSV format's round trips and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <string>

#include "chronoscan/laser/trajectory.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

Eigen::Matrix3d rzyx(double roll, double pitch, double yaw) {
  const auto rx = [](double a) {
    Eigen::Matrix3d m;
    m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return m;
  };
  const auto ry = [](double a) {
    Eigen::Matrix3d m;
    m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
    return m;
  };
  const auto rz = [](double a) {
    Eigen::Matrix3d m;
    m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return m;
  };
  return rz(yaw * kDeg) * ry(pitch * kDeg) * rx(roll * kDeg);
}

cl::Isometry3 pose(double x, double y, double z, double roll, double pitch, double yaw) {
  cl::Isometry3 p = cl::Isometry3::Identity();
  p.linear() = rzyx(roll, pitch, yaw);
  p.translation() = cl::Vec3(x, y, z);
  return p;
}

double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() / kDeg;
}

std::string error_of(const std::string& text) {
  try {
    cl::parse_trajectory_csv(text, "traj.csv");
  } catch (const cl::TrajectoryError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Trajectory, InterpolatesPositionLinearlyAndAttitudeBySlerp) {
  cl::Trajectory tr;
  tr.times_s = {0, 2, 3};
  tr.T_world_vehicle = {pose(0, 0, 0, 0, 0, 0), pose(2, 4, -2, 0, 0, 90),
                        pose(2, 4, -2, 30, 0, 90)};
  // Midpoints: half the yaw, half the way.
  const cl::Isometry3 mid = tr.at(1);
  EXPECT_LE((mid.translation() - cl::Vec3(1, 2, -1)).norm(), 1e-12);
  EXPECT_LE(rotation_angle_deg(mid.linear(), rzyx(0, 0, 45)), 1e-9);
  EXPECT_LE(rotation_angle_deg(tr.at(0.5).linear(), rzyx(0, 0, 22.5)), 1e-9);
  EXPECT_LE(rotation_angle_deg(tr.at(2.5).linear(), rzyx(15, 0, 90)), 1e-9);
  // At the samples and clamped outside.
  EXPECT_LE(rotation_angle_deg(tr.at(2).linear(), rzyx(0, 0, 90)), 1e-9);
  EXPECT_TRUE(tr.at(-5).isApprox(tr.T_world_vehicle.front()));
  EXPECT_TRUE(tr.at(0).isApprox(tr.T_world_vehicle.front()));
  EXPECT_TRUE(tr.at(3).isApprox(tr.T_world_vehicle.back()));
  EXPECT_TRUE(tr.at(1e9).isApprox(tr.T_world_vehicle.back()));
  EXPECT_THROW(tr.at(std::nan("")), std::invalid_argument);
  EXPECT_THROW(cl::Trajectory{}.at(0), std::invalid_argument);
}

TEST(Trajectory, SlerpTakesTheShortWayAndStaysOnTheGreatCircle) {
  // From yaw 170 to yaw -170: 20 degrees through 180, not 340 through 0.
  cl::Trajectory tr;
  tr.times_s = {10, 11};
  tr.T_world_vehicle = {pose(0, 0, 0, 0, 0, 170), pose(0, 0, 0, 0, 0, -170)};
  EXPECT_LE(rotation_angle_deg(tr.at(10.5).linear(), rzyx(0, 0, 180)), 1e-9);
  // A general rotation: the interpolant at fraction a is R0 * exp(a * log(R0^T R1)).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ang(-170, 170), frac(0, 1);
  for (int k = 0; k < 20; ++k) {
    const Eigen::Matrix3d r0 = rzyx(ang(rng), ang(rng) / 2, ang(rng));
    const Eigen::Matrix3d r1 = rzyx(ang(rng), ang(rng) / 2, ang(rng));
    tr.T_world_vehicle[0].linear() = r0;
    tr.T_world_vehicle[1].linear() = r1;
    const double a = frac(rng);
    Eigen::AngleAxisd rel(r0.transpose() * r1);
    const Eigen::Matrix3d expect =
        r0 * Eigen::AngleAxisd(a * rel.angle(), rel.axis()).toRotationMatrix();
    const Eigen::Matrix3d got = tr.at(10 + a).linear();
    EXPECT_LE(rotation_angle_deg(got, expect), 1e-7) << k;
    EXPECT_LE((got * got.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(Trajectory, StraightLine) {
  const cl::Trajectory tr = cl::straight_line_trajectory(2.0, 1.0, 2.0, 0.1);
  ASSERT_EQ(tr.times_s.size(), 11u);
  EXPECT_EQ(tr.times_s.front(), 1.0);
  EXPECT_EQ(tr.times_s.back(), 2.0);
  for (std::size_t i = 1; i < tr.times_s.size(); ++i) EXPECT_GT(tr.times_s[i], tr.times_s[i - 1]);
  EXPECT_LE((tr.at(1.55).translation() - cl::Vec3(0, 1.1, 0)).norm(), 1e-12);
  EXPECT_TRUE(tr.at(1.3).linear().isIdentity(1e-15));
  // A step that does not divide the interval still covers it.
  const cl::Trajectory odd = cl::straight_line_trajectory(1.0, 0.0, 1.0, 0.3);
  ASSERT_EQ(odd.times_s.size(), 5u);
  EXPECT_EQ(odd.times_s.back(), 1.0);
  EXPECT_EQ(cl::straight_line_trajectory(1.0, 5.0, 5.0).times_s.size(), 1u);
  EXPECT_THROW(cl::straight_line_trajectory(1.0, 0.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(cl::straight_line_trajectory(1.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(cl::straight_line_trajectory(std::nan(""), 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(cl::straight_line_trajectory(1.0, 0.0, 1e9, 1e-9), std::invalid_argument);
}

TEST(TrajectoryCsv, ParsesTheDocumentedLayout) {
  const char* text =
      "# a drive\n"
      "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\r\n"
      "0, 1, 2, 3, 0, 0, 90\n"
      "\n"
      "  # a comment between poses\n"
      "0.5,+1.5,-2,3e0,10,20,30";
  const cl::Trajectory tr = cl::parse_trajectory_csv(text, "doc");
  ASSERT_EQ(tr.times_s.size(), 2u);
  EXPECT_EQ(tr.times_s[1], 0.5);
  EXPECT_EQ(tr.T_world_vehicle[1].translation(), cl::Vec3(1.5, -2, 3));
  EXPECT_LE(rotation_angle_deg(tr.T_world_vehicle[0].linear(), rzyx(0, 0, 90)), 1e-12);
  EXPECT_LE(rotation_angle_deg(tr.T_world_vehicle[1].linear(), rzyx(10, 20, 30)), 1e-12);
  // R = Rz(yaw) Ry(pitch) Rx(roll): yaw 90 maps +x to +y.
  EXPECT_LE((tr.T_world_vehicle[0].linear() * cl::Vec3::UnitX() - cl::Vec3::UnitY()).norm(), 1e-15);
}

TEST(TrajectoryCsv, FormatParseRoundTrips) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-100, 100), ang(-179, 179), pitch(-89, 89);
  cl::Trajectory tr;
  double t = -3.25;
  for (int i = 0; i < 50; ++i) {
    t += 0.01 + std::abs(u(rng)) * 1e-3;
    tr.times_s.push_back(t);
    tr.T_world_vehicle.push_back(pose(u(rng), u(rng), u(rng), ang(rng), pitch(rng), ang(rng)));
  }
  // Gimbal lock and the edges of the angle ranges.
  tr.times_s.push_back(t + 1);
  tr.T_world_vehicle.push_back(pose(0, 0, 0, 25, 90, -40));
  tr.times_s.push_back(t + 2);
  tr.T_world_vehicle.push_back(pose(0, 0, 0, -180, -90, 180));
  tr.times_s.push_back(t + 3);
  tr.T_world_vehicle.push_back(pose(0, 0, 0, 180, 89.9999999, 180));
  const std::string text = cl::format_trajectory_csv(tr);
  EXPECT_EQ(text.rfind("t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n", 0), 0u);
  const cl::Trajectory back = cl::parse_trajectory_csv(text, "rt");
  ASSERT_EQ(back.times_s.size(), tr.times_s.size());
  for (std::size_t i = 0; i < tr.times_s.size(); ++i) {
    EXPECT_EQ(back.times_s[i], tr.times_s[i]);
    EXPECT_EQ(back.T_world_vehicle[i].translation(), tr.T_world_vehicle[i].translation());
    EXPECT_LE(rotation_angle_deg(back.T_world_vehicle[i].linear(), tr.T_world_vehicle[i].linear()),
              1e-10)
        << i;
  }
}

TEST(TrajectoryCsv, ErrorsNameSourceAndLine) {
  const std::string h = "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n";
  struct Case {
    std::string text;
    std::string where;
    std::string what;
  } cases[] = {
      {"", "traj.csv:1: ", "end of the file"},
      {"# nothing\n", "traj.csv:2: ", "end of the file"},
      {"t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n", "traj.csv:1: ", "expected the header"},
      {"t_s,x_m,y_m,z_m,roll_deg,pitch_deg\n", "traj.csv:1: ", "expected the header"},
      {h, "traj.csv:2: ", "no poses"},
      {h + "0,0,0,0,0,0\n", "traj.csv:2: ", "expected 7 fields, found 6"},
      {h + "0,0,0,0,0,0,0,0\n", "traj.csv:2: ", "more than 7 fields"},
      {h + "0,0,0,0,0,0,0\n1,0,0,x,0,0,0\n", "traj.csv:3: ", "z_m: 'x' is not a number"},
      {h + "0,0,0,0,0,0,\n", "traj.csv:2: ", "yaw_deg: '' is not a number"},
      {h + "0,0,0,0,nan,0,0\n", "traj.csv:2: ", "roll_deg: 'nan' is not finite"},
      {h + "0,0,0,0,0,inf,0\n", "traj.csv:2: ", "pitch_deg: 'inf' is not finite"},
      {h + "1e999,0,0,0,0,0,0\n", "traj.csv:2: ", "t_s: '1e999' is out of range"},
      {h + "0,0,0,0,0,0,0\n#\n0,0,0,0,0,0,0\n", "traj.csv:4: ", "t_s: 0 does not increase"},
      {h + "1,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n", "traj.csv:3: ", "does not increase"},
      {h + "0 0,0,0,0,0,0,0\n", "traj.csv:2: ", "t_s: '0 0' is not a number"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind(c.where, 0), 0u) << e;
    EXPECT_NE(e.find(c.what), std::string::npos) << e;
  }
}

TEST(TrajectoryCsv, ReadFile) {
  chronoscan::testing::TempDir dir("traj");
  const std::string path = dir.file("t.csv");
  std::ofstream(path) << cl::format_trajectory_csv(cl::straight_line_trajectory(1, 0, 1, 0.25));
  EXPECT_EQ(cl::read_trajectory_csv(path).times_s.size(), 5u);
  EXPECT_THROW(cl::read_trajectory_csv(dir.file("missing.csv")), cl::TrajectoryError);
}
