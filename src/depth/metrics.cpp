#include "chronoscan/depth/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace chronoscan::depth {

RangeErrors range_errors(const Image& estimate, const Image& truth) {
  if (estimate.width != truth.width || estimate.height != truth.height || estimate.channels != 1 ||
      truth.channels != 1)
    throw std::invalid_argument("range_errors: images must be one channel and the same size");
  RangeErrors e;
  std::vector<double> err;
  err.reserve(truth.pixels());
  for (std::size_t i = 0; i < truth.pixels(); ++i) {
    if (!known_range(truth.data[i])) continue;
    double est = estimate.data[i];
    if (!std::isfinite(est)) {
      ++e.missing;
      est = 0;
    }
    err.push_back(est - static_cast<double>(truth.data[i]));
  }
  e.pixels = err.size();
  if (err.empty()) return e;
  double s = 0, s2 = 0;
  for (double d : err) {
    s += d;
    s2 += d * d;
  }
  const double n = static_cast<double>(err.size());
  e.mean = s / n;
  e.mse = s2 / n;
  e.rmse = std::sqrt(e.mse);
  e.variance = std::max(0.0, e.mse - e.mean * e.mean);
  for (double& d : err) d = std::abs(d);
  auto mid = err.begin() + static_cast<std::ptrdiff_t>(err.size() / 2);
  std::nth_element(err.begin(), mid, err.end());
  if (err.size() % 2 == 1) {
    e.median_abs = *mid;
  } else {
    const double hi = *mid;
    const double lo = *std::max_element(err.begin(), mid);
    e.median_abs = 0.5 * (lo + hi);
  }
  return e;
}

}  // namespace chronoscan::depth
