// The moving-platform commands end to end (thesis sec. 4.1): `laser simulate --motion
// skid-steer` writes a capture with odometry and the truth apart, `laser correct` turns it
// into a corrected cloud with its report, plot and pictures (and fails cleanly, writing
// nothing, on bad odometry), `laser lines` on a hand-made 2D scan log, and a one-run
// `laser evaluate-correction`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/laser/motion_correction.hpp"
#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "support/cli_run.hpp"

namespace fs = std::filesystem;
namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

using chronoscan::testing::CliRun;
using chronoscan::testing::slurp;

CliRun run_cli(const std::string& args, const fs::path& dir) {
  return chronoscan::testing::run_in(CHRONOSCAN_CLI, args, dir);
}

// One short skid-steer capture shared by the tests (simulated once).
class LaserMotionCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("chronoscan-laser-motion-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    simulate_ = run_cli("laser simulate --motion skid-steer --seconds 6 --seed 3 --out run", root_);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  void SetUp() override {
    ASSERT_EQ(simulate_.status, 0) << simulate_.out;
    dir_ = root_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
  }
  static std::string correct_args() {
    return "laser correct ../run --calibration ../run/truth_calibration.json ";
  }

  static fs::path root_;
  static CliRun simulate_;
  fs::path dir_;
};

fs::path LaserMotionCli::root_;
CliRun LaserMotionCli::simulate_;

// RMS over the truth's samples in [t0, t1] of the roll (or pitch) of `estimate` minus the
// truth's.
double tilt_rms_deg(const cl::Trajectory& estimate, const cl::Trajectory& truth, double t0,
                    double t1, int axis) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < truth.times_s.size(); ++i) {
    const double t = truth.times_s[i];
    if (t < t0 || t > t1) continue;
    const double e = cl::rpy_deg_from_rotation(estimate.at(t).linear())[axis] -
                     cl::rpy_deg_from_rotation(truth.T_world_vehicle[i].linear())[axis];
    sum += e * e;
    ++n;
  }
  return n ? std::sqrt(sum / n) : NAN;
}

}  // namespace

