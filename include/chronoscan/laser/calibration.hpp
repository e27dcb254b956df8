// The laser calibration file: one JSON document that `chronoscan laser calibrate-timing`,
// `calibrate-mechanics` and later stages (cloud, demo, the camera calibration) read and
// write. Format: docs/laser-formats.md, "Calibration file". The timing part belongs to one capture
// (the pairing is found at start-up, sec. 3.3.2) and records which capture it was made on;
// the mechanical part belongs to the hardware and carries over between captures.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::laser {

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TimingCalibration {
  int pairing_offset_scans = 0;           ///< encoder index paired with the capture's first scan
  std::uint32_t first_scan_id = 0;        ///< that scan's ID (identifies the capture)
  double offset_s = 0;                    ///< continuous laser-minus-encoder latency, s
  double offset_timestamps_s = 0;         ///< the same from the lower-envelope time axes alone
  double encoder_latency_s = 0;           ///< assumed encoder latency (for trajectory lookups), s
  std::uint64_t capture_fingerprint = 0;  ///< capture_fingerprint() of that capture (0 = not
                                          ///< recorded); JSON: 16 hex digits
};

struct LaserCalibration {
  std::optional<TimingCalibration> timing;
  std::optional<NodderMechanics> mechanics;
  std::optional<Isometry3> T_vehicle_nodder;  ///< overrides the log header's mount
};

inline constexpr int kCalibrationVersion = 1;

/// Errors (CalibrationError) name `source_name` and the offending key.
LaserCalibration parse_calibration_json(std::string_view text, std::string_view source_name);
LaserCalibration read_calibration(const std::string& path);
/// Pretty-printed JSON with "format": "chronoscan-laser-calibration", "version": 1.
std::string format_calibration_json(const LaserCalibration& calibration);
void write_calibration(const std::string& path, const LaserCalibration& calibration);

}  // namespace chronoscan::laser
