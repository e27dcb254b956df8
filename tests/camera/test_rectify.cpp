// Rectification against OpenCV (cv::initUndistortRectifyMap + cv::remap) as an independent
// implementation, and the property the thesis needs it for: straight lines stay straight.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "chronoscan/camera/rectify.hpp"

namespace cc = chronoscan::camera;
namespace cd = chronoscan::depth;

namespace {

cc::CameraModel test_camera(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  cc::CameraModel c;
  c.width = 320;
  c.height = 240;
  c.fx = 250 + 100 * u(rng);
  c.fy = c.fx * (0.98 + 0.04 * u(rng));
  c.cx = 160 + 10 * (u(rng) - 0.5);
  c.cy = 120 + 10 * (u(rng) - 0.5);
  c.dist = {-0.3 + 0.4 * u(rng), -0.05 + 0.1 * u(rng), -0.002 + 0.004 * u(rng),
            -0.002 + 0.004 * u(rng), 0};
  return c;
}

/// A smooth random image (sums of random plane waves, 0..255) with `channels` channels.
cd::Image smooth_image(int w, int h, int channels, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  cd::Image im(w, h, channels);
  for (int c = 0; c < channels; ++c) {
    double kx[6], ky[6], ph[6];
    for (int k = 0; k < 6; ++k) {
      kx[k] = 0.3 * (u(rng) - 0.5), ky[k] = 0.3 * (u(rng) - 0.5), ph[k] = 6.3 * u(rng);
    }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double v = 0;
        for (int k = 0; k < 6; ++k) v += std::sin(kx[k] * x + ky[k] * y + ph[k]);
        im.at(x, y, c) = static_cast<float>(127.5 + 20 * v);
      }
  }
  return im;
}

cv::Mat to_cv(const cd::Image& im) {
  cv::Mat m(im.height, im.width, CV_32FC(im.channels));
  std::memcpy(m.data, im.data.data(), im.data.size() * sizeof(float));
  return m;
}

cc::CameraModel barrel_camera() {
  return {320, 240, 225, 225, 161, 119, {-0.3, 0.08, 0.0005, -0.0004, 0}};
}

/// The row of the intensity centroid of a bright line in column x, near row `guess`.
double centroid_row(const cd::Image& im, int x, double guess) {
  double sum = 0, weighted = 0;
  for (int y = static_cast<int>(guess) - 10; y <= static_cast<int>(guess) + 10; ++y) {
    if (y < 0 || y >= im.height) continue;
    sum += im.at(x, y);
    weighted += y * im.at(x, y);
  }
  return sum > 0 ? weighted / sum : guess;
}

/// Largest distance of the points (x_i, y_i) from their least-squares line.
double straightness_px(const std::vector<double>& xs, const std::vector<double>& ys) {
  const double n = static_cast<double>(xs.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    sx += xs[i], sy += ys[i], sxx += xs[i] * xs[i], sxy += xs[i] * ys[i];
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double offset = (sy - slope * sx) / n;
  double worst = 0;
  for (std::size_t i = 0; i < xs.size(); ++i)
    worst = std::max(worst, std::abs(ys[i] - slope * xs[i] - offset));
  return worst;
}

}  // namespace

TEST(Rectify, MatchesOpenCvUndistortRectifyMapAndRemap) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::CameraModel camera = test_camera(rng);
    const int channels = seed % 2 ? 1 : 3;
    const cd::Image distorted = smooth_image(camera.width, camera.height, channels, rng);
    const cc::RectifyMap map = cc::make_rectify_map(camera);
    const cd::Image ours = cc::apply(map, distorted);

    const cv::Mat K =
        (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
    const cv::Mat D = (cv::Mat_<double>(1, 5) << camera.dist.k1, camera.dist.k2, camera.dist.p1,
                       camera.dist.p2, camera.dist.k3);
    cv::Mat map_x, map_y, theirs;
    cv::initUndistortRectifyMap(K, D, cv::noArray(), K, cv::Size(camera.width, camera.height),
                                CV_32FC1, map_x, map_y);
    cv::remap(to_cv(distorted), theirs, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);

    double map_error = 0, sum_abs = 0;
    std::size_t n = 0;
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const std::size_t i = ours.index(x, y);
        const float sx = map_x.at<float>(y, x), sy = map_y.at<float>(y, x);
        // The interior: sources at least 2 px inside the image, where both sample alike.
        if (!(sx >= 2 && sy >= 2 && sx <= camera.width - 3 && sy <= camera.height - 3)) continue;
        ASSERT_FALSE(std::isnan(map.source_x[i])) << x << "," << y;
        map_error =
            std::max<double>(map_error, std::hypot(map.source_x[i] - sx, map.source_y[i] - sy));
        for (int c = 0; c < channels; ++c)
          sum_abs += std::abs(ours.at(x, y, c) - theirs.ptr<float>(y)[x * channels + c]);
        n += channels;
      }
    ASSERT_GT(n, 0.8 * camera.width * camera.height * channels);
    EXPECT_LT(map_error, 2e-3);
    EXPECT_LT(sum_abs / n, 0.1);  // grey levels; OpenCV quantises weights to 1/32 px
  }
}

