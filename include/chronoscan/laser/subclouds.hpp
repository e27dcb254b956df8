// The moving-platform correction's input (thesis sec. 4.1.1, eq. 4.1): every return of a
// capture in the vehicle frame at its own time, grouped by mirror sweep (a 2D scan, for line
// extraction) and by half nod (a sub-cloud X_i: the points gathered while the nodder moves
// from one elevation extreme to the other, T_S = half the nod period).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/scan_lines.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

/// One mirror sweep's returns.
struct ScanSlice {
  std::uint32_t scan_id = 0;
  double t_s = 0;                        ///< time of the sweep's middle (point-time axis)
  std::vector<Vec2> points_2d;           ///< (r cos theta, r sin theta): scanner frame, beam order
  std::vector<std::size_t> beams;        ///< each point's beam number in its scan
  std::vector<std::size_t> point_index;  ///< each point's index in MotionInput::vehicle
};

/// A half nod: slices [first_slice, end_slice).
struct SubCloud {
  double t_begin_s = 0, t_end_s = 0;
  double t_mid_s = 0;  ///< (t_begin + t_end) / 2: the time its estimates are given at
  std::size_t first_slice = 0, end_slice = 0;
  bool rising = true;  ///< the elevation increases over it
  std::size_t points = 0;
};

struct SubCloudOptions {
  std::size_t min_points = 200;  ///< fewer: the half nod is left out (ends of the capture)
  double min_fraction = 0.5;     ///< so is one shorter than this x the median half nod
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct MotionInput {
  cloud::PointCloud vehicle;           ///< points in the vehicle frame, with times (and
                                       ///< viewpoints, scan_id/beam properties)
  std::vector<ScanSlice> slices;       ///< in time order
  std::vector<SubCloud> subclouds;     ///< in time order, not overlapping
  std::vector<double> nod_extremes_s;  ///< times of the elevation extremes found
  PointSummary summary;
};

/// Times (point-time axis) at which the nodder's elevation reaches an extreme, from the
/// encoder stream and the calibration's mechanics and encoder latency. Throws
/// std::invalid_argument if the calibration lacks timing or mechanics.
std::vector<double> nod_extremes(const RawLog& log, const LaserCalibration& calibration);

/// Points (generate_points in the vehicle frame, with per-point IDs), slices and half nods.
/// Throws std::invalid_argument for bad options or a calibration generate_points refuses;
/// a capture without a whole half nod gives no sub-clouds (not an error).
MotionInput prepare_motion_input(const RawLog& log, const LaserCalibration& calibration,
                                 const PointOptions& points = {},
                                 const SubCloudOptions& options = {});

/// The points of `sub` in the frame of T_world_vehicle(t_ref): q = T(t_ref)^-1 T(t_i) p_i for
/// each point i (in slice order), using `trajectory` for T (odometry before correction).
/// `out` is replaced; `slice_of` (optional) gets each point's slice index.
void subcloud_points(const MotionInput& input, const SubCloud& sub, const Trajectory& trajectory,
                     double t_ref_s, std::vector<Vec3>& out,
                     std::vector<std::size_t>* slice_of = nullptr);

}  // namespace chronoscan::laser
