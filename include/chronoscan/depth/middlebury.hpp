// Middlebury stereo ground truth as range (the data of thesis sec. 5.8's evaluation):
// disparity d (pixels) to depth Z = f B / (d + doffs), and range = Z |K^-1 (u, v, 1)|.
#pragma once

#include <cstddef>
#include <string>

#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

/// Defaults: Motorcycle (2014) at the quarter size skimage ships. Disparity from .npy/.npz
/// (+inf or NaN = unknown) or from a PNG (value * disp_scale, 0 = unknown; the 2006 sets).
struct MiddleburyOptions {
  std::string disparity;       ///< .npy, .npz or .png
  std::string image;           ///< the left image
  std::string out;             ///< output directory (for the CLI's `depth middlebury`)
  double f = 994.978;          ///< focal length, pixels
  double baseline = 0.193001;  ///< metres
  double doffs = 31.086;       ///< disparity offset, pixels
  double cx = 311.193;         ///< principal point, pixels (NaN = the image centre)
  double cy = 254.877;         ///< pixels (NaN = the image centre)
  double disp_scale = 1;       ///< PNG disparity: pixels per stored unit
  int downsample = 1;          ///< N x N blocks (the disparity only where a block agrees to 1 px)

  /// Empty when usable; otherwise a message naming the first bad field.
  std::string validate() const;
};

struct MiddleburyScene {
  MiddleburyOptions options;  ///< as used (cx, cy, f, doffs after downsampling)
  PinholeCamera camera;
  Image image, depth, range;
  std::size_t known = 0;  ///< pixels with ground truth
};

/// Reads and converts. Throws std::invalid_argument for invalid options, std::runtime_error
/// naming the file for bad or mismatched inputs.
MiddleburyScene load_middlebury(MiddleburyOptions options);

}  // namespace chronoscan::depth
