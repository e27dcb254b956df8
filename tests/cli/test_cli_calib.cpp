// End-to-end tests of `chronoscan calib target-laser | target-image | extrinsics | colourize`:
// the chain on a small simulated session (`calib simulate`), and every kind of bad input --
// a crop with no target, a target seen edge-on, an image without the coloured regions, a
// corrupt camera YAML, corrupt corner and extrinsics files -- giving exit status 1, a message
// naming the problem, and no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "support/cli_run.hpp"
#include "support/shared_output.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using chronoscan::testing::run_shell;
using chronoscan::testing::slurp;
using Result = chronoscan::testing::CliRun;

// Runs the CLI with `args` (a shell-quoted string) in `dir`; stderr joins stdout.
Result run(const std::string& args, const fs::path& dir) {
  return chronoscan::testing::run_in(CHRONOSCAN_CLI, args, dir);
}

void spit(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

std::string crop_of(const json& session, int pose) {
  std::string out;
  for (const auto& v : session["poses"][pose]["crop"])
    out += (out.empty() ? "" : ",") + std::to_string(v.get<double>());
  return out;
}

// One small session shared by the tests (simulating is the slow part).
class CliCalib : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() /
                         ("chronoscan-cli-calib-" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    fs::create_directories(*root_);
    // Simulated once per build for all of this suite's test processes.
    std::string out;
    shared_ = new fs::path(chronoscan::testing::shared_output(
        "cli-calib-session", CHRONOSCAN_CLI, [&out](const fs::path& dir) {
          const Result r =
              run("calib simulate session --poses 6 --seed 3 --no-chessboard --supersample 2 "
                  "--laser-seconds 10",
                  dir);
          out = r.out;
          return r.status == 0;
        }));
    ASSERT_FALSE(shared_->empty()) << out;
    session_ = new json(json::parse(slurp(*shared_ / "session" / "session.json")));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete shared_;
    delete session_;
  }
  void SetUp() override {
    dir_ = *root_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
    fs::create_symlink(*shared_ / "session", dir_ / "session");
  }
  // Expects exit status 1, "chronoscan: error:" with every one of `words`, and no `outputs`.
  void expect_refused(const std::string& args, const std::vector<std::string>& words,
                      const std::vector<std::string>& outputs) {
    SCOPED_TRACE(args);
    const Result r = run(args, dir_);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("chronoscan: error:"), std::string::npos) << r.out;
    for (const auto& w : words) EXPECT_NE(r.out.find(w), std::string::npos) << w << "\n" << r.out;
    for (const auto& o : outputs) EXPECT_FALSE(fs::exists(dir_ / o)) << o;
  }
  static fs::path* root_;
  static fs::path* shared_;  ///< the shared simulated session's directory
  static json* session_;
  fs::path dir_;
};
fs::path* CliCalib::root_ = nullptr;
fs::path* CliCalib::shared_ = nullptr;
json* CliCalib::session_ = nullptr;

const char* kCamera = "--camera session/camera.yaml --model session/target.json";

}  // namespace

TEST_F(CliCalib, HelpHasExamples) {
  for (const char* c : {"target-laser", "target-image", "extrinsics", "colourize"}) {
    const Result r = run(std::string("calib ") + c + " --help", dir_);
    EXPECT_EQ(r.status, 0) << c;
    EXPECT_NE(r.out.find("Example"), std::string::npos) << c;
    EXPECT_NE(r.out.find("chronoscan calib " + std::string(c)), std::string::npos) << c;
  }
}

TEST_F(CliCalib, SessionToColouredCloud) {
  const Result e =
      run("calib extrinsics --session session --test-poses 2 -o ext.json --plot errors.svg --json "
          "summary.json",
          dir_);
  ASSERT_EQ(e.status, 0) << e.out;
  EXPECT_NE(e.out.find("test"), std::string::npos) << e.out;
  const json ext = json::parse(slurp(dir_ / "ext.json"));
  EXPECT_EQ(ext["format"], "chronoscan-extrinsics");
  EXPECT_EQ(ext["poses"], 4);
  EXPECT_EQ(ext["test"]["poses"], 2);
  EXPECT_LT(ext["test"]["rms_px"].get<double>(), 2.0);
  // Against the truth the simulator kept apart.
  const json truth = json::parse(slurp(dir_ / "session" / "truth.json"));
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(ext["T_camera_laser"]["xyz_m"][i].get<double>(),
                truth["T_camera_laser"]["xyz_m"][i].get<double>(), 0.02);
  EXPECT_NE(slurp(dir_ / "errors.svg").find("<svg"), std::string::npos);
  EXPECT_TRUE(json::parse(slurp(dir_ / "summary.json")).contains("test"));

  const Result c =
      run("calib colourize session/pose00/target.ply --image session/pose00/target.png --camera "
          "session/camera.yaml --extrinsics ext.json -o coloured.ply",
          dir_);
  ASSERT_EQ(c.status, 0) << c.out;
  const chronoscan::cloud::PointCloud cloud =
      chronoscan::cloud::read_point_cloud((dir_ / "coloured.ply").string());
  ASSERT_TRUE(cloud.has_colors());
  EXPECT_GT(cloud.size(), 1000u);
  // The target's red front plane and blue back board are among the colours.
  std::size_t red = 0, blue = 0;
  for (const auto& rgb : cloud.colors) {
    red += rgb[0] > 120 && rgb[1] < 80 && rgb[2] < 80;
    blue += rgb[2] > 120 && rgb[0] < 80;
  }
  EXPECT_GT(red, 20u);
  EXPECT_GT(blue, 100u);
}

