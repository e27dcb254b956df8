// Image edges for the laser sensor model (thesis sec. 5.6.1): a Canny detector (Gaussian
// smoothing, Sobel gradient, non-maximum suppression, hysteresis) and the exact Euclidean
// distance from every pixel to the nearest edge pixel (Felzenszwalb and Huttenlocher's
// separable squared-distance transform).
#pragma once

#include <cstdint>
#include <vector>

#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

struct EdgeOptions {
  double blur_sigma = 1.0;  ///< Gaussian smoothing before the gradient, pixels (0 = none)
  double low = 0.1;         ///< hysteresis low threshold, fraction of the largest magnitude
  double high = 0.25;       ///< hysteresis high threshold, fraction of the largest magnitude
};

/// Edge map (1 = edge) of the image's luminance; all 0 for a constant image.
std::vector<std::uint8_t> detect_edges(const Image& image, const EdgeOptions& options = {});

/// Distance in pixels from each pixel to the nearest pixel with edges[i] != 0; +infinity
/// everywhere when there is none.
std::vector<float> distance_to_edges(const std::vector<std::uint8_t>& edges, int width, int height);

}  // namespace chronoscan::depth
