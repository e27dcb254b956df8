// The camera model against OpenCV (cv::projectPoints, cv::undistortPoints) as an independent
// implementation, round trips of the distortion and its Newton inverse, and validate().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "chronoscan/camera/camera_model.hpp"

namespace cc = chronoscan::camera;

namespace {

/// A realistic camera: 640x480-ish, moderate distortion (monotonic over the image).
cc::CameraModel random_camera(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  cc::CameraModel c;
  c.width = 480 + static_cast<int>(320 * u(rng));
  c.height = 360 + static_cast<int>(240 * u(rng));
  c.fx = 400 + 600 * u(rng);
  c.fy = c.fx * (0.97 + 0.06 * u(rng));
  c.cx = c.width / 2.0 + 30 * (u(rng) - 0.5);
  c.cy = c.height / 2.0 + 30 * (u(rng) - 0.5);
  c.dist = {-0.3 + 0.4 * u(rng), -0.1 + 0.2 * u(rng), -0.002 + 0.004 * u(rng),
            -0.002 + 0.004 * u(rng), -0.02 + 0.04 * u(rng)};
  return c;
}

cv::Mat cv_K(const cc::CameraModel& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat cv_D(const cc::CameraModel& c) {
  return (cv::Mat_<double>(1, 5) << c.dist.k1, c.dist.k2, c.dist.p1, c.dist.p2, c.dist.k3);
}

cc::Vec2 random_pixel(const cc::CameraModel& c, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  return {-0.5 + c.width * u(rng), -0.5 + c.height * u(rng)};
}

}  // namespace

TEST(CameraModel, ProjectMatchesOpenCvProjectPoints) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::CameraModel camera = random_camera(rng);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<cv::Point3d> points;
    for (int i = 0; i < 100; ++i) {
      const double z = 1 + 4 * (u(rng) + 1);
      points.emplace_back(0.6 * z * u(rng), 0.45 * z * u(rng), z);
    }
    std::vector<cv::Point2d> expected;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv_K(camera), cv_D(camera),
                      expected);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const auto p = cc::project(camera, cc::Vec3(points[i].x, points[i].y, points[i].z));
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->x(), expected[i].x, 1e-9) << i;
      EXPECT_NEAR(p->y(), expected[i].y, 1e-9) << i;
    }
  }
}

TEST(CameraModel, RectifyPixelMatchesOpenCvUndistortPoints) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(100 + seed);
    const cc::CameraModel camera = random_camera(rng);
    std::vector<cv::Point2d> pixels;
    for (int i = 0; i < 100; ++i) {
      const cc::Vec2 p = random_pixel(camera, rng);
      pixels.emplace_back(p.x(), p.y());
    }
    std::vector<cv::Point2d> expected;
    // OpenCV's fixed-point iteration, run far past its default 5 rounds.
    cv::undistortPoints(
        pixels, expected, cv_K(camera), cv_D(camera), cv::noArray(), cv_K(camera),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const cc::Vec2 r = cc::rectify_pixel(camera, {pixels[i].x, pixels[i].y});
      EXPECT_NEAR(r.x(), expected[i].x, 1e-6) << i;
      EXPECT_NEAR(r.y(), expected[i].y, 1e-6) << i;
      // And exact: distorting it again gives the pixel back.
      const cc::Vec2 back = cc::distort_pixel(camera, r);
      EXPECT_NEAR(back.x(), pixels[i].x, 1e-9) << i;
      EXPECT_NEAR(back.y(), pixels[i].y, 1e-9) << i;
    }
  }
}

TEST(CameraModel, DistortionRoundTripsBothWays) {
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(200 + seed);
    const cc::CameraModel camera = random_camera(rng);
    for (int i = 0; i < 200; ++i) {
      const cc::Vec2 p = random_pixel(camera, rng);
      const cc::Vec2 xd((p.x() - camera.cx) / camera.fx, (p.y() - camera.cy) / camera.fy);
      const cc::Vec2 x = cc::undistort_normalized(camera.dist, xd);
      EXPECT_LT((cc::distort_normalized(camera.dist, x) - xd).norm(), 1e-12);
      // The other way, from an undistorted point inside the rectified field of view.
      const cc::Vec2 x2 = 0.9 * x;
      const cc::Vec2 xd2 = cc::distort_normalized(camera.dist, x2);
      EXPECT_LT((cc::undistort_normalized(camera.dist, xd2) - x2).norm(), 1e-12);
    }
  }
}

TEST(CameraModel, UndistortStaysFiniteForExtremeCoefficients) {
  // Strong barrel distortion folds back: x (1 + k1 r^2) peaks at r = 1/sqrt(-3 k1). Beyond the
  // fold no preimage exists; the solver must end at the best point, finite, without hanging.
  const cc::Distortion d{-0.5, 0, 0, 0, 0};
  const double r_fold = 1 / std::sqrt(1.5), rd_max = r_fold * (1 - 0.5 * r_fold * r_fold);
  for (const double rd : {0.3, 0.5, rd_max - 1e-6, 0.6, 1.0, 5.0, 1e6}) {
    SCOPED_TRACE("rd " + std::to_string(rd));
    const cc::Vec2 x = cc::undistort_normalized(d, {rd, 0});
    ASSERT_TRUE(x.allFinite());
    const double residual = (cc::distort_normalized(d, x) - cc::Vec2(rd, 0)).norm();
    if (rd < rd_max) {
      EXPECT_LT(residual, 1e-9);
      EXPECT_LT(x.norm(), r_fold + 1e-3);  // the branch through the centre
    }
  }
  // Coefficients far outside any real lens, tangential terms included.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-50, 50);
  for (int i = 0; i < 200; ++i) {
    const cc::Distortion wild{u(rng), u(rng), u(rng) / 10, u(rng) / 10, u(rng)};
    const cc::Vec2 xd(u(rng) / 25, u(rng) / 25);
    const cc::Vec2 x = cc::undistort_normalized(wild, xd);
    EXPECT_TRUE(x.allFinite()) << i;
    // Never worse than taking x_d itself as the answer.
    EXPECT_LE((cc::distort_normalized(wild, x) - xd).norm(),
              (cc::distort_normalized(wild, xd) - xd).norm())
        << i;
  }
}

