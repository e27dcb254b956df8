// The mid-scan vertical stripe (thesis sec. 3.3.1-3.3.2): from each scan, the beam nearest
// straight ahead, as a time series of (range, encoder position) that both calibrations turn
// into (y, z) points in the nodder frame's Y-Z plane.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/raw_log.hpp"

namespace chronoscan::laser {

struct StripeOptions {
  double beam_deg = 90;        ///< the stripe's beam angle, degrees
  double tolerance_deg = 0.5;  ///< use a scan's nearest beam if within this of beam_deg
  double min_range_m = 0.3;    ///< drop closer returns
  double max_range_m = 31.9;   ///< drop farther ones (and kNoReturn)
};

struct StripeSample {
  std::size_t scan = 0;    ///< index into log.scans
  double scan_number = 0;  ///< scan_id - first scan's ID
  double range_m = 0;
  double theta_rad = 0;       ///< the beam's angle
  double sweep_fraction = 0;  ///< theta / 360 degrees: when in the revolution it was measured
};

std::vector<StripeSample> extract_stripe(const RawLog& log, const StripeOptions& options = {});

/// Elevations (degrees) of the encoder samples under `mechanics`.
std::vector<double> encoder_elevations_deg(const RawLog& log, const NodderMechanics& mechanics);

/// Elevation at fractional encoder index k (Catmull-Rom through the samples; clamped at
/// the ends). `elev` must not be empty (throws std::invalid_argument). Inline: point
/// generation calls it once per return.
inline double interpolate_elevation(const std::vector<double>& e, double k) {
  if (e.empty()) throw std::invalid_argument("interpolate_elevation: no samples");
  const long n = static_cast<long>(e.size());
  if (!(k > 0)) return e.front();
  if (k >= static_cast<double>(n - 1)) return e.back();
  const long i = static_cast<long>(k);
  const double f = k - static_cast<double>(i);
  const double p1 = e[static_cast<std::size_t>(i)];
  const double p2 = e[static_cast<std::size_t>(std::min(i + 1, n - 1))];
  // Missing neighbours at the ends are extrapolated linearly, so straight-line data stays
  // exact in the end segments too.
  const double p0 = i >= 1 ? e[static_cast<std::size_t>(i - 1)] : 2 * p1 - p2;
  const double p3 = i + 2 <= n - 1 ? e[static_cast<std::size_t>(i + 2)] : 2 * p2 - p1;
  // Catmull-Rom: the cubic through p1, p2 with tangents (p2 - p0) / 2 and (p3 - p1) / 2.
  return p1 +
         0.5 * f * (p2 - p0 + f * (2 * p0 - 5 * p1 + 4 * p2 - p3 + f * (3 * (p1 - p2) + p3 - p0)));
}

/// Turning points of the nod in the encoder stream: indices of local maxima and minima of
/// the (lightly smoothed) voltage, alternating, in order. Sub-sample extremum values by a
/// parabola through each one and its neighbours.
struct TurningPoints {
  std::vector<std::size_t> maxima, minima;
  std::vector<double> max_voltage, min_voltage;  ///< parabola peaks
  double period_samples = 0;                     ///< median maximum-to-maximum spacing
};
TurningPoints find_turning_points(const RawLog& log);

}  // namespace chronoscan::laser
