// Logs of a plain 2D scanner (no nodder), e.g. the real SICK scans that Debian's
// mrpt-common ships as MRPT rawlogs, converted by data/mrpt_scans (which reads them with
// MRPT's own library). CSV format (docs/laser-formats.md, "2D scan files"):
//   # comment lines
//   t,angle_min,angle_step,n,r0,...,r(n-1)
// seconds, radians, radians, beam count, metres (0 or a negative value = no return), one
// scan per line, t non-decreasing. Beam i points at angle_min + i angle_step in the
// scanner's frame (x ahead at angle 0 for MRPT's scanners).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/scan_lines.hpp"

namespace chronoscan::laser {

class ScanLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Scan2D {
  double t_s = 0;
  double angle_min_rad = 0;
  double angle_step_rad = 0;
  std::vector<float> ranges_m;  ///< <= 0 = no return
};

struct ScanLog2D {
  std::vector<Scan2D> scans;
};

/// The scan's returns as 2D points in beam order (no-returns and ranges above max_range_m
/// dropped), and each point's beam number in `beams` if given.
std::vector<Vec2> scan_points(const Scan2D& scan, double max_range_m = 80,
                              std::vector<std::size_t>* beams = nullptr);

/// Errors (ScanLogError) name `source_name` and the line.
ScanLog2D parse_scan_log_csv(std::string_view text, std::string_view source_name);
ScanLog2D read_scan_log_csv(const std::string& path);
std::string format_scan_log_csv(const ScanLog2D& log);

/// `chronoscan laser lines`: line extraction over a whole log, for the real-scan figures.
struct LineExtractionStats {
  std::size_t scans = 0;
  std::size_t points = 0;  ///< returns in range over all scans
  std::size_t lines = 0;
  double lines_per_scan_mean = 0;
  double lines_per_scan_p50 = 0, lines_per_scan_p95 = 0;
  double inlier_fraction = 0;                     ///< points that are inliers of some line
  double residual_rms_m = 0;                      ///< RMS perpendicular residual over all inliers
  double residual_p50_m = 0, residual_p95_m = 0;  ///< of |residual| over all inliers
  double line_length_p50_m = 0;
  double seconds = 0;  ///< wall time of the extraction alone
  double microseconds_per_scan = 0;
};

LineExtractionStats evaluate_line_extraction(const ScanLog2D& log, const LineOptions& options,
                                             double max_range_m = 80);
/// The stats as a JSON object (2-space indent, no trailing newline).
std::string line_stats_json(const LineExtractionStats& stats);

}  // namespace chronoscan::laser
