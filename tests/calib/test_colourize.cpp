// Colouring a laser cloud from an image (fig. 4.18): images whose colours are known at every
// position -- regions of one colour, and a ramp whose colour is the pixel position itself.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "chronoscan/calib/colourize.hpp"

namespace chronoscan::calib {
namespace {

camera::CameraModel small_camera() {
  camera::CameraModel c;
  c.width = 240;
  c.height = 160;
  c.fx = c.fy = 150;
  c.cx = 119.5;
  c.cy = 79.5;
  return c;
}

Isometry3 rig() {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(0.15, Vec3(0.3, -1, 0.2).normalized()).toRotationMatrix();
  T.translation() = Vec3(0.12, -0.05, 0.2);
  return T;
}

// Laser points whose camera-frame images are the given pixels at the given depths.
cloud::PointCloud cloud_at(const camera::CameraModel& cam, const Isometry3& T_camera_laser,
                           const std::vector<Vec2>& pixels, double depth_m) {
  cloud::PointCloud c;
  for (const Vec2& px : pixels) {
    const Vec3 p_camera((px.x() - cam.cx) / cam.fx * depth_m, (px.y() - cam.cy) / cam.fy * depth_m,
                        depth_m);
    c.points.push_back(T_camera_laser.inverse() * p_camera);
  }
  return c;
}

TEST(Colourize, RegionsGiveTheirColours) {
  // Left half red, right half green, bottom-right quarter blue.
  const camera::CameraModel cam = small_camera();
  depth::Image image(cam.width, cam.height, 3, 0.0f);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const int channel = x < 120 ? 0 : (y < 80 ? 1 : 2);
      image.at(x, y, channel) = 250;
    }
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(0, cam.width - 1), uy(0, cam.height - 1);
  std::vector<Vec2> pixels;
  std::vector<int> expected;
  while (pixels.size() < 300) {
    const Vec2 px(ux(rng), uy(rng));
    if (std::abs(px.x() - 119.5) < 1.5 || (px.x() > 118 && std::abs(px.y() - 79.5) < 1.5)) continue;
    pixels.push_back(px);
    expected.push_back(px.x() < 119.5 ? 0 : (px.y() < 79.5 ? 1 : 2));
  }
  const auto result = colourize(cloud_at(cam, rig(), pixels, 3.0), image, cam, rig(), true, false);
  ASSERT_EQ(result.coloured, pixels.size());
  ASSERT_EQ(result.cloud.colors.size(), pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    SCOPED_TRACE("point " + std::to_string(i));
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(result.cloud.colors[i][static_cast<std::size_t>(k)], k == expected[i] ? 250 : 0);
    }
  }
}

// R = x / 2, G = y / 2 of the pixel, B = 7: bilinear sampling is exact on a linear ramp, so a
// point's colour tells where it was projected.
depth::Image ramp_image(const camera::CameraModel& cam) {
  depth::Image image(cam.width, cam.height, 3);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      image.at(x, y, 0) = 0.5f * static_cast<float>(x);
      image.at(x, y, 1) = 0.5f * static_cast<float>(y);
      image.at(x, y, 2) = 7;
    }
  }
  return image;
}

TEST(Colourize, SamplesWhereTheModelProjects) {
  camera::CameraModel cam = small_camera();
  cam.dist.k1 = -0.2;
  cam.dist.k2 = 0.05;
  cam.dist.p1 = 0.001;
  cam.dist.p2 = -0.002;
  const depth::Image image = ramp_image(cam);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(10, cam.width - 11), uy(10, cam.height - 11);
  std::vector<Vec2> pixels;
  for (int i = 0; i < 200; ++i) pixels.emplace_back(ux(rng), uy(rng));
  const cloud::PointCloud cloud = cloud_at(cam, rig(), pixels, 2.5);
  for (const bool rectified : {true, false}) {
    SCOPED_TRACE(rectified ? "rectified" : "distorted");
    const auto result = colourize(cloud, image, cam, rig(), rectified, false);
    std::size_t k = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Vec3 p = rig() * cloud.points[i];
      const auto px = rectified ? camera::project_rectified(cam, p) : camera::project(cam, p);
      ASSERT_TRUE(px);
      if (!camera::in_image(cam, *px)) continue;
      ASSERT_LT(k, result.cloud.size());
      EXPECT_NEAR(result.cloud.colors[k][0], 0.5 * px->x(), 0.51);
      EXPECT_NEAR(result.cloud.colors[k][1], 0.5 * px->y(), 0.51);
      EXPECT_EQ(result.cloud.colors[k][2], 7);
      EXPECT_EQ(result.cloud.points[k], cloud.points[i]);  // still the laser frame
      ++k;
    }
    EXPECT_EQ(k, result.coloured);
  }
}

