// The error statistics of thesis sec. 5.8 (Tables 5.1-5.3), over the pixels whose truth is
// known (known_range) and, unless stated, excluding nothing else.
#pragma once

#include <cstddef>

#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

struct RangeErrors {
  std::size_t pixels = 0;   ///< scored: truth known
  std::size_t missing = 0;  ///< scored pixels whose estimate is not finite (counted as
                            ///< errors of the truth itself, i.e. estimate 0)
  double mse = 0;           ///< mean squared error, m^2
  double rmse = 0;          ///< sqrt(mse), m
  double median_abs = 0;    ///< median |error|, m
  double variance = 0;      ///< variance of the signed error, m^2
  double mean = 0;          ///< mean signed error (estimate - truth), m
};

/// Throws std::invalid_argument when the sizes differ or either is not one channel.
RangeErrors range_errors(const Image& estimate, const Image& truth);

}  // namespace chronoscan::depth
