// The peer's observations: the chessboard's plane from rendered images (camera simulator,
// OpenCV's detector and solvePnP) and from laser points (RANSAC in a crop box).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "chronoscan/calib/plane_method.hpp"
#include "chronoscan/camera/render.hpp"

namespace chronoscan::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

camera::CameraModel board_camera() {
  camera::CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = 610;
  c.fy = 605;
  c.cx = 318;
  c.cy = 243;
  c.dist.k1 = -0.12;
  c.dist.k2 = 0.03;
  c.dist.p1 = 0.0005;
  return c;
}

// The board in its own frame: a checker over the (cols + 1) x (rows + 1) squares whose grid
// lines pass through board_points(), and four white strips for the margin.
camera::RenderScene board_scene(const ChessboardSpec& b) {
  const double s = b.square_m;
  const auto o = board_outline(b);  // TL, TR, BR, BL
  const double x0 = o[0].x(), x1 = o[2].x(), y0 = o[0].y(), y1 = o[2].y();
  const double sx0 = -s, sx1 = b.cols * s, sy0 = -s, sy1 = b.rows * s;
  const auto rect = [](double a0, double a1, double b0, double b1) {
    return std::vector<Vec3>{Vec3(a0, b0, 0), Vec3(a1, b0, 0), Vec3(a1, b1, 0), Vec3(a0, b1, 0)};
  };
  camera::Texture white;
  white.colour_a = {235, 235, 235};
  camera::Texture checker;
  checker.kind = camera::Texture::Kind::kChecker;
  checker.colour_a = {25, 25, 25};
  checker.colour_b = {235, 235, 235};
  checker.origin = Vec3(-s, -s, 0);
  checker.square_m = s;
  camera::RenderScene scene;
  scene.polygons.push_back({rect(sx0, sx1, sy0, sy1), checker});
  scene.polygons.push_back({rect(x0, x1, y0, sy0), white});
  scene.polygons.push_back({rect(x0, x1, sy1, y1), white});
  scene.polygons.push_back({rect(x0, sx0, sy0, sy1), white});
  scene.polygons.push_back({rect(sx1, x1, sy0, sy1), white});
  return scene;
}

// A board pose 1.6-2.4 m away, tilted up to 30 deg, facing the camera.
Isometry3 board_pose(std::mt19937_64& rng, const ChessboardSpec& b) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(-1, 1), depth(1.6, 2.4), angle(0, 30 * kPi / 180);
  Isometry3 T = Isometry3::Identity();
  T.linear() =
      Eigen::AngleAxisd(angle(rng), Vec3(n(rng), n(rng), 0).normalized()).toRotationMatrix();
  const Vec3 centre_board((b.cols - 1) * b.square_m / 2, (b.rows - 1) * b.square_m / 2, 0);
  const Vec3 centre_camera(0.25 * u(rng), 0.15 * u(rng), depth(rng));
  T.translation() = centre_camera - T.linear() * centre_board;
  return T;
}

TEST(BoardDetection, FindsTheRenderedBoardsPlane) {
  const ChessboardSpec board;  // 9x6, 0.08 m
  const camera::CameraModel cam = board_camera();
  camera::ImagingOptions imaging;
  imaging.supersample = 2;
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const Isometry3 T_camera_board = board_pose(rng, board);
    imaging.seed = seed;
    const auto rendered = camera::render(board_scene(board), cam, T_camera_board, imaging);
    const BoardInImage found = locate_board_in_image(rendered.image, cam, board);
    ASSERT_TRUE(found.ok) << found.message;
    const Vec3 n_true = -T_camera_board.linear().col(2);  // towards the camera
    const double d_true = n_true.dot(T_camera_board.translation());
    const double angle_deg = std::acos(std::min(1.0, found.normal_camera.dot(n_true))) * 180 / kPi;
    // One view's board normal: 0.77 deg for seed 1 in the clang sanitizer build, whose
    // rounding in the renderer moves the detected corners by hundredths of a pixel.
    std::cout << "seed " << seed << ": board normal off by " << angle_deg << " deg\n";
    EXPECT_LT(angle_deg, 1.0);
    EXPECT_NEAR(found.offset_m, d_true, 0.01);
    EXPECT_LT(found.offset_m, 0);  // n . X = d < 0 with n towards the camera
    EXPECT_NEAR(found.normal_camera.norm(), 1, 1e-9);
    EXPECT_LT(found.reprojection_rms_px, 0.3);
    // Every detected corner lies on the found plane.
    for (const Vec3& p : board_points(board)) {
      EXPECT_NEAR(found.normal_camera.dot(found.T_camera_board * p), found.offset_m, 1e-9);
    }
  }
}