TEST(Colourize, CountsAndKeepsOrDropsUncolouredPoints) {
  const camera::CameraModel cam = small_camera();
  const depth::Image grey(cam.width, cam.height, 1, 42.0f);
  cloud::PointCloud cloud = cloud_at(cam, rig(), {{10, 10}, {100, 50}, {-40, 30}, {30, 500}}, 2);
  cloud.points.push_back(rig().inverse() * Vec3(0.1, 0.1, -1.5));  // behind
  cloud.points.push_back(rig().inverse() * Vec3(0.1, 0.1, 0.0));   // in the camera's plane
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    cloud.normals.push_back(Vec3::UnitZ());
    cloud.times.push_back(static_cast<double>(i));
  }
  const auto dropped = colourize(cloud, grey, cam, rig(), true, false);
  EXPECT_EQ(dropped.coloured, 2u);
  EXPECT_EQ(dropped.outside, 2u);
  EXPECT_EQ(dropped.behind, 2u);
  ASSERT_EQ(dropped.cloud.size(), 2u);
  EXPECT_EQ(dropped.cloud.validate(), "");
  EXPECT_EQ(dropped.cloud.times, (std::vector<double>{0, 1}));
  for (const auto& rgb : dropped.cloud.colors) EXPECT_EQ(rgb, (cloud::Rgb{42, 42, 42}));

  const auto kept = colourize(cloud, grey, cam, rig(), true, true);
  EXPECT_EQ(kept.coloured, 2u);
  ASSERT_EQ(kept.cloud.size(), cloud.size());
  EXPECT_EQ(kept.cloud.validate(), "");
  EXPECT_EQ(kept.cloud.times, cloud.times);
  for (std::size_t i = 2; i < cloud.size(); ++i) EXPECT_EQ(kept.cloud.colors[i], kUncolouredGrey);
}

TEST(Colourize, FoldedDistortionDoesNotColourPointsOutsideTheView) {
  // With strong barrel distortion the polynomial turns back: a point far off-axis would
  // "project" into the image; it must count as outside.
  camera::CameraModel cam = small_camera();
  cam.dist.k1 = -0.5;
  const cloud::PointCloud cloud =
      cloud_at(cam, Isometry3::Identity(), {{119.5 + 150 * 1.6, 79.5}}, 1);
  const auto px = camera::project(cam, cloud.points[0]);
  ASSERT_TRUE(px);
  const auto result = colourize(cloud, ramp_image(cam), cam, Isometry3::Identity(), false, false);
  EXPECT_EQ(result.coloured, 0u);
  EXPECT_EQ(result.outside, 1u);
}

TEST(Colourize, RejectsInvalidInputs) {
  const camera::CameraModel cam = small_camera();
  const depth::Image image(cam.width, cam.height, 3, 1.0f);
  const cloud::PointCloud cloud = cloud_at(cam, rig(), {{10, 10}}, 2);
  EXPECT_THROW(colourize(cloud, depth::Image(10, 10, 3), cam, rig(), true, false),
               std::invalid_argument);
  camera::CameraModel bad = cam;
  bad.fy = -1;
  EXPECT_THROW(colourize(cloud, image, bad, rig(), true, false), std::invalid_argument);
  Isometry3 sheared = rig();
  sheared.linear()(0, 1) += 0.3;
  EXPECT_THROW(colourize(cloud, image, cam, sheared, true, false), std::invalid_argument);
  cloud::PointCloud nan_cloud = cloud;
  nan_cloud.points[0].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(colourize(nan_cloud, image, cam, rig(), true, false), std::invalid_argument);
  depth::Image broken = image;
  broken.data.pop_back();
  EXPECT_THROW(colourize(cloud, broken, cam, rig(), true, false), std::invalid_argument);
  EXPECT_EQ(colourize(cloud::PointCloud{}, image, cam, rig(), true, false).cloud.size(), 0u);
}

}  // namespace
}  // namespace chronoscan::calib
