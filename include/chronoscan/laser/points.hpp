// Point generation (thesis sec. 3.3.3): every return of a log as a 3D point. Scans are paired
// with encoder samples by scan ID and the calibrated pairing; the elevation is interpolated
// across each mirror sweep per beam (Catmull-Rom through the encoder samples, at the beam's
// fraction of the revolution), then the point goes to the vehicle frame and, with a
// trajectory, to the world frame at the beam's time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

struct PointOptions {
  double min_range_m = 0.1;   ///< drop closer returns
  double max_range_m = 31.9;  ///< drop farther ones (and kNoReturn)
  double time_shift_s = 0;    ///< extra shift of the elevation lookup (experiments: what a
                              ///< timing error of this size does); + = later elevations
  bool cubic = true;          ///< Catmull-Rom across the sweep (else linear)
  bool per_point_ids = true;  ///< add "scan_id" and "beam" extra properties
  int threads = 0;            ///< 0 = all cores
};

struct PointSummary {
  std::size_t scans_used = 0;
  std::size_t scans_unpaired = 0;   ///< no encoder samples around them (ends of the capture)
  std::size_t returns_dropped = 0;  ///< kNoReturn or out of range
  std::size_t points = 0;
};

/// The cloud has points, viewpoints (the nod axis at each beam's time, same frame) and times
/// (host clock on the encoder's jitter-free axis, minus the calibration's encoder latency).
/// Throws std::invalid_argument if calibration lacks timing or mechanics, or if its timing
/// part was made on another capture (first scan ID or, when recorded, the capture
/// fingerprint differs).
cloud::PointCloud generate_points(const RawLog& log, const LaserCalibration& calibration,
                                  const PointOptions& options = {},
                                  const Trajectory* trajectory = nullptr,
                                  PointSummary* summary = nullptr);

/// The same into `out`, reusing its buffers: a pipeline that turns log after log into clouds
/// allocates (and page-faults) once. `out`'s previous contents are replaced.
void generate_points_into(const RawLog& log, const LaserCalibration& calibration,
                          const PointOptions& options, const Trajectory* trajectory,
                          PointSummary* summary, cloud::PointCloud& out);

}  // namespace chronoscan::laser