TEST(Rectify, StraightLineStaysStraight) {
  // A bright line, straight in the rectified image (y = 0.08 x + 30, near the top where the
  // barrel distortion bends it most), drawn into the distorted image through the model.
  const cc::CameraModel camera = barrel_camera();
  cd::Image distorted(camera.width, camera.height, 1);
  const double a = 0.08, b = 30, norm = std::sqrt(1 + a * a);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const cc::Vec2 r = cc::rectify_pixel(camera, {u, static_cast<double>(v)});
      const double d = (r.y() - a * r.x() - b) / norm;
      distorted.at(u, v) = static_cast<float>(250 * std::exp(-d * d / (2 * 1.5 * 1.5)));
    }
  const cd::Image rectified = cc::rectify(distorted, camera);
  std::vector<double> xs, rect_rows, dist_rows;
  for (int x = 40; x < 280; x += 2) {
    xs.push_back(x);
    rect_rows.push_back(centroid_row(rectified, x, a * x + b));
    const cc::Vec2 seen = cc::distort_pixel(camera, {x, a * x + b});
    dist_rows.push_back(centroid_row(distorted, static_cast<int>(std::lround(seen.x())), seen.y()));
  }
  EXPECT_LT(straightness_px(xs, rect_rows), 0.05);
  // ... and the test can tell: in the distorted image the line is visibly curved.
  EXPECT_GT(straightness_px(xs, dist_rows), 1.5);
  for (std::size_t i = 0; i < xs.size(); ++i)
    EXPECT_NEAR(rect_rows[i], a * xs[i] + b, 0.05) << xs[i];
}

TEST(Rectify, OutsideIsZeroAnyChannelCountAndSharedMap) {
  // Pincushion distortion: the rectified corners come from outside the distorted image.
  const cc::CameraModel camera{320, 240, 225, 225, 161, 119, {0.2, 0.02, 0, 0, 0}};
  for (const int channels : {1, 2, 3, 4}) {
    SCOPED_TRACE(channels);
    cd::Image image(camera.width, camera.height, channels, 100.0f);
    for (std::size_t i = 0; i < image.data.size(); ++i) image.data[i] += static_cast<float>(i % 7);
    const cd::Image r = cc::rectify(image, camera);
    ASSERT_EQ(r.channels, channels);
    ASSERT_EQ(r.data.size(), image.data.size());
    for (int c = 0; c < channels; ++c) {
      EXPECT_EQ(r.at(0, 0, c), 0.0f);
      EXPECT_EQ(r.at(camera.width - 1, camera.height - 1, c), 0.0f);
      EXPECT_GE(r.at(camera.width / 2, camera.height / 2, c), 100.0f);
    }
    EXPECT_EQ(cc::apply(cc::make_rectify_map(camera), image).data, r.data);
  }
}

TEST(Rectify, NoDistortionIsTheIdentity) {
  std::mt19937_64 rng(3);
  cc::CameraModel camera = test_camera(rng);
  camera.dist = {};
  const cd::Image image = smooth_image(camera.width, camera.height, 3, rng);
  const cd::Image r = cc::rectify(image, camera);
  for (std::size_t i = 0; i < image.data.size(); ++i) ASSERT_EQ(r.data[i], image.data[i]) << i;
}

TEST(Rectify, RejectsWrongSizeAndInvalidCamera) {
  const cc::CameraModel camera = barrel_camera();
  EXPECT_THROW(cc::rectify(cd::Image(camera.width + 1, camera.height, 1), camera),
               std::invalid_argument);
  EXPECT_THROW(cc::apply(cc::make_rectify_map(camera), cd::Image(camera.width, 10, 3)),
               std::invalid_argument);
  cd::Image broken(camera.width, camera.height, 1);
  broken.data.pop_back();
  EXPECT_THROW(cc::rectify(broken, camera), std::invalid_argument);
  cc::CameraModel bad = camera;
  bad.fy = -1;
  EXPECT_THROW(cc::make_rectify_map(bad), std::invalid_argument);
  try {
    cc::rectify(cd::Image(camera.width, camera.height, 1), bad);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CameraModel.fy"), std::string::npos);
  }
}
