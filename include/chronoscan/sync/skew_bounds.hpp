// The error model of sec. 7.5 as a table: the minimum detectable skew error of each window
// (Table 8.1, Eq. 7.59) beside MaxSep's bound (Eq. 7.52), and optionally the samples needed
// for a skew target (Eqs. 7.60, 7.61). What `chronoscan sync bounds` prints.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

struct SkewBoundsOptions {
  WeibullParams delay{2.52, 350e-6, 0};  ///< one-way excess delay, s (Table 8.1's LAN)
  double rate_hz = 5;                    ///< exchanges per second
  double confidence = 0.95;              ///< in (0, 1)
  std::vector<double> windows_s{4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048};  ///< s
  double target_skew_ppb = 0;  ///< > 0: also the samples needed for this skew error, PPB

  /// "" or a message naming the first bad field (a window of fewer than 2 samples too).
  std::string validate() const;
};

struct SkewBoundsRow {
  double window_s = 0;
  std::size_t samples = 0;
  double min_detectable_skew = 0;  ///< dimensionless (1e-6 = 1 PPM), Eq. (7.59)
  double skew_bound_752 = 0;       ///< dimensionless, Eq. (7.52)
};

struct RequiredSamples {
  double maxsep = 0, moon = 0;  ///< samples (rounded up), Eqs. (7.60), (7.61)
};

struct SkewBoundsTable {
  std::vector<SkewBoundsRow> rows;
  std::optional<RequiredSamples> required;  ///< when target_skew_ppb > 0
};

/// Throws std::invalid_argument naming the field for invalid options.
SkewBoundsTable skew_bounds_table(const SkewBoundsOptions& options);

}  // namespace chronoscan::sync
