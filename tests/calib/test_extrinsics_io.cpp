// The extrinsics file: seeded round trips (exact), the hand-written forms, and every kind of
// corrupt file naming the file and the field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "chronoscan/calib/extrinsics_io.hpp"
#include "chronoscan/calib/session.hpp"

namespace cc = chronoscan::calib;

namespace {

cc::Isometry3 random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  cc::PoseXyzRpy p;
  p.xyz_m = cc::Vec3(u(rng), u(rng), u(rng)) * 0.5;
  p.rpy_deg = cc::Vec3(u(rng) * 179, u(rng) * 89, u(rng) * 179);
  return cc::to_isometry(p);
}

cc::Matrix6 random_covariance(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1e-3);
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i / 6, i % 6) = n(rng);
  return A * A.transpose();
}

cc::ExtrinsicsFile random_file(std::mt19937_64& rng) {
  cc::ExtrinsicsFile f;
  f.T_camera_laser = random_pose(rng);
  f.covariance = random_covariance(rng);
  f.rms_px = 0.3;
  f.sigma_px = 0.29;
  f.poses = 14;
  f.correspondences = 112;
  f.test = cc::ExtrinsicsSetErrors{4, 32, 0.35, cc::Vec2(-0.12, 0.003)};
  return f;
}

// The CalibFileError message of parsing `text`, or "" if it parsed.
std::string error_of(const std::string& text) {
  try {
    cc::parse_extrinsics(text, "ext.json");
  } catch (const cc::CalibFileError& e) {
    return e.what();
  }
  return "";
}

const char* kHeader = R"("format": "chronoscan-extrinsics", "version": 1)";

std::string with_transform(const std::string& transform) {
  return std::string("{") + kHeader + R"(, "T_camera_laser": )" + transform + "}";
}

}  // namespace

TEST(ExtrinsicsIo, RoundTripIsExact) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::ExtrinsicsFile f = random_file(rng);
    const cc::ExtrinsicsFile g = cc::parse_extrinsics(cc::format_extrinsics(f), "x");
    EXPECT_EQ(g.T_camera_laser.matrix(), f.T_camera_laser.matrix());
    EXPECT_EQ(g.covariance, f.covariance);
    EXPECT_EQ(g.rms_px, f.rms_px);
    EXPECT_EQ(g.sigma_px, f.sigma_px);
    EXPECT_EQ(g.poses, f.poses);
    EXPECT_EQ(g.correspondences, f.correspondences);
    ASSERT_TRUE(g.test.has_value());
    EXPECT_EQ(g.test->poses, 4);
    EXPECT_EQ(g.test->mean_px, f.test->mean_px);
    EXPECT_EQ(cc::format_extrinsics(g), cc::format_extrinsics(f));
  }
}

TEST(ExtrinsicsIo, HandWrittenRoughGuess) {
  const cc::ExtrinsicsFile f = cc::parse_extrinsics(
      with_transform(R"({"xyz_m": [0.1, -0.2, 0.05], "rpy_deg": [-90, 0, -90]})"), "g");
  cc::PoseXyzRpy p;
  p.xyz_m = cc::Vec3(0.1, -0.2, 0.05);
  p.rpy_deg = cc::Vec3(-90, 0, -90);
  EXPECT_TRUE(f.T_camera_laser.isApprox(cc::to_isometry(p), 1e-15));
  EXPECT_EQ(f.covariance, cc::Matrix6::Zero());
  EXPECT_FALSE(f.test.has_value());
  const cc::ExtrinsicsFile m = cc::parse_extrinsics(
      with_transform(R"({"matrix": [[1,0,0,0.5],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})"), "m");
  EXPECT_EQ(m.T_camera_laser.translation(), cc::Vec3(0.5, 0, 0));
}

TEST(ExtrinsicsIo, SigmasFromTheDiagonal) {
  cc::Matrix6 c = cc::Matrix6::Zero();
  c.diagonal() << 1e-6, 4e-6, 9e-6, 1e-4, 4e-4, 9e-4;
  const cc::ExtrinsicsSigmas s = cc::extrinsics_sigmas(c);
  EXPECT_NEAR(s.rotation_deg[0], 1e-3 * 180 / M_PI, 1e-12);
  EXPECT_NEAR(s.rotation_deg[2], 3e-3 * 180 / M_PI, 1e-12);
  EXPECT_NEAR(s.translation_m[1], 0.02, 1e-15);
}

