// Point error against a simulation's truth, and what the thesis predicts for a timing error
// (sec. 3.2.1: zeta ~ r sin(tau d gamma / dt)). For `chronoscan laser evaluate`, the demo and
// the tests.
#pragma once

#include <cstddef>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {

struct ErrorBand {
  double min_range_m = 5;  ///< of the true range
  double max_range_m = 10;
  bool skip_mixed = true;  ///< leave out mixed returns (no single true surface)
};

struct PointErrorStats {
  std::size_t points = 0;           ///< matched points in the band
  std::size_t unmatched = 0;        ///< cloud points with no truth entry (scan_id, beam)
  double rms_m = 0;                 ///< RMS distance to the noise-free point
  double range_noise_rms_m = 0;     ///< RMS of (logged range - true range): range noise alone
  double predicted_rms_m = 0;       ///< RMS of the thesis's r sin(|tau| rate) for the timing error
  double predicted_axis_rms_m = 0;  ///< the same with r sin(theta), the distance from the nod
                                    ///< axis, for r (exact for a pure elevation error)
  double max_m = 0;
};

/// Matches the cloud's points to the truth by their "scan_id" and "beam" extra properties
/// (generate_points with per_point_ids) and measures the error in the band.
/// `timing_error_s` and `nodder` give the thesis's prediction (0 = none). Throws
/// std::invalid_argument if the cloud lacks the two properties.
PointErrorStats point_errors(const cloud::PointCloud& cloud, const SimulatedCapture& capture,
                             const ErrorBand& band = {}, double timing_error_s = 0,
                             const NodderMotion* nodder = nullptr);

}  // namespace chronoscan::laser