TEST_F(LaserMotionCli, SimulateSkidSteerWritesOdometryAndKeepsTheTruthApart) {
  for (const char* f : {"raw.cslog", "truth.json", "truth_points.ply", "scene.txt", "odometry.csv",
                        "truth_trajectory.csv", "truth_calibration.json"})
    EXPECT_TRUE(fs::exists(root_ / "run" / f)) << f;
  EXPECT_EQ(slurp(root_ / "run" / "odometry.csv").rfind("t,x,y,yaw", 0), 0u);
  const cl::Trajectory truth = cl::read_trajectory_csv((root_ / "run" / "truth_trajectory.csv"));
  ASSERT_FALSE(truth.empty());
  EXPECT_GT(truth.times_s.back() - truth.times_s.front(), 6.0);
  // Bad platform flags: the library's message, exit 1, nothing written.
  const CliRun bad = run_cli("laser simulate --motion skid-steer --odometry-hz -5 --out x", dir_);
  EXPECT_EQ(bad.status, 1) << bad.out;
  EXPECT_NE(bad.out.find("odometry_hz"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
  EXPECT_EQ(run_cli("laser simulate --motion wobble --out x", dir_).status, 2);
}

TEST_F(LaserMotionCli, CorrectWritesTheCloudReportPlotAndPicturesAndBeatsTheOdometry) {
  const CliRun r =
      run_cli(correct_args() +
                  "--odometry ../run/odometry.csv -o corrected.ply --before before.ply "
                  "--json report.json --svg corrections.svg --png-prefix views "
                  "--trajectory corrected.csv",
              dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("sub-clouds"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wrote corrected.ply"), std::string::npos) << r.out;
  const json j = json::parse(slurp(dir_ / "report.json"));
  EXPECT_GE(j["subclouds"].get<int>(), 2);
  EXPECT_EQ(j["estimates"].size(), j["subclouds"].get<std::size_t>());
  EXPECT_TRUE(j["final_pose"].contains("heading_change_deg"));
  const auto after = chronoscan::cloud::read_point_cloud((dir_ / "corrected.ply").string());
  const auto before = chronoscan::cloud::read_point_cloud((dir_ / "before.ply").string());
  EXPECT_EQ(after.size(), j["points"].get<std::size_t>());
  EXPECT_EQ(before.size(), after.size());
  const std::string svg = slurp(dir_ / "corrections.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  for (const char* v : {"plan_before", "plan_after", "oblique_before", "oblique_after"})
    EXPECT_EQ(slurp(dir_ / (std::string("views_") + v + ".png")).substr(1, 3), "PNG") << v;
  // Against the truth the command never saw: roll and pitch closer than the odometry's zero.
  const cl::Trajectory truth = cl::read_trajectory_csv((root_ / "run" / "truth_trajectory.csv"));
  const cl::Trajectory corrected = cl::read_trajectory_csv((dir_ / "corrected.csv").string());
  cl::Trajectory level = corrected;
  for (auto& T : level.T_world_vehicle)
    T.linear() =
        Eigen::AngleAxisd(cl::rpy_deg_from_rotation(T.linear()).z() * M_PI / 180, cl::Vec3::UnitZ())
            .toRotationMatrix();
  const double t0 = j["estimates"].front()["t_mid_s"], t1 = j["estimates"].back()["t_mid_s"];
  for (int axis : {0, 1}) {
    SCOPED_TRACE(axis == 0 ? "roll" : "pitch");
    EXPECT_LT(tilt_rms_deg(corrected, truth, t0, t1, axis),
              0.5 * tilt_rms_deg(level, truth, t0, t1, axis));
  }
}

TEST_F(LaserMotionCli, ThesisFlagComesFirstAndLaterFlagsOverrideIt) {
  const CliRun r = run_cli(correct_args() +
                               "--odometry ../run/odometry.csv -o c.ply --json r.json --thesis "
                               "--yaw-mode tracks --no-yaw --threads 2",
                           dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json j = json::parse(slurp(dir_ / "r.json"));
  EXPECT_EQ(j["options"]["tilt_smoothing"], "polynomial");  // from --thesis
  EXPECT_EQ(j["options"]["yaw_mode"], "tracks");            // the flag after it
  EXPECT_EQ(j["options"]["correct_yaw"], false);
  EXPECT_NEAR(j["final_pose"]["heading_change_deg"].get<double>(), 0, 1e-6);
}

TEST_F(LaserMotionCli, BadOdometryFailsClearlyAndWritesNothing) {
  std::ofstream(dir_ / "corrupt.csv") << "t,x,y,yaw\n0,0,0,0\n0.1,0,zero,0\n";
  std::ofstream(dir_ / "late.csv") << "t,x,y,yaw\n500,0,0,1.57\n501,0,0.5,1.57\n";
  struct Case {
    const char* odometry;
    const char* expect;  // in the message
  } cases[] = {
      {"missing.csv", "missing.csv"}, {"corrupt.csv", "corrupt.csv"}, {"late.csv", "odometry"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.odometry);
    const CliRun r = run_cli(correct_args() + "--odometry " + c.odometry +
                                 " -o c.ply --json r.json --svg c.svg --png-prefix v",
                             dir_);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("chronoscan: error:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << r.out;
    for (const char* f : {"c.ply", "r.json", "c.svg", "v_plan_after.png"})
      EXPECT_FALSE(fs::exists(dir_ / f)) << f;
  }
  EXPECT_NE(run_cli(correct_args() + "--odometry corrupt.csv -o c.ply", dir_).out.find(":3"),
            std::string::npos);  // the line
  // An output directory that does not exist: found before the first file is written.
  const CliRun nodir = run_cli(
      correct_args() + "--odometry ../run/odometry.csv -o c.ply --json nowhere/r.json", dir_);
  EXPECT_EQ(nodir.status, 1) << nodir.out;
  EXPECT_NE(nodir.out.find("nowhere"), std::string::npos) << nodir.out;
  EXPECT_FALSE(fs::exists(dir_ / "c.ply"));
  // Invalid options: the library's message naming the field; bad names are usage errors.
  const CliRun lambda =
      run_cli(correct_args() + "--odometry ../run/odometry.csv -o c.ply --lambda -1", dir_);
  EXPECT_EQ(lambda.status, 1) << lambda.out;
  EXPECT_NE(lambda.out.find("lambda"), std::string::npos) << lambda.out;
  EXPECT_EQ(
      run_cli(correct_args() + "--odometry ../run/odometry.csv -o c.ply --smoothing cubic", dir_)
          .status,
      2);
  EXPECT_FALSE(fs::exists(dir_ / "c.ply"));
}

TEST_F(LaserMotionCli, LinesFindsTheTwoWallsOfACorner) {
  // A scanner in a corner: walls at y = 2 m and x = 3 m; beams from 0.1 to 2.09 rad. Every
  // scan holds exactly two lines.
  std::ofstream csv(dir_ / "corner.csv");
  csv.precision(12);
  csv << "# t,angle_min,angle_step,n,ranges\n";
  for (int s = 0; s < 4; ++s) {
    csv << 0.1 * s << ",0.1,0.01,200";
    for (int i = 0; i < 200; ++i) {
      const double a = 0.1 + 0.01 * i;
      const double r =
          std::cos(a) > 0 ? std::min(2 / std::sin(a), 3 / std::cos(a)) : 2 / std::sin(a);
      csv << "," << r;
    }
    csv << "\n";
  }
  csv.close();
  const CliRun r = run_cli("laser lines corner.csv --json lines.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("4 scans"), std::string::npos) << r.out;
  const json j = json::parse(slurp(dir_ / "lines.json"));
  EXPECT_EQ(j["scans"], 4);
  EXPECT_EQ(j["lines"], 8);
  // Noise-free ranges: sub-millimetre residuals (the corner's points within the inlier band
  // of the line found first pull its fit a little).
  EXPECT_LT(j["residual_p50_m"].get<double>(), 1e-3);
  EXPECT_LT(j["residual_rms_m"].get<double>(), 0.01);
  std::ofstream(dir_ / "bad.csv") << "0,0.1,0.01,3,1,2\n";
  const CliRun bad = run_cli("laser lines bad.csv", dir_);
  EXPECT_EQ(bad.status, 1) << bad.out;
  EXPECT_NE(bad.out.find("bad.csv"), std::string::npos) << bad.out;
}

TEST_F(LaserMotionCli, EvaluateCorrectionWritesEveryMethodsFigures) {
  const CliRun r = run_cli(
      "laser evaluate-correction --runs 1 --seconds 6 --seed 2 --methods odometry,planes,icp-gicp "
      "--icp-peer /nonexistent/peer --json e.json",
      dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("planes"), std::string::npos) << r.out;
  const json j = json::parse(slurp(dir_ / "e.json"));
  for (const char* m : {"odometry", "planes"}) {
    SCOPED_TRACE(m);
    const json& s = j["methods"][m];
    EXPECT_EQ(s["runs_ok"], 1);
    for (const char* f : {"roll_rms_deg", "pitch_rms_deg", "yaw_final_abs_deg", "surface_rms_m"})
      for (const char* q : {"p50", "p95"}) EXPECT_TRUE(s[f][q].is_number()) << f << " " << q;
  }
  EXPECT_EQ(j["methods"]["icp-gicp"]["runs_failed"], 1);  // the peer is not there: reported
  EXPECT_FALSE(j["icp_available"].get<bool>());
  EXPECT_TRUE(j["truth_surface_rms_m"]["p50"].is_number());
  EXPECT_EQ(run_cli("laser evaluate-correction --runs 0", dir_).status, 1);
  EXPECT_EQ(run_cli("laser evaluate-correction --methods odometry,magic", dir_).status, 1);
}

TEST_F(LaserMotionCli, HelpShowsTheLibraryDefaults) {
  const CliRun h = run_cli("laser correct --help", dir_);
  ASSERT_EQ(h.status, 0);
  const cl::CorrectionOptions o;
  const std::size_t at = h.out.find("--lambda FLOAT=");
  ASSERT_NE(at, std::string::npos) << h.out;
  EXPECT_DOUBLE_EQ(std::stod(h.out.substr(at + 15)), o.tilt.lambda);
  EXPECT_NE(h.out.find(std::string("=") + cl::smoothing_method_name(o.tilt_smoothing.method)),
            std::string::npos);
  EXPECT_NE(h.out.find("Example:"), std::string::npos);
  for (const char* c : {"laser evaluate-correction --help", "laser lines --help"})
    EXPECT_NE(run_cli(c, dir_).out.find("Example"), std::string::npos) << c;
}