TEST_F(CliCalib, CornerFilesToExtrinsics) {
  std::string laser, image;
  for (int i = 0; i < 4; ++i) {
    const std::string p = "session/pose0" + std::to_string(i);
    const std::string n = std::to_string(i);
    const Result l = run("calib target-laser " + p + "/target.ply --model session/target.json " +
                             "--crop=" + crop_of(*session_, i) + " -o laser" + n + ".json" +
                             (i == 0 ? " --classified classified.ply" : ""),
                         dir_);
    ASSERT_EQ(l.status, 0) << l.out;
    const Result m =
        run("calib target-image " + p + "/target.png " + kCamera + " --seeds " + p +
                "/seeds.txt -o image" + n + ".json" + (i == 0 ? " --rectified rectified.png" : ""),
            dir_);
    ASSERT_EQ(m.status, 0) << m.out;
    laser += " laser" + n + ".json";
    image += " image" + n + ".json";
  }
  EXPECT_EQ(json::parse(slurp(dir_ / "laser0.json"))["corners_laser"].size(), 8u);
  EXPECT_TRUE(chronoscan::cloud::read_point_cloud((dir_ / "classified.ply").string()).has_colors());
  EXPECT_TRUE(fs::exists(dir_ / "rectified.png"));
  const json s = *session_;
  std::string initial;
  for (const char* k : {"xyz_m", "rpy_deg"})
    for (const auto& v : s["initial_T_camera_laser"][k])
      initial += (initial.empty() ? "" : ",") + std::to_string(v.get<double>());
  const Result e = run("calib extrinsics --laser" + laser + " --image" + image +
                           " --camera session/camera.yaml --initial=" + initial + " -o ext.json",
                       dir_);
  ASSERT_EQ(e.status, 0) << e.out;
  EXPECT_EQ(json::parse(slurp(dir_ / "ext.json"))["correspondences"], 32);
}

TEST_F(CliCalib, CropWithNoTarget) {
  expect_refused(
      "calib target-laser session/pose00/target.ply --crop=50,50,50,51,51,51 -o c.json "
      "--classified k.ply",
      {"session/pose00/target.ply", "target not found"}, {"c.json", "k.ply"});
  expect_refused("calib target-laser session/pose00/target.ply --crop=1,2,3 -o c.json", {"--crop"},
                 {"c.json"});
}

TEST_F(CliCalib, TargetSeenEdgeOn) {
  // A flat board: one plane direction of the five.
  chronoscan::cloud::PointCloud board;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.005);
  for (int i = 0; i < 60; ++i)
    for (int k = 0; k < 60; ++k)
      board.points.emplace_back(-0.6 + 0.02 * i, 3 + noise(rng), -0.5 + 0.02 * k);
  chronoscan::cloud::write_ply((dir_ / "flat.ply").string(), board);
  expect_refused("calib target-laser flat.ply --crop=-1,2,-1,1,4,1 -o c.json",
                 {"flat.ply", "edge-on"}, {"c.json"});
}

TEST_F(CliCalib, ImageWithoutTheColouredRegions) {
  // The camera's view of a grey, textured wall: the right size, no target colours.
  chronoscan::depth::Image wall(640, 480, 3);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> grey(90, 160);
  for (int y = 0; y < wall.height; ++y)
    for (int x = 0; x < wall.width; ++x) {
      const float g = grey(rng);
      for (int c = 0; c < 3; ++c) wall.at(x, y, c) = g;
    }
  chronoscan::depth::write_png((dir_ / "wall.png").string(), wall);
  expect_refused(
      "calib target-image wall.png " + std::string(kCamera) + " -o c.json --rectified r.png",
      {"wall.png", "target not found"}, {"c.json", "r.png"});
}

TEST_F(CliCalib, CorruptCameraYaml) {
  spit(dir_ / "bad.yaml", "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: x\n");
  expect_refused("calib target-image session/pose00/target.png --camera bad.yaml -o c.json",
                 {"bad.yaml"}, {"c.json"});
  expect_refused(
      "calib colourize session/pose00/target.ply --image session/pose00/target.png --camera "
      "bad.yaml --extrinsics x.json -o out.ply",
      {"bad.yaml"}, {"out.ply"});
}

TEST_F(CliCalib, CorruptCornerAndExtrinsicsFiles) {
  spit(dir_ / "l.json",
       R"({"format": "chronoscan-target-laser-corners", "version": 1, "corners_laser": [[0, 0]]})");
  spit(dir_ / "i.json", R"({"format": "chronoscan-target-image-corners", "version": 1})");
  expect_refused(
      "calib extrinsics --laser l.json l.json l.json --image i.json i.json i.json --camera "
      "session/camera.yaml --initial=0,0,0,0,0,0 -o ext.json --plot e.svg",
      {"l.json", "corners_laser"}, {"ext.json", "e.svg"});
  expect_refused(
      "calib extrinsics --laser l.json --image i.json i.json --camera session/camera.yaml "
      "--initial=0,0,0,0,0,0 -o ext.json",
      {"--laser", "--image"}, {"ext.json"});
  spit(dir_ / "ext.json.bad", R"({"format": "chronoscan-extrinsics", "version": 1,
        "T_camera_laser": {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}})");
  expect_refused(
      "calib colourize session/pose00/target.ply --image session/pose00/target.png --camera "
      "session/camera.yaml --extrinsics ext.json.bad -o out.ply",
      {"ext.json.bad", "T_camera_laser.matrix"}, {"out.ply"});
}

TEST_F(CliCalib, ExtrinsicsNeedEnoughPoses) {
  expect_refused("calib extrinsics --session session --test-poses 5 -o ext.json",
                 {"--test-poses", "5"}, {"ext.json"});
  expect_refused("calib extrinsics -o ext.json", {"--session"}, {"ext.json"});
}
