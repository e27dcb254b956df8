// Images as plain data: row-major float pixels with interleaved channels. A range image is
// a one-channel Image whose pixels are ranges in metres, NaN where unknown.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace chronoscan::depth {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;         ///< 1 (grey / range) or 3 (RGB)
  std::vector<float> data;  ///< width * height * channels, row-major, channels interleaved

  Image() = default;
  Image(int w, int h, int c, float fill = 0.0f)
      : width(w), height(h), channels(c), data(static_cast<std::size_t>(w) * h * c, fill) {}

  std::size_t pixels() const { return static_cast<std::size_t>(width) * height; }
  bool empty() const { return pixels() == 0; }
  std::size_t index(int x, int y) const { return static_cast<std::size_t>(y) * width + x; }
  float& at(int x, int y, int c = 0) { return data[index(x, y) * channels + c]; }
  float at(int x, int y, int c = 0) const { return data[index(x, y) * channels + c]; }

  /// Empty when consistent (data size matches, channels 1 or 3, sizes >= 0); else why not.
  std::string validate() const;
};

/// A one-channel range image of the given size, every pixel unknown (NaN).
inline Image unknown_range(int width, int height) {
  return Image(width, height, 1, std::numeric_limits<float>::quiet_NaN());
}

/// True for a usable range: finite and > 0 (NaN, infinities, 0 and negatives are unknown).
inline bool known_range(float r) { return std::isfinite(r) && r > 0; }

/// Luminance (ITU-R BT.601 weights) of an RGB image, or a copy of a grey one.
Image to_grey(const Image& image);

}  // namespace chronoscan::depth
