// Temporal calibration (thesis sec. 3.3.2, eqs. 3.1-3.2, Algorithm 1): which encoder sample
// belongs to which scan, from a stationary capture in any static scene. For each trial pairing
// the mid-beam stripe traces a closed curve per nod; its signed enclosed area is zero only
// when the upward and downward sweeps coincide, i.e. at the right pairing.
//
// Beyond the thesis: a continuous offset. On the two streams' jitter-free time axes
// (stream_timing.hpp) the elevation of each mid-beam return is interpolated from the encoder
// stream at the scan's time minus a continuous trial tau. Around the discrete minimum, tau is
// refined by making the upward and downward strokes of the stripe coincide: each return's
// distance to the polylines of the neighbouring opposite strokes, summed (truncated
// quadratic), is minimised by golden-section search. The signed area's root is reported too,
// but it is biased: where the stripe turns a corner (floor to wall), the chords between
// samples cut it, and when the two strokes run at different speeds (a quick return) they cut
// it by different amounts, which leaves an area that no timing removes (docs/laser.md).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/stripe.hpp"

namespace chronoscan::laser {

struct TimingCalibrationOptions {
  double max_offset_s = 0.06;  ///< |laser - encoder latency| bound: which pairings to try
  NodderMechanics mechanics;   ///< nominal is enough (the area's zero does not depend on it)
  StripeOptions stripe;
  int min_nod_periods = 2;  ///< fewer complete nods in the capture is an error
  bool refine = true;       ///< find the continuous offset
  double refine_tolerance_s = 1e-6;
  double consistency_cap_m = 0.1;  ///< distances beyond this count as this (outliers)

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// One point of the area-vs-offset curve (thesis fig. 3.6).
struct AreaSample {
  int pairing_offset_scans = 0;
  double offset_s = 0;  ///< the latency difference this pairing implies, s
  double signed_area_m2 = 0;
  std::size_t points = 0;  ///< stripe points on the closed curve
};

struct TimingCalibrationResult {
  bool ok = false;
  std::string message;           ///< why not, when !ok
  int pairing_offset_scans = 0;  ///< encoder index of the log's first scan
  std::uint32_t first_scan_id = 0;
  std::uint64_t capture_fingerprint = 0;        ///< capture_fingerprint(log)
  double offset_s = 0;                          ///< continuous (stroke consistency), s
  double offset_area_root_s = 0;                ///< continuous (root of the signed area), s
  double consistency_rms_m = 0;                 ///< stroke-to-stroke RMS distance at offset_s
  double offset_timestamps_s = 0;               ///< from the time axes with the chosen pairing, s
  double best_area_m2 = 0, second_area_m2 = 0;  ///< |area| of the best and runner-up pairing
  std::vector<AreaSample> curve;                ///< every trial pairing, by increasing offset
  std::vector<AreaSample> fine_curve;           ///< continuous offsets around the minimum
  std::vector<std::pair<double, double>> consistency_curve;     ///< (tau s, RMS distance m)
  std::size_t nod_periods = 0;                                  ///< complete nods used
  std::size_t window_first_sample = 0, window_last_sample = 0;  ///< encoder indices
  StreamAxis encoder, laser;
  int root_iterations = 0;
  int golden_iterations = 0;
};

/// The calibration file's timing part from a successful result; the encoder latency cannot
/// be seen in the data (only the difference of the two streams' latencies can) and is given.
TimingCalibration timing_calibration(const TimingCalibrationResult& r,
                                     double encoder_latency_s = 0);

TimingCalibrationResult calibrate_timing(const RawLog& log,
                                         const TimingCalibrationOptions& options = {});

/// The baseline the thesis rejects (sec. 3.3.2, "the obvious course of action"): each scan
/// paired with the encoder sample that arrived nearest in time, summarised as the most
/// common pairing offset (the median). Needs at least one scan and one encoder sample;
/// throws std::invalid_argument otherwise.
int nearest_timestamp_pairing(const RawLog& log);

/// Algorithm 1: the signed area of the piecewise-linear curve through (y_i, z_i) between
/// the curve and the z axis, sum (z_i - z_{i-1}) (y_i + y_{i-1}) / 2.
double signed_curve_area(const std::vector<double>& y, const std::vector<double>& z);

}  // namespace chronoscan::laser