TEST(CameraModel, UndistortEdgeCases) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const cc::Distortion d{-0.2, 0.05, 0.001, -0.001, 0.01};
  EXPECT_TRUE(cc::undistort_normalized(d, {nan, 0}).array().isNaN().all());
  EXPECT_EQ(cc::undistort_normalized({}, {0.3, -0.2}), cc::Vec2(0.3, -0.2));
  EXPECT_EQ(cc::undistort_normalized(d, {0, 0}), cc::Vec2(0, 0));
}

TEST(CameraModel, ProjectRectifiedRayAndImageBounds) {
  std::mt19937_64 rng(11);
  const cc::CameraModel camera = random_camera(rng);
  EXPECT_FALSE(cc::project(camera, {0.1, 0.2, 0}).has_value());
  EXPECT_FALSE(cc::project(camera, {0.1, 0.2, -1}).has_value());
  EXPECT_FALSE(cc::project_rectified(camera, {0.1, 0.2, -1}).has_value());
  const auto r = cc::project_rectified(camera, {0.4, -0.3, 2});
  ASSERT_TRUE(r.has_value());
  EXPECT_DOUBLE_EQ(r->x(), camera.fx * 0.2 + camera.cx);
  EXPECT_DOUBLE_EQ(r->y(), camera.fy * -0.15 + camera.cy);
  // project(ray through pixel) is the pixel, and the rectified projection of the same point is
  // rectify_pixel of it.
  for (int i = 0; i < 100; ++i) {
    const cc::Vec2 p = random_pixel(camera, rng);
    const cc::Vec3 ray = cc::pixel_ray(camera, p);
    EXPECT_NEAR(ray.norm(), 1, 1e-15);
    EXPECT_LT((*cc::project(camera, 3.0 * ray) - p).norm(), 1e-9);
    EXPECT_LT((*cc::project_rectified(camera, ray) - cc::rectify_pixel(camera, p)).norm(), 1e-9);
  }
  EXPECT_TRUE(cc::in_image(camera, {-0.5, -0.5}));
  EXPECT_FALSE(cc::in_image(camera, {-0.5001, 0}));
  EXPECT_FALSE(cc::in_image(camera, {camera.width - 0.5, 0}));
  EXPECT_TRUE(cc::in_image(camera, {camera.width - 0.5001, camera.height - 0.5001}));
  EXPECT_FALSE(cc::in_image(camera, {0, camera.height - 0.5}));
}

TEST(CameraModel, KAndPinhole) {
  cc::CameraModel c{640, 480, 500, 510, 320.5, 239.5, {}};
  const Eigen::Matrix3d K = c.K();
  EXPECT_EQ(K(0, 0), 500);
  EXPECT_EQ(K(1, 1), 510);
  EXPECT_EQ(K(0, 2), 320.5);
  EXPECT_EQ(K(1, 2), 239.5);
  EXPECT_EQ(K(2, 2), 1);
  EXPECT_EQ(K(0, 1), 0);
  EXPECT_EQ(K(1, 0), 0);
  EXPECT_EQ(c.pinhole().fy, 510);
  EXPECT_EQ(c.validate(), "");
}

TEST(CameraModel, ValidateNamesTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const cc::CameraModel good{640, 480, 500, 500, 320, 240, {0.1, 0.01, 0, 0, 0}};
  struct Case {
    void (*mutate)(cc::CameraModel&, double, double);
    const char* field;
  };
  const Case cases[] = {
      {[](cc::CameraModel& c, double, double) { c.width = 0; }, "CameraModel.width"},
      {[](cc::CameraModel& c, double, double) { c.height = -3; }, "CameraModel.height"},
      {[](cc::CameraModel& c, double, double) { c.fx = -1; }, "CameraModel.fx"},
      {[](cc::CameraModel& c, double n, double) { c.fx = n; }, "CameraModel.fx"},
      {[](cc::CameraModel& c, double, double) { c.fy = 0; }, "CameraModel.fy"},
      {[](cc::CameraModel& c, double, double i) { c.cx = i; }, "CameraModel.cx"},
      {[](cc::CameraModel& c, double n, double) { c.cy = n; }, "CameraModel.cy"},
      {[](cc::CameraModel& c, double n, double) { c.dist.k1 = n; }, "CameraModel.dist.k1"},
      {[](cc::CameraModel& c, double, double i) { c.dist.p2 = i; }, "CameraModel.dist.p2"},
      {[](cc::CameraModel& c, double n, double) { c.dist.k3 = n; }, "CameraModel.dist.k3"},
  };
  for (const Case& k : cases) {
    cc::CameraModel c = good;
    k.mutate(c, nan, inf);
    const std::string m = c.validate();
    EXPECT_EQ(m.rfind(std::string(k.field) + " ", 0), 0u) << m;
  }
}
