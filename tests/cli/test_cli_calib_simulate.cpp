// `chronoscan calib simulate` and `calib evaluate` end to end: a small session directory with
// every file session.json names and the truth apart; a tiny evaluation's JSON; bad flags.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "chronoscan/cloud/io.hpp"
#include "support/cli_run.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using chronoscan::testing::CliRun;
using chronoscan::testing::slurp;

CliRun run_cli(const std::string& args, const fs::path& dir) {
  return chronoscan::testing::run_in(CHRONOSCAN_CLI, args, dir);
}

class CalibSimulateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-calib-sim-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

}  // namespace

TEST_F(CalibSimulateCli, WritesACompleteSessionWithTheTruthApart) {
  const CliRun r =
      run_cli("calib simulate S --poses 4 --seed 3 --supersample 1 --laser-seconds 5", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("4 poses"), std::string::npos) << r.out;
  const json session = json::parse(slurp(dir_ / "S" / "session.json"));
  ASSERT_EQ(session["poses"].size(), 4u);
  EXPECT_EQ(session.dump().find("truth"), std::string::npos);
  for (const char* f : {"camera.yaml", "target.json", "truth.json"})
    EXPECT_TRUE(fs::exists(dir_ / "S" / f)) << f;
  for (const auto& p : session["poses"]) {
    for (const char* key : {"laser", "image", "seeds", "board_laser", "board_image"})
      EXPECT_TRUE(fs::exists(dir_ / "S" / p[key].get<std::string>())) << key;
    EXPECT_EQ(p["crop"].size(), 6u);
    const auto cloud =
        chronoscan::cloud::read_point_cloud((dir_ / "S" / p["laser"].get<std::string>()).string());
    EXPECT_GT(cloud.size(), 10000u);
  }
  const json truth = json::parse(slurp(dir_ / "S" / "truth.json"));
  EXPECT_EQ(truth["poses"].size(), 4u);
  EXPECT_EQ(truth["poses"][0]["corners_px"].size(), 8u);
  EXPECT_TRUE(truth["T_camera_laser"].contains("matrix"));
  // Same seed, same truth.
  ASSERT_EQ(
      run_cli(
          "calib simulate T --poses 4 --seed 3 --supersample 1 --no-chessboard --laser-seconds 5",
          dir_)
          .status,
      0);
  EXPECT_EQ(json::parse(slurp(dir_ / "T" / "truth.json"))["T_camera_laser"],
            truth["T_camera_laser"]);
  EXPECT_FALSE(fs::exists(dir_ / "T" / "pose00" / "board.png"));
}

TEST_F(CalibSimulateCli, BadInputFailsAndWritesNothing) {
  CliRun r = run_cli("calib simulate S --poses 0", dir_);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("poses"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "S"));
  r = run_cli("calib simulate S --poses 2 --target missing.json", dir_);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("missing.json"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "S"));
  r = run_cli("calib evaluate --sessions 1 --poses 6 --test-poses 5", dir_);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("test_poses"), std::string::npos) << r.out;
}

TEST_F(CalibSimulateCli, HelpShowsExamplesAndDefaults) {
  for (const char* cmd : {"calib simulate --help", "calib evaluate --help"}) {
    const CliRun h = run_cli(cmd, dir_);
    EXPECT_EQ(h.status, 0) << cmd;
    EXPECT_NE(h.out.find("Examples"), std::string::npos) << h.out;
    EXPECT_NE(h.out.find("0.015"), std::string::npos) << h.out;  // --range-sigma's default
  }
}

TEST_F(CalibSimulateCli, EvaluateWritesTheJsonAndPrintsTheTable) {
  const CliRun r = run_cli(
      "calib evaluate --sessions 2 --poses 6 --test-poses 2 --pose-counts 4,6 --starts 4 "
      "--laser-seconds 10 "
      "--supersample 1 --seed 2 --json e.json",
      dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("target"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("plane"), std::string::npos) << r.out;
  const json j = json::parse(slurp(dir_ / "e.json"));
  for (const char* method : {"target", "plane"})
    for (const char* f : {"rotation_error_deg_p50", "rotation_error_deg_p95",
                          "translation_error_m_p50", "translation_error_m_p95", "test_rms_px",
                          "test_mean_px", "covariance_coverage", "converged_fraction"})
      EXPECT_TRUE(j[method].contains(f)) << method << "." << f;
  EXPECT_EQ(j["sessions"].size(), 2u);
  EXPECT_EQ(j["options"]["poses"], 6);
}
