// The thesis's synthetic scenes (Fig. 5.4), regenerated: an image, the true range of every
// pixel and a sparse set of "laser" measurements on it, under the affine model (range =
// the value at the pixel, as the thesis's Figs. 5.7-5.14) or a pinhole camera.
#pragma once

#include <cstdint>

#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

struct SyntheticScene {
  Image image;          ///< RGB, 0-255: one flat colour per surface
  Image truth;          ///< range, metres, every pixel
  MeasuredNodes nodes;  ///< noise-free measurements of the truth
  bool has_camera = false;
  PinholeCamera camera;  ///< when has_camera: the truth is ranges along its rays
};

struct SyntheticOptions {
  int width = 60, height = 40;  ///< pixels
  int stripe_spacing = 8;       ///< laser stripes every this many rows, pixels
  int stripe_step = 4;          ///< a measurement every this many columns along a stripe
  bool projective = false;      ///< render through a pinhole camera (fx = fy = width)
};

/// Three Planes: a fronto-parallel plane on the left, an inclined plane in the middle whose
/// range grows linearly across it, and a nearer fronto-parallel plane on the right; each a
/// different colour; laser stripes across all three.
SyntheticScene three_planes(const SyntheticOptions& options = {});

/// Dome: a spherical cap rising from a flat base, the cap and the base each one colour.
SyntheticScene dome(const SyntheticOptions& options = {});

}  // namespace chronoscan::depth
