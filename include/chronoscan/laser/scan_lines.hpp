// Lines in one 2D laser scan by sequential RANSAC (thesis sec. 4.1.1, after [79, 38]): the
// first step of plane extraction on the nodding laser, and usable on any 2D scanner's scans
// (tested on real SICK scans: scan_log_2d.hpp). A line is a run of consecutive beams whose
// points lie within a distance threshold of it, long enough and without gaps.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace chronoscan::laser {

using Vec2 = Eigen::Vector2d;

struct LineOptions {
  double distance_m = 0.03;        ///< inlier band: |distance to the line| <= this + ...
  double distance_per_m = 0.002;   ///< ... this x the point's range (noise grows with range)
  std::size_t min_points = 6;      ///< a line needs at least this many inliers
  double min_length_m = 0.3;       ///< and spans at least this (end to end)
  double max_gap_m = 0.6;          ///< consecutive inliers farther apart than this split a run
  std::size_t max_gap_beams = 2;   ///< as do more than this many skipped beams between them
  std::size_t iterations = 60;     ///< RANSAC hypotheses per line
  std::size_t max_lines = 24;      ///< per scan
  std::size_t sample_window = 12;  ///< a hypothesis joins two points at most this many apart
  std::uint64_t seed = 1;          ///< the RANSAC stream (same seed, same lines)

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// A fitted line: total least squares through its inliers.
struct Line2 {
  Vec2 centroid{0, 0};
  Vec2 direction{1, 0};              ///< unit, from `start` towards `end`
  Vec2 start{0, 0}, end{0, 0};       ///< the first and last inliers projected onto the line
  std::vector<std::size_t> inliers;  ///< indices into the input, increasing
  double rms_m = 0;                  ///< RMS perpendicular residual of the inliers

  double length_m() const { return (end - start).norm(); }
};

/// Lines among `points` (one scan's returns in beam order, scanner frame, no missing
/// returns: the caller drops them but keeps the order). Deterministic for a given seed;
/// every point is an inlier of at most one line; lines come out in the order of their
/// first inlier. Throws std::invalid_argument if options.validate() is not empty.
/// `beam_index` (optional, same size as points) gives each point's beam number, so that
/// dropped returns count as gaps (max_gap_beams); without it consecutive inputs are
/// consecutive beams.
std::vector<Line2> extract_lines(const std::vector<Vec2>& points, const LineOptions& options,
                                 const std::vector<std::size_t>* beam_index = nullptr);

}  // namespace chronoscan::laser
