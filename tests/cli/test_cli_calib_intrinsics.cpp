// `chronoscan calib intrinsics` end to end: OpenCV's chessboard images (data/fetch.sh) to a
// camera file and JSON; bad input fails with exit 1 and writes nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/calib/intrinsics.hpp"
#include "support/cli_run.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using chronoscan::testing::CliRun;
using chronoscan::testing::slurp;

CliRun run_cli(const std::string& args, const fs::path& dir) {
  return chronoscan::testing::run_in(CHRONOSCAN_CLI, args, dir);
}

fs::path real_calib_dir() {
  const char* env = std::getenv("CHRONOSCAN_DATA_DIR");
  return (env ? fs::path(env)
              : fs::path(__FILE__).parent_path().parent_path().parent_path() / "data" / "cache") /
         "real" / "calib";
}

/// The first `count` of the 13 sample views as shell arguments, or "" when not fetched.
std::string real_image_args(int count = 13) {
  std::string args;
  for (int i = 1; i <= 14 && count > 0; ++i, --count) {
    if (i == 10) {  // opencv-doc has none
      ++count;
      continue;
    }
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    const fs::path p = real_calib_dir() / name;
    if (!fs::exists(p)) return "";
    args += "'" + p.string() + "' ";
  }
  return args;
}

/// The numbers of the first `data: [ ... ]` list after `key:` in a YAML text (both the
/// OpenCV and the ROS layout keep a matrix's entries there).
std::vector<double> yaml_matrix(const std::string& text, const std::string& key) {
  std::vector<double> v;
  const std::size_t k = text.find(key + ":");
  if (k == std::string::npos) return v;
  const std::size_t open = text.find('[', text.find("data:", k));
  const std::size_t close = text.find(']', open);
  if (open == std::string::npos || close == std::string::npos) return v;
  std::string list = text.substr(open + 1, close - open - 1);
  for (char& ch : list) ch = ch == ',' ? ' ' : ch;
  std::istringstream in(list);
  for (double x; in >> x;) v.push_back(x);
  return v;
}

class CliCalibIntrinsics : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-cli-intrinsics-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

}  // namespace

