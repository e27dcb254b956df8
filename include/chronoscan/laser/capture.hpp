// Capture directories of the nodding laser (docs/laser-formats.md): what `laser simulate` is
// asked for (CaptureSpec, in user terms, its defaults written once here), the directory it
// writes (raw log + truth), reading a log back, and the JSON reports of the calibrations.
// JSON is handed out as text, so that this header needs no JSON library.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "chronoscan/common/log.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::laser {

/// A simulated capture as `laser simulate` is asked for it; simulation_options() makes it
/// concrete (loads the scene and trajectory, draws what is left NaN from the seed).
struct CaptureSpec {
  std::string scene = "room";      ///< built-in name (room, street) or scene file
  double seconds = 10;             ///< length of the capture, s
  double timing_offset_s = 0.027;  ///< laser latency minus encoder latency, s
  std::uint64_t seed = 1;
  std::string mode = "0.25";        ///< angular mode: "1" (or "1.0") or "0.25"
  double range_sigma_m = 0.015;     ///< range noise, m
  double laser_jitter_s = 0.003;    ///< mean of the laser stream's exponential jitter, s
  double encoder_jitter_s = 0.002;  ///< mean of the encoder stream's exponential jitter, s
  double encoder_lead_s = 0.05;     ///< the encoder stream starts this much earlier, s
  double drop_probability = 0.002;  ///< chance that a scan is lost
  double gamma_min_deg = NAN;       ///< true lower nod limit, deg; NaN = nominal perturbed
  double gamma_max_deg = NAN;       ///< true upper nod limit, deg; NaN = nominal perturbed
  bool nominal_mechanics = false;   ///< NaN limits = the nominal -26/+44 deg, unperturbed
  std::string trajectory;           ///< T_world_vehicle CSV; empty = none
  double speed_mps = 0;             ///< straight-line motion when no trajectory file, m/s
  double mount_height_m = 0.6;      ///< nod axis above the vehicle origin, m
  double nod_phase = NAN;           ///< NaN = drawn from the seed
  double nod_period_s = NAN;        ///< s; NaN = 1.2 s +- 2 %, drawn from the seed (a free motor)

  /// Empty if usable; else a message naming the first bad field (`mode`). The simulation's
  /// own fields are checked by SimulationOptions::validate().
  std::string validate() const;
};

/// Throws std::invalid_argument for an invalid spec or simulation option (naming the field),
/// std::runtime_error for a scene or trajectory file that cannot be read.
SimulationOptions simulation_options(const CaptureSpec& spec);

/// truth.json of a capture (JSON text, no trailing newline).
std::string truth_json(const SimulatedCapture& capture, const SimulationOptions& options,
                       const CaptureSpec& spec);
/// DIR/raw.cslog, truth.json, truth_points.ply, truth_poses.csv, scene.txt, all or nothing.
/// Throws std::runtime_error naming `dir` on failure.
void write_capture(const std::string& dir, const SimulatedCapture& capture,
                   const SimulationOptions& options, const CaptureSpec& spec);

/// DIR/raw.cslog for a directory, else the path itself.
std::string log_path(const std::string& input);
/// Reads a raw log (RawLogError names the file and record); a truncated tail is noted on
/// `log`; a log without scans or with fewer than 2 encoder samples throws std::runtime_error.
RawLog load_log(const std::string& path, RawLogReadStats* stats, common::LogSink* log);

/// `laser info`: the log's streams, losses, nods and jitter, as JSON text and as the table.
struct LogInfo {
  std::string json;  ///< one JSON object (2-space indent, no trailing newline)
  std::string text;  ///< the report, newline-terminated lines
};
LogInfo describe_log(const std::string& path, const RawLog& log, const RawLogReadStats& stats);

/// The temporal calibration's diagnostics and area curve (2-space JSON text + newline).
std::string timing_report_json(const TimingCalibrationResult& r, double seconds,
                               const std::string& log_path);
/// The area curve as CSV (kind,pairing_offset_scans,offset_s,signed_area_m2,points).
std::string area_curve_csv(const TimingCalibrationResult& r);
/// The mechanical calibration's diagnostics and cost curve (2-space JSON text + newline).
std::string mechanics_report_json(const MechanicalCalibrationResult& r, double seconds);

/// A wall or floor region "Y_MIN,Y_MAX,Z_MIN,Z_MAX" (metres, min < max); throws
/// std::invalid_argument naming `what`.
StripeRegion parse_stripe_region(const std::string& text, const std::string& what);
/// Applies a regions file {"wall": [y0,y1,z0,z1], "floor": [...]} (the GUI step's output) to
/// `o.wall` / `o.floor`; throws std::runtime_error naming the file and key.
void read_stripe_regions(const std::string& path, MechanicalCalibrationOptions& o);

}  // namespace chronoscan::laser
