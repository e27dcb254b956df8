// Yaw slip from vertical planes seen in successive sub-clouds (thesis sec. 4.1.2, eq. 4.8):
// after roll and pitch are corrected, a static wall seen in consecutive sub-clouds should
// keep its normal; with yaw slip the odometry's world frame turns under it, and the turn
// between consecutive sightings over T_S is the slip rate. Two modes:
//  - pairs (the thesis): each plane matched with the previous sub-cloud's by normal angle
//    and offset; omega_k = signed angle / T_S (eq. 4.8 with a sign), area-weighted median;
//  - tracks: matched planes are chained into tracks over many sub-clouds, and the
//    per-sub-cloud yaw corrections theta_k solve one sparse least-squares problem
//    (observation: track angle in sub-cloud k + theta_k = the track's true angle; a weak
//    random-walk prior on theta_k - theta_(k-1) bridges sub-clouds without matches), so
//    the error does not random-walk from pair to pair.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::laser {

enum class YawMode { kPairs, kTracks };
/// "pairs" / "tracks".
const char* yaw_mode_name(YawMode mode);
std::optional<YawMode> parse_yaw_mode(std::string_view name);

/// A vertical plane of one sub-cloud in the (odometry) world frame, roll and pitch corrected.
struct PlaneSighting {
  Vec3 normal{1, 0, 0};  ///< unit, horizontal (z = 0), towards the sensor
  double offset_m = 0;   ///< n.p = offset
  Vec3 centroid{0, 0, 0};
  double area_m2 = 1;
};

struct YawOptions {
  YawMode mode = YawMode::kTracks;
  double match_angle_deg = 6;         ///< same plane: normals within this ...
  double match_distance_m = 0.4;      ///< ... offsets within this ...
  double match_centroid_m = 6;        ///< ... and centroids within this of each other
  double prior_rate_sigma_deg_s = 3;  ///< tracks: random-walk prior on the yaw correction
  double observation_sigma_deg =
      0.5;                        ///< tracks: one sighting's normal-angle noise (x 1/sqrt(area))
  std::size_t max_track_gap = 3;  ///< tracks: sub-clouds a track may skip and be rejoined
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct YawSlipResult {
  std::vector<double> t_s;              ///< the sub-clouds' mid times
  std::vector<double> correction_rad;   ///< theta_k: add to the odometry's heading at t_k
                                        ///< (theta_0 = 0)
  std::vector<double> rate_rad_s;       ///< omega_k between sub-clouds k-1 and k (eq. 4.8;
                                        ///< omega_0 = 0); for tracks, the differences of theta
  std::vector<std::size_t> matches;     ///< planes matched into sub-cloud k
  std::size_t tracks = 0;               ///< tracks seen in >= 2 sub-clouds (tracks mode)
  std::size_t unmatched_subclouds = 0;  ///< sub-clouds (after the first) without a match
};

/// `sightings[k]` are sub-cloud k's vertical planes, `t_s[k]` its mid time (increasing).
/// Throws std::invalid_argument for bad options or mismatched sizes.
YawSlipResult estimate_yaw_slip(const std::vector<std::vector<PlaneSighting>>& sightings,
                                const std::vector<double>& t_s, const YawOptions& options = {});

}  // namespace chronoscan::laser
