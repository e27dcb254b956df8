// Rectification by a precomputed map (rectify.hpp), thesis sec. 4.2.4.
#include "chronoscan/camera/rectify.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/common/parallel.hpp"

namespace chronoscan::camera {

namespace {

/// Bilinear sample of channel block `out` at (x, y), inside [-0.5, w - 0.5) x [-0.5, h - 0.5):
/// positions within half a pixel of the border take the edge pixels.
void sample_bilinear(const depth::Image& image, float x, float y, float* out) {
  const float xc = std::clamp(x, 0.0f, static_cast<float>(image.width - 1));
  const float yc = std::clamp(y, 0.0f, static_cast<float>(image.height - 1));
  const int x0 = static_cast<int>(xc), y0 = static_cast<int>(yc);
  const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
  const float tx = xc - x0, ty = yc - y0;
  const int c = image.channels;
  const float* p00 = &image.data[image.index(x0, y0) * c];
  const float* p10 = &image.data[image.index(x1, y0) * c];
  const float* p01 = &image.data[image.index(x0, y1) * c];
  const float* p11 = &image.data[image.index(x1, y1) * c];
  for (int k = 0; k < c; ++k) {
    const float top = p00[k] + tx * (p10[k] - p00[k]);
    const float bottom = p01[k] + tx * (p11[k] - p01[k]);
    out[k] = top + ty * (bottom - top);
  }
}

}  // namespace

RectifyMap make_rectify_map(const CameraModel& camera) {
  if (auto m = camera.validate(); !m.empty()) throw std::invalid_argument(m);
  RectifyMap map;
  map.width = camera.width;
  map.height = camera.height;
  const std::size_t n = static_cast<std::size_t>(camera.width) * camera.height;
  map.source_x.assign(n, std::numeric_limits<float>::quiet_NaN());
  map.source_y.assign(n, std::numeric_limits<float>::quiet_NaN());
  common::parallel_for(
      static_cast<std::size_t>(camera.height),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v)
          for (int u = 0; u < camera.width; ++u) {
            const Vec2 s = distort_pixel(camera, Vec2(u, static_cast<double>(v)));
            if (!s.allFinite() || !in_image(camera, s)) continue;
            const std::size_t i = v * camera.width + u;
            map.source_x[i] = static_cast<float>(s.x());
            map.source_y[i] = static_cast<float>(s.y());
          }
      },
      0, 16);
  return map;
}

depth::Image apply(const RectifyMap& map, const depth::Image& distorted) {
  if (distorted.width != map.width || distorted.height != map.height)
    throw std::invalid_argument("rectify: the image is " + std::to_string(distorted.width) + "x" +
                                std::to_string(distorted.height) + ", the camera " +
                                std::to_string(map.width) + "x" + std::to_string(map.height));
  if (distorted.channels < 1 ||
      distorted.data.size() != distorted.pixels() * static_cast<std::size_t>(distorted.channels))
    throw std::invalid_argument("rectify: inconsistent image (channels or data size)");
  depth::Image out(map.width, map.height, distorted.channels, 0.0f);
  const int c = distorted.channels;
  common::parallel_for(
      static_cast<std::size_t>(map.height),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin * map.width; i < end * map.width; ++i)
          if (!std::isnan(map.source_x[i]))
            sample_bilinear(distorted, map.source_x[i], map.source_y[i], &out.data[i * c]);
      },
      0, 16);
  return out;
}

depth::Image rectify(const depth::Image& distorted, const CameraModel& camera) {
  if (auto m = camera.validate(); !m.empty()) throw std::invalid_argument(m);
  if (distorted.width != camera.width || distorted.height != camera.height)
    throw std::invalid_argument("rectify: the image is " + std::to_string(distorted.width) + "x" +
                                std::to_string(distorted.height) + ", the camera " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height));
  return apply(make_rectify_map(camera), distorted);
}

}  // namespace chronoscan::camera