TEST(ExtrinsicsIo, MakeFileCountsPoses) {
  std::vector<cc::Correspondence> train;
  for (int pose : {0, 0, 3, 5, 5, 5}) train.push_back({cc::Vec3(0, 0, 1), cc::Vec2(1, 1), pose, 0});
  cc::ExtrinsicsResult r;
  r.converged = true;
  r.rms_px = 0.4;
  const cc::ExtrinsicsFile f = cc::make_extrinsics_file(r, train);
  EXPECT_EQ(f.poses, 3);
  EXPECT_EQ(f.correspondences, 6u);
  EXPECT_EQ(f.rms_px, 0.4);
}

TEST(ExtrinsicsIo, CorruptFilesNameTheField) {
  struct Case {
    std::string text, expect;
  };
  const std::string ok_matrix = R"({"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})";
  const std::vector<Case> cases = {
      {"{", "ext.json: invalid JSON"},
      {"[]", "ext.json: expected a JSON object"},
      {R"({"format": "other", "version": 1})", "ext.json: format: expected"},
      {R"({"format": "chronoscan-extrinsics", "version": 2})", "version: unsupported version 2"},
      {std::string("{") + kHeader + "}", "ext.json: T_camera_laser: missing"},
      {with_transform("[1]"), "T_camera_laser: expected an object"},
      {with_transform("{}"), "T_camera_laser: needs \"matrix\""},
      {with_transform(R"({"xyz_m": [0, 0, 0]})"), "T_camera_laser.rpy_deg: missing"},
      {with_transform(R"({"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]})"),
       "T_camera_laser.matrix: expected 4 rows"},
      {with_transform(R"({"matrix": [[1,0,0,0],[0,1,"x",0],[0,0,1,0],[0,0,0,1]]})"),
       "T_camera_laser.matrix[1][2]: expected a number"},
      {with_transform(R"({"matrix": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]})"),
       "T_camera_laser.matrix: the rotation part is not a rotation"},
      {with_transform(R"({"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]]})"),
       "last row must be [0, 0, 0, 1]"},
      {with_transform(R"({"matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],
                          "xyz_m": [0.1, 0, 0], "rpy_deg": [0, 0, 0]})"),
       "T_camera_laser: xyz_m and rpy_deg disagree with matrix"},
      {with_transform(R"({"xyz_m": [0, 0, 1e999], "rpy_deg": [0, 0, 0]})"), "invalid JSON"},
      {std::string("{") + kHeader + R"(, "T_camera_laser": )" + ok_matrix +
           R"(, "covariance": [[1,2,0,0,0,0],[0,1,0,0,0,0],[0,0,1,0,0,0],[0,0,0,1,0,0],
                               [0,0,0,0,1,0],[0,0,0,0,0,1]]})",
       "covariance: not symmetric"},
      {std::string("{") + kHeader + R"(, "T_camera_laser": )" + ok_matrix + R"(, "rms_px": "big"})",
       "rms_px: expected a number"},
      {std::string("{") + kHeader + R"(, "T_camera_laser": )" + ok_matrix +
           R"(, "test": {"poses": 4}})",
       "test.correspondences: missing"},
      {std::string(100, '[') + std::string(100, ']'), "nested deeper"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
    EXPECT_EQ(e.rfind("ext.json: ", 0), 0u) << e;
  }
}

TEST(ExtrinsicsIo, UnreadableFileAndBadInput) {
  EXPECT_THROW(cc::read_extrinsics("/nonexistent/ext.json"), cc::CalibFileError);
  cc::ExtrinsicsFile f;
  f.T_camera_laser.linear()(0, 0) = 3;
  EXPECT_THROW(cc::format_extrinsics(f), std::invalid_argument);
  f = cc::ExtrinsicsFile{};
  f.covariance(0, 0) = NAN;
  EXPECT_THROW(cc::format_extrinsics(f), std::invalid_argument);
}

TEST(ExtrinsicsIo, WriteThenRead) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("chronoscan-ext-" + std::to_string(::getpid()) + ".json");
  std::mt19937_64 rng(7);
  const cc::ExtrinsicsFile f = random_file(rng);
  cc::write_extrinsics(path.string(), f);
  const cc::ExtrinsicsFile g = cc::read_extrinsics(path.string());
  EXPECT_EQ(g.T_camera_laser.matrix(), f.T_camera_laser.matrix());
  std::filesystem::remove(path);
}
