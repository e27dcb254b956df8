// Planes from the lines of successive 2D scans (thesis sec. 4.1.1, fig. 4.3, eq. 4.2): lines
// are fitted in each scan of a sub-cloud, lifted to 3D, and clustered over successive scans
// into planes; each plane gets a normal, an offset, a centroid and an area estimate.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/scan_lines.hpp"
#include "chronoscan/laser/subclouds.hpp"

namespace chronoscan::laser {

/// A scan line in 3D (total least squares through its inliers' 3D points).
struct Line3 {
  Vec3 centroid{0, 0, 0};
  Vec3 direction{1, 0, 0};  ///< unit
  Vec3 start{0, 0, 0}, end{0, 0, 0};
  std::size_t slice = 0;            ///< index into MotionInput::slices
  std::vector<std::size_t> points;  ///< indices into the sub-cloud's point vector
  double rms_m = 0;
  Vec3 viewpoint{0, 0, 0};  ///< the sensor (nod axis origin) during its scan, same frame
};

/// A plane n.p = d through the points of its lines.
struct ScanPlane {
  Vec3 normal{0, 0, 1};  ///< unit, towards the sensor (the side of its lines' mean
                         ///< viewpoint; the origin for lines without one)
  double offset_m = 0;   ///< d
  Vec3 centroid{0, 0, 0};
  double area_m2 = 0;  ///< 12 sqrt(l1 l2) from the in-plane scatter (a uniform rectangle's area)
  double rms_m = 0;    ///< RMS distance of its points to it
  std::size_t points = 0, lines = 0;
  std::vector<std::size_t> line_index;  ///< its lines, into the input
};

struct PlaneOptions {
  double distance_m = 0.08;        ///< a line joins a plane if its points lie within this of it
  double max_line_angle_deg = 6;   ///< and its direction within this of the plane
  std::size_t max_slice_gap = 6;   ///< a plane not extended for this many slices is closed
  double max_seed_gap_m = 0.8;     ///< two lines (of different scans) start a plane only if
                                   ///< they come this close (any two parallel lines are
                                   ///< coplanar; nearness tells a wall's next line from
                                   ///< another surface's in the next scan)
  double min_scan_angle_deg = 15;  ///< a line cannot join a plane within this of its own
                                   ///< scan's fan plane (through its viewpoint): lines of
                                   ///< different surfaces in nearly one fan, at the nod's
                                   ///< extremes, span such planes; vertical surfaces meet
                                   ///< a fan of +-44 degrees at >= 46 degrees
  std::size_t min_lines = 3;       ///< a plane needs at least this many lines
  std::size_t min_points = 15;     ///< and this many points
  double min_area_m2 = 0.3;
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// The lines of slices [sub.first_slice, sub.end_slice), lifted onto `points` (the
/// sub-cloud's points as subcloud_points() gives them, with `slice_of`), each refitted in 3D
/// (dropped if worse than its 2D inlier band) and with its scan's viewpoint in that frame (a
/// rigid fit of the scans' vehicle-frame points onto `points`). Throws std::invalid_argument
/// for bad options or points that are not the sub-cloud's.
std::vector<Line3> subcloud_lines(const MotionInput& input, const SubCloud& sub,
                                  const std::vector<Vec3>& points,
                                  const std::vector<std::size_t>& slice_of,
                                  const LineOptions& options);

/// Clusters lines (in slice order) into planes (fig. 4.3): a line joins the open plane it
/// fits (distance_m, max_line_angle_deg); two nearby, nearly parallel, overlapping lines of
/// different scans that are coplanar but not collinear start one; a plane not extended for
/// max_slice_gap slices closes. Planes come out in the order of their first line. Throws
/// std::invalid_argument for bad options, lines out of slice order or point indices beyond
/// `points`.
std::vector<ScanPlane> planes_from_lines(const std::vector<Line3>& lines,
                                         const std::vector<Vec3>& points,
                                         const PlaneOptions& options);

}  // namespace chronoscan::laser
