// Yaw slip's internals shared by yaw_slip.cpp (options, matching, pairs) and yaw_tracks.cpp
// (tracks and their least squares) (internal header).
#pragma once

#include <cstddef>
#include <vector>

#include "chronoscan/laser/yaw_slip.hpp"

namespace chronoscan::laser::detail {

/// The turn from a to b about +z (radians, (-pi, pi]): atan2((a x b).z, a.b) of their
/// horizontal parts -- eq. (4.8)'s arccos with a sign.
double signed_yaw_angle(const Vec3& a, const Vec3& b);

/// a and b may be the same plane (YawOptions' thresholds, sec. 4.1.2): normals within
/// match_angle_deg once b's is turned by `yaw_b_rad` about +z (a prediction of the drift
/// between them), each centroid within match_distance_m of the other's plane, centroids
/// within match_centroid_m. Returns the match cost (< 0: no match).
double match_cost(const PlaneSighting& a, const PlaneSighting& b, double yaw_b_rad,
                  const YawOptions& options);

/// A candidate pairing (left i, right j) and its cost.
struct Candidate {
  double cost = 0;
  std::size_t left = 0, right = 0;
};
/// Greedy one-to-one assignment by increasing cost: result[j] = the left matched to right j,
/// or kNone.
constexpr std::size_t kNone = static_cast<std::size_t>(-1);
std::vector<std::size_t> assign_greedy(std::vector<Candidate> candidates, std::size_t rights);

/// The tracks mode (yaw_tracks.cpp): `predicted_rad[k]` (from pairs) turns sub-cloud k's
/// normals for matching only. Fills correction_rad, rate_rad_s, matches, tracks,
/// unmatched_subclouds of `result` (t_s already set).
void solve_yaw_tracks(const std::vector<std::vector<PlaneSighting>>& sightings,
                      const std::vector<double>& predicted_rad, const YawOptions& options,
                      YawSlipResult& result);

}  // namespace chronoscan::laser::detail