TEST(BoardDetection, ImageWithoutABoardIsNotOk) {
  const camera::CameraModel cam = board_camera();
  const depth::Image blank(cam.width, cam.height, 3, 128.0f);
  const BoardInImage none = locate_board_in_image(blank, cam, ChessboardSpec{});
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("no 9x6 chessboard"), std::string::npos) << none.message;
  const BoardInImage small = locate_board_in_image(depth::Image(20, 10, 1), cam, ChessboardSpec{});
  EXPECT_FALSE(small.ok);
  EXPECT_NE(small.message.find("camera model is 640x480"), std::string::npos) << small.message;
  ChessboardSpec bad;
  bad.square_m = 0;
  EXPECT_THROW(locate_board_in_image(blank, cam, bad), std::invalid_argument);
}

TEST(BoardDetection, FindsTheBoardInLaserPoints) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.015);
  std::uniform_real_distribution<double> u(-1, 1);
  const Vec3 n_true = Vec3(0.2, -0.9, 0.3).normalized();  // towards the laser at the origin
  const Vec3 centre(0.3, 2.5, -0.2);
  const Vec3 a = n_true.cross(Vec3::UnitZ()).normalized(), b = n_true.cross(a);
  cloud::PointCloud cloud;
  for (int i = 0; i < 400; ++i) {  // the board, 0.9 x 0.7 m, range noise along the ray
    const Vec3 p = centre + 0.45 * u(rng) * a + 0.35 * u(rng) * b;
    cloud.points.push_back(p + noise(rng) * p.normalized());
  }
  for (int i = 0; i < 60; ++i) {  // clutter in the crop: a stand below the board
    cloud.points.push_back(centre + Vec3(0.05 * u(rng), 0.05 * u(rng), -0.6 + 0.2 * u(rng)));
  }
  for (int i = 0; i < 300; ++i) {  // a wall outside the crop
    cloud.points.push_back(Vec3(3 * u(rng), 5.0, 2 * u(rng)));
  }
  CropBox crop;
  crop.min = centre - Vec3(0.8, 0.8, 0.9);
  crop.max = centre + Vec3(0.8, 0.8, 0.8);
  const BoardInLaser found = locate_board_in_laser(cloud, crop, RansacPlaneOptions{});
  ASSERT_TRUE(found.ok) << found.message;
  EXPECT_GT(found.normal_laser.dot(n_true), std::cos(1.5 * kPi / 180));
  EXPECT_NEAR(found.offset_m, n_true.dot(centre), 0.01);
  EXPECT_GE(found.points.size(), 350u);
  EXPECT_LE(found.points.size(), 410u);
  for (const Vec3& p : found.points) EXPECT_TRUE(crop.contains(p));

  CropBox empty;
  empty.min = Vec3(10, 10, 10);
  empty.max = Vec3(11, 11, 11);
  const BoardInLaser none = locate_board_in_laser(cloud, empty, RansacPlaneOptions{});
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("crop box holds 0 points"), std::string::npos) << none.message;
  RansacPlaneOptions bad;
  bad.threshold_m = -1;
  EXPECT_THROW(locate_board_in_laser(cloud, crop, bad), std::invalid_argument);
}

}  // namespace
}  // namespace chronoscan::calib
