#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

std::string Image::validate() const {
  if (width < 0 || height < 0) return "negative size";
  if (pixels() > 0 && channels != 1 && channels != 3)
    return "channels must be 1 or 3, not " + std::to_string(channels);
  if (data.size() != pixels() * static_cast<std::size_t>(channels))
    return "data holds " + std::to_string(data.size()) + " values for " + std::to_string(width) +
           "x" + std::to_string(height) + "x" + std::to_string(channels);
  return {};
}

Image to_grey(const Image& image) {
  if (image.channels != 3) return image;
  Image g(image.width, image.height, 1);
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    const float* c = &image.data[3 * i];
    g.data[i] = 0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2];
  }
  return g;
}

}  // namespace chronoscan::depth
