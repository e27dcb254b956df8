// The greedy interpolators the thesis compares against (sec. 5.3.1, Andreasson et al.):
// every unmeasured pixel gets a range from the measured nodes alone, never revisited.
#pragma once

#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

/// NR: the range of the nearest measured node in pixel distance (eq. 5.1); ties by the
/// lower pixel index. Measured pixels keep their range.
Image nearest_range(const MeasuredNodes& nodes, unsigned threads = 0);

struct NrcOptions {
  double sigma_d = 1.0;  ///< pixel-distance scale of eq. (5.2), in units of the mean node
                         ///< spacing sqrt(pixels / nodes) (the thesis's sigma_p)
  double sigma_c = 0.4;  ///< colour scale of eq. (5.2), in units of the image's colour
                         ///< standard deviation (the thesis's sigma_c), dimensionless; not
                         ///< the 0-255 grey levels of MrfOptions::sigma_c
};

/// NRC: the range of the measured node maximising eq. (5.2),
/// exp(-d^2 / sigma_d^2 - |C_j - C_i|^2 / sigma_c^2). Exact: candidates are searched outwards
/// until the distance term alone cannot beat the best found.
Image nearest_range_colour(const Image& image, const MeasuredNodes& nodes,
                           const NrcOptions& options, unsigned threads = 0);

}  // namespace chronoscan::depth
