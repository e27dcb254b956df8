// Yaw slip from vertical planes in successive sub-clouds (thesis sec. 4.1.2, eq. 4.8): the
// options, the name table, plane matching and the thesis's pairs mode; the tracks mode's
// least squares is in yaw_tracks.cpp.
#include "chronoscan/laser/yaw_slip.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "yaw_slip_detail.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

/// The weighted median of (value, weight) pairs (weights > 0): the value where the
/// cumulative weight crosses half (the mean of the two neighbours on an exact tie).
double weighted_median(std::vector<std::pair<double, double>> values) {
  std::sort(values.begin(), values.end());
  double total = 0;
  for (const auto& v : values) total += v.second;
  double cumulative = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    cumulative += values[i].second;
    if (cumulative > 0.5 * total * (1 + 1e-12)) return values[i].first;
    if (cumulative >= 0.5 * total * (1 - 1e-12) && i + 1 < values.size())
      return 0.5 * (values[i].first + values[i + 1].first);
  }
  return values.empty() ? 0.0 : values.back().first;
}

/// Eq. (4.8) with a sign, per sub-cloud: the area-weighted median turn of the planes
/// matched with the previous sub-cloud's, over T_S; the correction turns the other way.
void solve_yaw_pairs(const std::vector<std::vector<PlaneSighting>>& sightings,
                     const YawOptions& options, YawSlipResult& result) {
  const std::size_t n = sightings.size();
  for (std::size_t k = 1; k < n; ++k) {
    const auto& prev = sightings[k - 1];
    const auto& cur = sightings[k];
    std::vector<detail::Candidate> candidates;
    for (std::size_t i = 0; i < prev.size(); ++i)
      for (std::size_t j = 0; j < cur.size(); ++j) {
        const double cost = detail::match_cost(prev[i], cur[j], 0.0, options);
        if (cost >= 0) candidates.push_back({cost, i, j});
      }
    const std::vector<std::size_t> match = detail::assign_greedy(std::move(candidates), cur.size());
    std::vector<std::pair<double, double>> turns;  // (turn of the wall, weight)
    for (std::size_t j = 0; j < cur.size(); ++j) {
      if (match[j] == detail::kNone) continue;
      const PlaneSighting& a = prev[match[j]];
      turns.emplace_back(detail::signed_yaw_angle(a.normal, cur[j].normal),
                         std::sqrt(a.area_m2 * cur[j].area_m2));
    }
    result.matches[k] = turns.size();
    const double dt = result.t_s[k] - result.t_s[k - 1];
    // Static walls turn by -(theta_k - theta_(k-1)) in the odometry's world frame.
    const double rate = turns.empty() ? 0.0 : -weighted_median(std::move(turns)) / dt;
    if (result.matches[k] == 0) ++result.unmatched_subclouds;
    result.rate_rad_s[k] = rate;
    result.correction_rad[k] = result.correction_rad[k - 1] + rate * dt;
  }
}

}  // namespace

namespace detail {

double signed_yaw_angle(const Vec3& a, const Vec3& b) {
  return std::atan2(a.x() * b.y() - a.y() * b.x(), a.x() * b.x() + a.y() * b.y());
}

double match_cost(const PlaneSighting& a, const PlaneSighting& b, double yaw_b_rad,
                  const YawOptions& options) {
  const double angle = std::abs(signed_yaw_angle(a.normal, b.normal) + yaw_b_rad);
  const double max_angle = options.match_angle_deg * kDeg;
  if (!(angle <= max_angle)) return -1;
  if (!((a.centroid - b.centroid).norm() <= options.match_centroid_m)) return -1;
  const double distance = 0.5 * (std::abs(a.normal.dot(b.centroid) - a.offset_m) +
                                 std::abs(b.normal.dot(a.centroid) - b.offset_m));
  if (!(distance <= options.match_distance_m)) return -1;
  return angle / max_angle + distance / options.match_distance_m;
}

std::vector<std::size_t> assign_greedy(std::vector<Candidate> candidates, std::size_t rights) {
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    return a.left != b.left ? a.left < b.left : a.right < b.right;
  });
  std::vector<std::size_t> match(rights, kNone);
  std::vector<std::size_t> used_left;
  for (const Candidate& c : candidates) {
    if (match[c.right] != kNone) continue;
    if (std::find(used_left.begin(), used_left.end(), c.left) != used_left.end()) continue;
    match[c.right] = c.left;
    used_left.push_back(c.left);
  }
  return match;
}

}  // namespace detail

const char* yaw_mode_name(YawMode mode) {
  switch (mode) {
    case YawMode::kPairs:
      return "pairs";
    case YawMode::kTracks:
      return "tracks";
  }
  return "?";
}

std::optional<YawMode> parse_yaw_mode(std::string_view name) {
  if (name == "pairs") return YawMode::kPairs;
  if (name == "tracks") return YawMode::kTracks;
  return std::nullopt;
}

std::string YawOptions::validate() const {
  if (mode != YawMode::kPairs && mode != YawMode::kTracks) return "mode must be pairs or tracks";
  if (!(finite_positive(match_angle_deg) && match_angle_deg < 90))
    return "match_angle_deg must be > 0 and < 90";
  if (!finite_positive(match_distance_m)) return "match_distance_m must be > 0";
  if (!finite_positive(match_centroid_m)) return "match_centroid_m must be > 0";
  if (!finite_positive(prior_rate_sigma_deg_s)) return "prior_rate_sigma_deg_s must be > 0";
  if (!finite_positive(observation_sigma_deg)) return "observation_sigma_deg must be > 0";
  if (max_track_gap > 1000) return "max_track_gap must be <= 1000";
  return "";
}

YawSlipResult estimate_yaw_slip(const std::vector<std::vector<PlaneSighting>>& sightings,
                                const std::vector<double>& t_s, const YawOptions& options) {
  if (const std::string m = options.validate(); !m.empty())
    throw std::invalid_argument("YawOptions." + m);
  if (sightings.size() != t_s.size())
    throw std::invalid_argument("estimate_yaw_slip: " + std::to_string(sightings.size()) +
                                " sub-clouds of sightings but " + std::to_string(t_s.size()) +
                                " times");
  for (std::size_t k = 0; k < t_s.size(); ++k)
    if (!std::isfinite(t_s[k]) || (k > 0 && !(t_s[k] > t_s[k - 1])))
      throw std::invalid_argument("estimate_yaw_slip: t_s must be finite and increasing (at " +
                                  std::to_string(k) + ")");
  const std::size_t n = t_s.size();
  YawSlipResult result;
  result.t_s = t_s;
  result.correction_rad.assign(n, 0.0);
  result.rate_rad_s.assign(n, 0.0);
  result.matches.assign(n, 0);
  if (n < 2) return result;
  solve_yaw_pairs(sightings, options, result);
  if (options.mode == YawMode::kPairs) return result;
  const std::vector<double> predicted = result.correction_rad;
  result.correction_rad.assign(n, 0.0);
  result.rate_rad_s.assign(n, 0.0);
  result.matches.assign(n, 0);
  result.unmatched_subclouds = 0;
  detail::solve_yaw_tracks(sightings, predicted, options, result);
  return result;
}

}  // namespace chronoscan::laser
