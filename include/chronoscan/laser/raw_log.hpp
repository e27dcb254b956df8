// The raw log of a nodding laser: the two streams exactly as they reach the host (thesis
// sec. 3.2.1, 3.3.2) -- laser scans from the scanner's serial link and nodder-encoder samples
// from the data-acquisition card -- each stamped with the host's arrival time, and nothing
// else. The pairing of scans with encoder samples is *not* in the log: recovering it is the
// temporal calibration's job (timing_calibration.hpp).
//
// On disk (docs/laser-formats.md, "Raw log"): a little-endian binary file, a header record and then
// one record per scan or encoder sample in arrival order, each framed by a type, a length
// and a CRC-32. A logger appends records as they arrive, so a crash or power cut can only
// cut the last record short; the reader keeps every complete record before it and reports
// the truncated tail (RawLogReadStats::truncated_tail_bytes). Anything else that is wrong --
// bad magic, unknown version, a CRC mismatch, an impossible length or field value, a scan ID
// that does not increase, a host time that goes backwards within a stream -- is an error
// (RawLogError) naming the file, the record number and its byte offset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::laser {

class RawLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The scanner's angular mode (LMS200 "180 degrees"): 181 beams at 1 degree, or the 0.25
/// degree mode in which four successive scans are offset by 0, 0.25, 0.5 and 0.75 degrees
/// (interleave 0..3) and together cover the fan at 0.25 degrees.
enum class AngularMode : std::uint8_t { kOneDegree = 1, kQuarterInterleaved = 4 };

/// Range value meaning "no return" (nothing within the maximum range, or dazzled).
inline constexpr std::uint16_t kNoReturn = 0;

/// One scan as received: one mirror sweep through 180 degrees.
struct ScanRecord {
  std::uint32_t scan_id = 0;      ///< the scanner's counter, +1 per mirror revolution (lost
                                  ///< scans leave gaps; it does not wrap within a log)
  std::int64_t host_time_ns = 0;  ///< host clock when the scan's last byte arrived
  AngularMode mode = AngularMode::kOneDegree;
  std::uint8_t interleave = 0;        ///< 0 in kOneDegree; 0..3 in kQuarterInterleaved
  std::uint8_t range_unit_mm = 1;     ///< 1 (mm) or 10 (cm)
  std::vector<std::uint16_t> ranges;  ///< beam i at start_angle_deg() + i degrees, in
                                      ///< range units; kNoReturn = no return

  /// Angle of beam 0 in the scanner frame: interleave * 0.25 degrees.
  double start_angle_deg() const { return 0.25 * interleave; }
  /// Range of beam i in metres (0 for kNoReturn).
  double range_m(std::size_t i) const { return 0.001 * range_unit_mm * ranges[i]; }
};

/// Beams in a scan of this mode and interleave: 181 (0..180 degrees) for interleave 0,
/// 180 otherwise (the offset scans end before 180 degrees).
std::size_t expected_beam_count(AngularMode mode, std::uint8_t interleave);

/// One nodder-encoder sample, taken when the scanner's sync pulse marks the start of a
/// mirror sweep (sec. 3.2.1). Samples carry no ID; they are never lost.
struct EncoderSample {
  std::int64_t host_time_ns = 0;  ///< host clock when the sample reached the host
  double voltage = 0;             ///< encoder output, volts
};

/// What the logger knew about the sensor when it started (docs/laser.md, "Frames").
struct SensorHeader {
  double mirror_hz = 75;  ///< nominal mirror revolutions per second (one scan each)
  AngularMode mode = AngularMode::kOneDegree;
  double max_range_m = 32;  ///< the scanner's maximum range
  /// T_vehicle_nodder: the nod axis frame in the vehicle frame, as installed.
  double mount_xyz_m[3] = {0, 0, 0};    ///< translation, metres
  double mount_rpy_deg[3] = {0, 0, 0};  ///< roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))
  std::string description;              ///< free text (at most 65535 bytes)
};

struct RawLog {
  SensorHeader header;
  std::vector<ScanRecord> scans;       ///< in arrival order (scan IDs increasing)
  std::vector<EncoderSample> encoder;  ///< in arrival order
};

/// The current (and only) version of the on-disk format.
inline constexpr std::uint32_t kRawLogVersion = 1;

struct RawLogReadStats {
  std::size_t records = 0;               ///< complete records read (header excluded)
  std::size_t truncated_tail_bytes = 0;  ///< bytes of a final record cut short (0 = clean end)
  std::size_t dropped_scans = 0;         ///< scan IDs missing between the first and the last
};

/// Empty if `log` can be written (every scan's mode, interleave, unit and beam count are
/// consistent, scan IDs increase, host times do not go backwards within a stream, voltages
/// are finite); otherwise a message naming the first problem.
std::string validate(const RawLog& log);

/// Parses a whole log from memory. `source_name` starts every error message. A final record
/// cut short is skipped and counted in stats (a crash mid-write), unless `strict`.
RawLog parse_raw_log(std::string_view bytes, std::string_view source_name,
                     RawLogReadStats* stats = nullptr, bool strict = false);
RawLog read_raw_log(const std::string& path, RawLogReadStats* stats = nullptr, bool strict = false);

/// The bytes of `log` (records interleaved by host time, encoder first on ties). Throws
/// std::invalid_argument if validate(log) is not empty.
std::string encode_raw_log(const RawLog& log);

/// Appends records to a log file as they arrive, as a logger on the robot does. Every
/// record is framed and check-summed on its own, so the file is readable (up to the last
/// complete record) at any moment, even if the process dies mid-write. flush() pushes
/// buffered records to the kernel; close() also fsync()s.
class RawLogWriter {
 public:
  /// Creates `path` (truncating an existing file) and writes the header. Throws
  /// RawLogError naming the path and the OS error.
  RawLogWriter(const std::string& path, const SensorHeader& header);
  ~RawLogWriter();  ///< closes (errors on this path are swallowed; call close() to see them)
  RawLogWriter(const RawLogWriter&) = delete;
  RawLogWriter& operator=(const RawLogWriter&) = delete;

  /// Throws std::invalid_argument for an inconsistent record or one that breaks the
  /// ordering rules of validate(); RawLogError on an I/O error.
  void append(const ScanRecord& scan);
  void append(const EncoderSample& sample);
  void flush();
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The scan-ID gaps of a log: how many scans the scanner produced that never arrived.
std::size_t count_dropped_scans(const RawLog& log);

/// A 64-bit FNV-1a hash of the log's first 16 scans (IDs, host times, ranges) and first 16
/// encoder samples: which capture a calibration was made on. Never 0.
std::uint64_t capture_fingerprint(const RawLog& log);

}  // namespace chronoscan::laser
