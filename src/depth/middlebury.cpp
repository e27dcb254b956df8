#include "chronoscan/depth/middlebury.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "chronoscan/common/text.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/depth/npy.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

namespace {

Image read_disparity(const MiddleburyOptions& a) {
  if (!common::ends_with_ci(a.disparity, ".png"))
    return npy_to_image(read_npy(a.disparity), a.disparity);
  Image d = read_png_samples(a.disparity);
  if (d.channels != 1)
    throw std::runtime_error(a.disparity + ": a disparity PNG must have one channel");
  for (auto& v : d.data)
    v = v == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(v * a.disp_scale);
  return d;
}

// N x N blocks: the image is averaged; the disparity is the block's mean where all of its
// pixels are known and agree to 1 px (a block across a depth edge would be a mixed pixel).
void downsample(int n, Image* image, Image* disp) {
  const int w = image->width / n, h = image->height / n;
  if (w < 2 || h < 2) throw std::invalid_argument("downsample leaves too small an image");
  Image im(w, h, image->channels), d(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < image->channels; ++c) {
        double s = 0;
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) s += image->at(n * x + i, n * y + j, c);
        im.at(x, y, c) = static_cast<float>(s / (n * n));
      }
      double s = 0, lo = INFINITY, hi = -INFINITY;
      bool all = true;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const double v = disp->at(n * x + i, n * y + j);
          all = all && std::isfinite(v);
          s += v, lo = std::min(lo, v), hi = std::max(hi, v);
        }
      d.at(x, y) = all && hi - lo <= 1.0 ? static_cast<float>(s / (n * n) / n)
                                         : std::numeric_limits<float>::quiet_NaN();
    }
  *image = std::move(im);
  *disp = std::move(d);
}

std::string size_of(const Image& i) {
  return std::to_string(i.width) + "x" + std::to_string(i.height);
}

}  // namespace

std::string MiddleburyOptions::validate() const {
  if (!(disp_scale > 0)) return "disp_scale must be > 0";
  if (downsample < 1) return "downsample must be >= 1";
  return {};
}

MiddleburyScene load_middlebury(MiddleburyOptions a) {
  if (auto m = a.validate(); !m.empty()) throw std::invalid_argument(m);
  Image disp = read_disparity(a);
  Image image = read_image(a.image);
  if (image.width != disp.width || image.height != disp.height)
    throw std::runtime_error(a.disparity + " is " + size_of(disp) + " but " + a.image + " is " +
                             size_of(image));
  if (std::isnan(a.cx)) a.cx = (image.width - 1) / 2.0;
  if (std::isnan(a.cy)) a.cy = (image.height - 1) / 2.0;
  if (a.downsample > 1) {
    const double n = a.downsample;
    downsample(a.downsample, &image, &disp);
    a.f /= n, a.doffs /= n;
    a.cx = (a.cx + 0.5) / n - 0.5, a.cy = (a.cy + 0.5) / n - 0.5;
  }
  const PinholeCamera cam{a.f, a.f, a.cx, a.cy};
  if (auto m = cam.validate(); !m.empty()) throw std::invalid_argument(m);
  Image depth = unknown_range(disp.width, disp.height), range = depth;
  std::size_t known = 0;
  for (int y = 0; y < disp.height; ++y)
    for (int x = 0; x < disp.width; ++x) {
      const double d = disp.at(x, y);
      if (!std::isfinite(d) || d + a.doffs <= 0) continue;
      const double z = a.f * a.baseline / (d + a.doffs);
      depth.at(x, y) = static_cast<float>(z);
      range.at(x, y) = static_cast<float>(cam.range_from_depth(x, y, z));
      ++known;
    }
  MiddleburyScene m;
  m.options = a;
  m.camera = cam;
  m.image = std::move(image);
  m.depth = std::move(depth);
  m.range = std::move(range);
  m.known = known;
  return m;
}

}  // namespace chronoscan::depth
