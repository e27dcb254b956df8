// Coloured point clouds (thesis sec. 4.2.6, fig. 4.18): transform, project, sample.
#include "chronoscan/calib/colourize.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace {

// Bilinear sample of channel c at a pixel position (pixel centres at integers), clamped to
// the outermost pixel centres.
float bilinear(const depth::Image& image, const Vec2& pixel, int c) {
  const double x = std::clamp(pixel.x(), 0.0, static_cast<double>(image.width - 1));
  const double y = std::clamp(pixel.y(), 0.0, static_cast<double>(image.height - 1));
  const int x0 = std::min(static_cast<int>(x), image.width - 1);
  const int y0 = std::min(static_cast<int>(y), image.height - 1);
  const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
  const double fx = x - x0, fy = y - y0;
  const double top = (1 - fx) * image.at(x0, y0, c) + fx * image.at(x1, y0, c);
  const double bottom = (1 - fx) * image.at(x0, y1, c) + fx * image.at(x1, y1, c);
  return static_cast<float>((1 - fy) * top + fy * bottom);
}

cloud::Rgb colour_at(const depth::Image& image, const Vec2& pixel) {
  cloud::Rgb rgb{};
  for (int k = 0; k < 3; ++k) {
    const float v = bilinear(image, pixel, image.channels == 3 ? k : 0);
    rgb[static_cast<std::size_t>(k)] =
        static_cast<std::uint8_t>(std::isfinite(v) ? std::clamp(std::lround(v), 0L, 255L) : 0L);
  }
  return rgb;
}

// Far outside the field of view a distortion polynomial can turn back into the image; such a
// pixel does not undistort to the point's own ray.
bool folded(const camera::CameraModel& camera, const Vec3& p_camera, const Vec2& pixel) {
  const auto rectified = camera::project_rectified(camera, p_camera);
  return !rectified || (camera::rectify_pixel(camera, pixel) - *rectified).norm() > 0.5;
}

void check_inputs(const cloud::PointCloud& cloud_laser, const depth::Image& image,
                  const camera::CameraModel& camera, const Isometry3& T_camera_laser) {
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = image.validate(); !why.empty()) {
    throw std::invalid_argument("colourize: image: " + why);
  }
  if (image.width != camera.width || image.height != camera.height) {
    throw std::invalid_argument("colourize: the image is " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " but the camera is " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  if (const std::string why = cloud_laser.validate(); !why.empty()) {
    throw std::invalid_argument("colourize: cloud: " + why);
  }
  if (!detail::is_rigid(T_camera_laser)) {
    throw std::invalid_argument("colourize: T_camera_laser must be a finite rigid transform");
  }
}

}  // namespace

ColourizeResult colourize(const cloud::PointCloud& cloud_laser, const depth::Image& image,
                          const camera::CameraModel& camera, const Isometry3& T_camera_laser,
                          bool rectified_image, bool keep_uncoloured) {
  check_inputs(cloud_laser, image, camera, T_camera_laser);
  ColourizeResult out;
  std::vector<bool> keep(cloud_laser.size(), keep_uncoloured);
  std::vector<cloud::Rgb> colours(cloud_laser.size(), kUncolouredGrey);
  for (std::size_t i = 0; i < cloud_laser.size(); ++i) {
    const Vec3 p_camera = T_camera_laser * cloud_laser.points[i];  // Eq. (4.10)
    const auto pixel = rectified_image ? camera::project_rectified(camera, p_camera)
                                       : camera::project(camera, p_camera);
    if (!(p_camera.z() > 0)) {
      ++out.behind;
      continue;
    }
    if (!pixel || !pixel->allFinite() || !camera::in_image(camera, *pixel) ||
        (!rectified_image && folded(camera, p_camera, *pixel))) {
      ++out.outside;
      continue;
    }
    keep[i] = true;
    colours[i] = colour_at(image, *pixel);
    ++out.coloured;
  }
  out.cloud = cloud_laser.select(keep);
  out.cloud.colors.clear();
  for (std::size_t i = 0; i < cloud_laser.size(); ++i) {
    if (keep[i]) out.cloud.colors.push_back(colours[i]);
  }
  return out;
}

}  // namespace chronoscan::calib
