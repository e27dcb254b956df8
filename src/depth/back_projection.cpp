#include "chronoscan/depth/back_projection.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::depth {

cloud::PointCloud range_to_cloud(const Image& range, const Image& image,
                                 const PinholeCamera& camera) {
  if (range.channels != 1 || range.width != image.width || range.height != image.height)
    throw std::invalid_argument("range_to_cloud: a one-channel range image the image's size");
  if (auto m = camera.validate(); !m.empty()) throw std::invalid_argument("range_to_cloud: " + m);
  cloud::PointCloud c;
  for (int y = 0; y < range.height; ++y)
    for (int x = 0; x < range.width; ++x) {
      const float r = range.at(x, y);
      if (!known_range(r)) continue;
      c.points.push_back(static_cast<double>(r) * camera.ray(x, y));
      cloud::Rgb rgb;
      for (int k = 0; k < 3; ++k) {
        const float v = image.at(x, y, image.channels == 3 ? k : 0);
        rgb[k] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
      c.colors.push_back(rgb);
      c.viewpoints.emplace_back(0, 0, 0);
    }
  return c;
}

}  // namespace chronoscan::depth