TEST_F(CliCalibIntrinsics, RealImagesToYamlAndJson) {
  const std::string images = real_image_args();
  if (images.empty()) GTEST_SKIP() << real_calib_dir() << " not fetched (bash data/fetch.sh)";
  const CliRun r = run_cli(
      "calib intrinsics " + images + "--board 9x6 --square 0.025 -o camera.yaml --json intr.json",
      dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("13 of 13 images show the 9x6 board"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left02.jpg"), std::string::npos) << r.out;
  const json j = json::parse(slurp(dir_ / "intr.json"));
  EXPECT_TRUE(j["ok"].get<bool>());
  ASSERT_EQ(j["K"].size(), 3u);
  const double fx = j["K"][0][0], fy = j["K"][1][1], cx = j["K"][0][2], cy = j["K"][1][2];
  EXPECT_NEAR(fx, 535.9, 0.01 * 535.9);  // left_intrinsics.yml: 535.92, 535.92, 342.28, 235.57
  EXPECT_NEAR(fy, 535.9, 0.01 * 535.9);
  EXPECT_NEAR(cx, 342.3, 2.0);
  EXPECT_NEAR(cy, 235.6, 2.0);
  EXPECT_EQ(j["K"][2], json::array({0.0, 0.0, 1.0}));
  ASSERT_EQ(j["dist"].size(), 5u);
  EXPECT_LT(j["dist"][0].get<double>(), -0.2);  // barrel
  EXPECT_EQ(j["dist"][4].get<double>(), 0.0);   // k3 fixed by default
  EXPECT_LT(j["rms_px"].get<double>(), 0.5);
  EXPECT_EQ(j["image_width"].get<int>(), 640);
  EXPECT_EQ(j["image_height"].get<int>(), 480);
  EXPECT_EQ(j["boards_found"].get<int>(), 13);
  ASSERT_EQ(j["images"].size(), 13u);
  for (const auto& im : j["images"]) {
    EXPECT_TRUE(im["found"].get<bool>()) << im;
    EXPECT_LT(im["rms_px"].get<double>(), 0.5) << im;
    EXPECT_NE(im["name"].get<std::string>().find("left"), std::string::npos);
  }
  // The YAML is OpenCV's FileStorage layout and holds the same camera.
  const std::string yaml = slurp(dir_ / "camera.yaml");
  EXPECT_EQ(yaml.rfind("%YAML:1.0", 0), 0u) << yaml;
  const std::vector<double> K = yaml_matrix(yaml, "camera_matrix");
  ASSERT_EQ(K.size(), 9u) << yaml;
  EXPECT_NEAR(K[0], fx, 1e-9 * fx);
  EXPECT_NEAR(K[2], cx, 1e-9 * cx);
  EXPECT_NEAR(K[4], fy, 1e-9 * fy);
  EXPECT_NEAR(K[5], cy, 1e-9 * cy);
  EXPECT_EQ(yaml_matrix(yaml, "distortion_coefficients").size(), 5u) << yaml;

  // ROS camera_info, quietly, with k3 free: the same layout of K.
  const CliRun ros = run_cli(
      "calib intrinsics " + images + "--board 9x6 --format ros --free-k3 --quiet -o info.yaml",
      dir_);
  ASSERT_EQ(ros.status, 0) << ros.out;
  EXPECT_EQ(ros.out, "");
  const std::string info = slurp(dir_ / "info.yaml");
  EXPECT_NE(info.find("distortion_model: plumb_bob"), std::string::npos) << info;
  EXPECT_NE(info.find("image_width: 640"), std::string::npos) << info;
  const std::vector<double> K_ros = yaml_matrix(info, "camera_matrix");
  ASSERT_EQ(K_ros.size(), 9u) << info;
  EXPECT_NEAR(K_ros[0], fx, 0.01 * fx);
}

TEST_F(CliCalibIntrinsics, BadInputFailsAndWritesNothing) {
  std::ofstream(dir_ / "corrupt.jpg") << "this is not a JPEG\n";
  // Three good views before the bad one (its error comes after their boards were found).
  std::string images = real_image_args(3);
  if (images.empty()) images = "corrupt.jpg corrupt.jpg ";
  const std::string outputs = "--board 9x6 -o camera.yaml --json intr.json";
  const CliRun corrupt = run_cli("calib intrinsics " + images + "corrupt.jpg " + outputs, dir_);
  EXPECT_EQ(corrupt.status, 1) << corrupt.out;
  EXPECT_NE(corrupt.out.find("chronoscan: error: "), std::string::npos) << corrupt.out;
  EXPECT_NE(corrupt.out.find("corrupt.jpg"), std::string::npos) << corrupt.out;
  const CliRun missing = run_cli("calib intrinsics " + images + "nowhere.png " + outputs, dir_);
  EXPECT_EQ(missing.status, 1) << missing.out;
  EXPECT_NE(missing.out.find("nowhere.png"), std::string::npos) << missing.out;
  // Too few boards: the images exist, the board is of another size.
  if (!real_image_args(3).empty()) {
    const CliRun none = run_cli("calib intrinsics " + real_image_args(3) +
                                    "--board 7x5 -o camera.yaml --json intr.json --quiet",
                                dir_);
    EXPECT_EQ(none.status, 1) << none.out;
    EXPECT_NE(none.out.find("0 of 3 images"), std::string::npos) << none.out;
  }
  // An output directory that does not exist: found before any work.
  const CliRun nodir =
      run_cli("calib intrinsics corrupt.jpg --board 9x6 -o no/such/camera.yaml", dir_);
  EXPECT_EQ(nodir.status, 1) << nodir.out;
  EXPECT_NE(nodir.out.find("no/such"), std::string::npos) << nodir.out;
  EXPECT_FALSE(fs::exists(dir_ / "camera.yaml"));
  EXPECT_FALSE(fs::exists(dir_ / "intr.json"));
  // A bad command line is exit 2.
  EXPECT_EQ(run_cli("calib intrinsics corrupt.jpg --board 9y6 -o c.yaml", dir_).status, 2);
  EXPECT_EQ(run_cli("calib intrinsics corrupt.jpg --format xml -o c.yaml", dir_).status, 2);
  EXPECT_EQ(run_cli("calib intrinsics corrupt.jpg", dir_).status, 2);  // no -o
  EXPECT_FALSE(fs::exists(dir_ / "c.yaml"));
}

TEST_F(CliCalibIntrinsics, HelpShowsTheOptionsDefaultsAndExamples) {
  const CliRun h = run_cli("calib intrinsics --help", dir_);
  ASSERT_EQ(h.status, 0) << h.out;
  EXPECT_NE(h.out.find("Examples:"), std::string::npos) << h.out;
  // The defaults shown are the Options struct's (header-only: no library is linked).
  const chronoscan::calib::IntrinsicsOptions o;
  const auto shows = [&](const std::string& text) {
    EXPECT_NE(h.out.find(text), std::string::npos) << text << "\n" << h.out;
  };
  shows("--board TEXT=" + std::to_string(o.board.cols) + "x" + std::to_string(o.board.rows));
  std::ostringstream square;
  square << o.board.square_m;
  shows("--square FLOAT=" + square.str());
  shows("--min-images UINT=" + std::to_string(o.min_images));
  shows("--subpix-window INT=" + std::to_string(o.subpix_half_window_px));
}
