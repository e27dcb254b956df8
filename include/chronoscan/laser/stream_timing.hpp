// The time axes of the two streams. Both streams tick once per mirror revolution, so host
// arrival time against sample number is a line plus non-negative jitter; its lower envelope
// (the line under every sample, as in TICSync's bounds, ch. 6) removes the jitter and leaves
// each stream's fixed latency. Scans are numbered by scan ID (gaps for lost scans), encoder
// samples by their position in the log.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "chronoscan/laser/raw_log.hpp"

namespace chronoscan::laser {

/// host_time(n) ~ intercept_s + n * period_s; every sample lies on or above the line.
struct StreamAxis {
  double intercept_s = 0;    ///< s, host time of sample n = 0 without jitter
  double period_s = 0;       ///< s per sample
  double jitter_mean_s = 0;  ///< mean height of the samples above the line
  double jitter_max_s = 0;
  std::size_t samples = 0;
  double at(double n) const { return intercept_s + n * period_s; }
};

/// The lower envelope of (n_i, t_i): the line under every point minimising the summed
/// gaps (an LP solved exactly on the lower convex hull). Needs >= 2 points with distinct n,
/// n strictly increasing; throws std::invalid_argument otherwise.
StreamAxis fit_lower_envelope(const std::vector<double>& n, const std::vector<double>& t_s);

/// Encoder samples numbered 0, 1, ...
StreamAxis encoder_axis(const RawLog& log);
/// Scans numbered by scan_id - scans.front().scan_id.
StreamAxis scan_axis(const RawLog& log);

}  // namespace chronoscan::laser
