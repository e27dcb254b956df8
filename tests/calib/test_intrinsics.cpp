// Intrinsic calibration from chessboards: OpenCV's own sample images against the intrinsics
// OpenCV computed from them (left_intrinsics.yml, read with camera::read_camera_yaml), and
// seeded synthetic boards seen by a known camera.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/chessboard_images.hpp"
#include "chronoscan/calib/intrinsics.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/depth/image_io.hpp"

namespace fs = std::filesystem;
namespace cc = chronoscan::calib;
namespace cam = chronoscan::camera;
using chronoscan::depth::Image;

namespace {

using chronoscan::calib::test::BoardRenderer;
using chronoscan::calib::test::BoardView;

fs::path real_calib_dir() {
  const char* env = std::getenv("CHRONOSCAN_DATA_DIR");
  return (env ? fs::path(env)
              : fs::path(__FILE__).parent_path().parent_path().parent_path() / "data" / "cache") /
         "real" / "calib";
}

/// OpenCV's 13 sample views (opencv-doc has no left10.jpg), or empty when not fetched.
std::vector<std::string> real_images() {
  std::vector<std::string> paths;
  for (int i = 1; i <= 14; ++i) {
    if (i == 10) continue;
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    const fs::path p = real_calib_dir() / name;
    if (!fs::exists(p)) return {};
    paths.push_back(p.string());
  }
  return paths;
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("chronoscan-intrinsics-" + std::to_string(::getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

cc::ChessboardSpec synthetic_board() {
  cc::ChessboardSpec b;
  b.cols = 9, b.rows = 6, b.square_m = 0.03, b.margin_squares = 1.0;
  return b;
}

/// A random camera (320x240, fx ~300 px, barrel distortion) and `n` random board views.
struct SyntheticCase {
  cam::CameraModel camera;
  std::vector<BoardView> views;
};

SyntheticCase random_case(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  SyntheticCase c;
  cam::CameraModel& k = c.camera;
  k.width = 320, k.height = 240;
  k.fx = 300 + 20 * u(rng);
  k.fy = k.fx * (1 + 0.01 * u(rng));
  k.cx = 160 + 6 * u(rng);
  k.cy = 120 + 6 * u(rng);
  k.dist.k1 = -0.15 + 0.05 * u(rng);
  k.dist.k2 = 0.05 + 0.02 * u(rng);
  k.dist.p1 = 0.001 * u(rng);
  k.dist.p2 = 0.001 * u(rng);
  const double deg = M_PI / 180;
  for (int i = 0; i < n; ++i) {
    // Tilts alternate in sign about both axes, so the views constrain fx, fy, cx and cy.
    const double ax = (i % 2 ? 1 : -1) * (15 + 15 * std::abs(u(rng))) * deg;
    const double ay = (i / 2 % 2 ? 1 : -1) * (15 + 15 * std::abs(u(rng))) * deg;
    c.views.push_back(
        {ax, ay, 10 * deg * u(rng), cc::Vec3(0.03 * u(rng), 0.02 * u(rng), 0.62 + 0.05 * u(rng))});
  }
  return c;
}

/// Renders the case's views into `dir`; their paths.
std::vector<std::string> write_views(const SyntheticCase& c, const TempDir& dir,
                                     std::uint64_t seed) {
  const BoardRenderer renderer(c.camera, synthetic_board(), 3);
  std::mt19937_64 rng(seed * 7919 + 1);
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < c.views.size(); ++i) {
    paths.push_back(dir.file("view" + std::to_string(i) + ".png"));
    chronoscan::depth::write_png(paths.back(), renderer.render(c.views[i], 2.0, rng));
  }
  return paths;
}

cc::IntrinsicsOptions options_for(const cc::ChessboardSpec& board) {
  cc::IntrinsicsOptions o;
  o.board = board;
  return o;
}

}  // namespace

/// left_intrinsics.yml, read with camera::read_camera_yaml (so this also tests the reader on
/// a real OpenCV file); the test is skipped when data/fetch.sh has not run.
class IntrinsicsRealData : public ::testing::Test {
 protected:
  void SetUp() override {
    images_ = real_images();
    const fs::path yml = real_calib_dir() / "left_intrinsics.yml";
    if (images_.empty() || !fs::exists(yml)) {
      GTEST_SKIP() << real_calib_dir() << ": OpenCV's chessboard images not fetched (bash "
                   << "data/fetch.sh)";
    }
    ref_ = cam::read_camera_yaml(yml.string());
  }
  static void print(const char* what, const cc::IntrinsicsResult& r) {
    const cam::CameraModel& c = r.camera;
    std::printf(
        "[ %s ] fx %.2f fy %.2f cx %.2f cy %.2f, dist %.4f %.4f %.5f %.5f %.4f, RMS %.3f px\n",
        what, c.fx, c.fy, c.cx, c.cy, c.dist.k1, c.dist.k2, c.dist.p1, c.dist.p2, c.dist.k3,
        r.rms_px);
  }
  std::vector<std::string> images_;
  cam::CameraModel ref_;
};

TEST_F(IntrinsicsRealData, TheYamlReaderReadsLeftIntrinsicsYml) {
  EXPECT_EQ(ref_.width, 640);
  EXPECT_EQ(ref_.height, 480);
  // The file's text, read back exactly.
  EXPECT_EQ(ref_.fx, 5.3591573396163199e+02);
  EXPECT_EQ(ref_.fy, 5.3591573396163199e+02);
  EXPECT_EQ(ref_.cx, 3.4228315473308373e+02);
  EXPECT_EQ(ref_.cy, 2.3557082909788173e+02);
  EXPECT_EQ(ref_.dist.k1, -2.6637260909660682e-01);
  EXPECT_EQ(ref_.dist.p2, -2.8122100441115472e-04);
  EXPECT_EQ(ref_.dist.k3, 2.3839153080878486e-01);
}

// OpenCV's calibration sample made the file from these 13 views with flags 2
// (CALIB_FIX_ASPECT_RATIO, k3 free) and cornerSubPix's window half-size 11: with the same
// settings this library reproduces it, including the sample's worst view (left02.jpg, 1.18 px:
// its squares are small for a 23 x 23 window).
TEST_F(IntrinsicsRealData, ReproducesOpenCvsSampleWithItsSettings) {
  cc::IntrinsicsOptions o;
  o.board = cc::parse_board_size("9x6");
  o.board.square_m = 0.025;
  o.fix_k3 = false;
  o.fix_aspect_ratio = true;
  o.subpix_half_window_px = 11;
  const cc::IntrinsicsResult r = cc::calibrate_intrinsics(images_, o);
  ASSERT_TRUE(r.ok) << r.message;
  print("left*.jpg, the sample's settings", r);
  EXPECT_EQ(r.boards_found(), 13u);
  EXPECT_EQ(r.camera.width, 640);
  EXPECT_EQ(r.camera.height, 480);
  EXPECT_EQ(r.camera.fx, r.camera.fy);
  EXPECT_NEAR(r.camera.fx, ref_.fx, 0.001 * ref_.fx);
  EXPECT_NEAR(r.camera.cx, ref_.cx, 0.5);
  EXPECT_NEAR(r.camera.cy, ref_.cy, 0.5);
  EXPECT_NEAR(r.camera.dist.k1, ref_.dist.k1, 0.005);
  EXPECT_NEAR(r.camera.dist.p1, ref_.dist.p1, 2e-4);
  EXPECT_NEAR(r.camera.dist.p2, ref_.dist.p2, 2e-4);
  EXPECT_NEAR(r.rms_px, 0.3926, 0.03);
  ASSERT_EQ(r.images.size(), 13u);
  EXPECT_NEAR(r.images[1].rms_px, 1.18, 0.1) << r.images[1].name;
}

// The defaults (11 x 11 window, k3 = 0, fx and fy free) find the corners of every view to
// ~0.2 px and give a camera within 1 % and 2 px of the file's.
TEST_F(IntrinsicsRealData, DefaultsAgreeWithTheFileAndHalveItsRms) {
  cc::IntrinsicsOptions o;
  o.board = cc::parse_board_size("9x6");
  const cc::IntrinsicsResult r = cc::calibrate_intrinsics(images_, o);
  ASSERT_TRUE(r.ok) << r.message;
  print("left*.jpg, defaults", r);
  const cam::CameraModel& c = r.camera;
  EXPECT_EQ(c.dist.k3, 0.0);
  EXPECT_NEAR(c.fx, ref_.fx, 0.01 * ref_.fx);
  EXPECT_NEAR(c.fy, ref_.fy, 0.01 * ref_.fy);
  EXPECT_NEAR(c.cx, ref_.cx, 2.0);
  EXPECT_NEAR(c.cy, ref_.cy, 2.0);
  EXPECT_NEAR(c.dist.k1, ref_.dist.k1, 0.05);
  EXPECT_LT(r.rms_px, 0.25);
  for (const auto& im : r.images) {
    EXPECT_TRUE(im.found) << im.name;
    EXPECT_EQ(im.corners_px.size(), 54u) << im.name;
    EXPECT_LT(im.rms_px, 0.35) << im.name;
  }
}

TEST(IntrinsicsSynthetic, RecoversAKnownCamera) {
  for (const std::uint64_t seed : {11u, 12u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    TempDir dir;
    const SyntheticCase sc = random_case(seed, 8);
    const std::vector<std::string> paths = write_views(sc, dir, seed);
    const cc::IntrinsicsResult r = cc::calibrate_intrinsics(paths, options_for(synthetic_board()));
    ASSERT_TRUE(r.ok) << r.message;
    const cam::CameraModel &c = r.camera, &t = sc.camera;
    std::printf(
        "[ synthetic %llu ] fx %.2f/%.2f fy %.2f/%.2f cx %.2f/%.2f cy %.2f/%.2f k1 "
        "%.4f/%.4f RMS %.3f px\n",
        static_cast<unsigned long long>(seed), c.fx, t.fx, c.fy, t.fy, c.cx, t.cx, c.cy, t.cy,
        c.dist.k1, t.dist.k1, r.rms_px);
    EXPECT_EQ(r.boards_found(), paths.size());
    EXPECT_EQ(c.width, t.width);
    EXPECT_EQ(c.height, t.height);
    EXPECT_NEAR(c.fx, t.fx, 0.01 * t.fx);
    EXPECT_NEAR(c.fy, t.fy, 0.01 * t.fy);
    EXPECT_NEAR(c.cx, t.cx, 2.0);
    EXPECT_NEAR(c.cy, t.cy, 2.0);
    EXPECT_NEAR(c.dist.k1, t.dist.k1, 0.03);
    EXPECT_LT(r.rms_px, 0.3);
    // Every image's corners reproject: the fitted camera maps the board's points onto them.
    for (const auto& im : r.images) EXPECT_LT(im.rms_px, 0.4) << im.name;
    // The JSON carries the same numbers.
    const auto j = nlohmann::json::parse(cc::intrinsics_json(r));
    EXPECT_EQ(j["K"][0][0].get<double>(), c.fx);
    EXPECT_EQ(j["K"][1][2].get<double>(), c.cy);
    EXPECT_EQ(j["K"][2][2].get<double>(), 1.0);
    EXPECT_EQ(j["dist"].size(), 5u);
    EXPECT_EQ(j["dist"][0].get<double>(), c.dist.k1);
    EXPECT_EQ(j["rms_px"].get<double>(), r.rms_px);
    EXPECT_EQ(j["image_width"].get<int>(), 320);
    EXPECT_EQ(j["boards_found"].get<std::size_t>(), paths.size());
    ASSERT_EQ(j["images"].size(), paths.size());
    EXPECT_EQ(j["images"][0]["name"].get<std::string>(), paths[0]);
    EXPECT_TRUE(j["images"][0]["found"].get<bool>());
    EXPECT_EQ(j["images"][0]["rms_px"].get<double>(), r.images[0].rms_px);
  }
}

TEST(IntrinsicsSynthetic, TooFewBoardsIsNotOk) {
  TempDir dir;
  SyntheticCase sc = random_case(21, 2);
  std::vector<std::string> paths = write_views(sc, dir, 21);
  paths.insert(paths.begin() + 1, dir.file("blank.png"));
  chronoscan::depth::write_png(paths[1], Image(320, 240, 1, 128.f));
  const cc::IntrinsicsResult r = cc::calibrate_intrinsics(paths, options_for(synthetic_board()));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("2 of 3"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("min_images"), std::string::npos) << r.message;
  ASSERT_EQ(r.images.size(), 3u);
  EXPECT_TRUE(r.images[0].found);
  EXPECT_FALSE(r.images[1].found);
  EXPECT_TRUE(r.images[1].corners_px.empty());
  const auto j = nlohmann::json::parse(cc::intrinsics_json(r));
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ(j["boards_found"].get<int>(), 2);
  EXPECT_TRUE(j["images"][1]["rms_px"].is_null());
  // A 7x6 board is not found in a view of a 9x6 one.
  cc::IntrinsicsOptions o = options_for(synthetic_board());
  o.board.cols = 7;
  o.min_images = 2;
  EXPECT_EQ(cc::calibrate_intrinsics({paths[0]}, o).boards_found(), 0u);
}

TEST(IntrinsicsInput, MismatchedSizesThrowNamingBoth) {
  TempDir dir;
  const std::string a = dir.file("a.png"), b = dir.file("b.png");
  chronoscan::depth::write_png(a, Image(320, 240, 1, 128.f));
  chronoscan::depth::write_png(b, Image(160, 120, 3, 128.f));
  try {
    cc::calibrate_intrinsics({a, b}, cc::IntrinsicsOptions{});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(a), std::string::npos) << m;
    EXPECT_NE(m.find(b), std::string::npos) << m;
    EXPECT_NE(m.find("160x120"), std::string::npos) << m;
  }
}

TEST(IntrinsicsInput, UnreadableImagesThrowNamingThem) {
  TempDir dir;
  const std::string good = dir.file("good.png"), corrupt = dir.file("corrupt.jpg");
  chronoscan::depth::write_png(good, Image(64, 48, 1, 128.f));
  std::ofstream(corrupt) << "not a JPEG\n";
  for (const std::string& bad : {corrupt, dir.file("missing.png")}) {
    try {
      cc::calibrate_intrinsics({good, bad}, cc::IntrinsicsOptions{});
      FAIL() << "no exception for " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

TEST(IntrinsicsInput, InvalidOptionsNameTheField) {
  cc::IntrinsicsOptions o;
  EXPECT_EQ(o.validate(), "");
  o.min_images = 1;
  EXPECT_NE(o.validate().find("min_images"), std::string::npos);
  EXPECT_THROW(cc::calibrate_intrinsics({}, o), std::invalid_argument);
  o = {};
  o.board.cols = 2;
  EXPECT_NE(o.validate().find("cols"), std::string::npos);
  o = {};
  o.subpix_half_window_px = 0;
  EXPECT_NE(o.validate().find("subpix_half_window_px"), std::string::npos);
  // No images at all: not an exception, a result that says why.
  const cc::IntrinsicsResult r = cc::calibrate_intrinsics({}, cc::IntrinsicsOptions{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("0 of 0"), std::string::npos) << r.message;
}
