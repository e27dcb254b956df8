// The platform's commanded wheel motion (platform_motion.hpp).
#include "platform_motion.hpp"

#include <algorithm>
#include <cmath>

namespace chronoscan::laser::detail {
namespace {

constexpr double kDeg = M_PI / 180;
/// Commands change over this long (a smoothstep: no jump in v or omega), s.
constexpr double kRamp_s = 0.5;
/// Beyond this fraction of the arena radius, segments head back towards its centre.
constexpr double kHomeFraction = 0.5;
/// Chance that a turn goes the other way than the last one.
constexpr double kTurnBackProbability = 0.7;

double wrap_pi(double a) { return std::remainder(a, 2 * M_PI); }

}  // namespace

std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

CommandProfile::CommandProfile(const PlatformSpec& spec)
    : spec_(spec), rng_(stream_seed(spec.seed, 0)) {}

void CommandProfile::start(double t_s, const PlanarState&) {
  const Command c{spec_.speed_mps, 0};
  segments_.push_back(
      {t_s, t_s + spec_.mean_segment_s * (0.5 + uniform_(rng_)), c, c, /*straight=*/true});
  direction_ = 1;
}

void CommandProfile::set_origin(const PlanarState& p) {
  origin_ = p;
  have_origin_ = true;
}

double CommandProfile::distance_from_origin(const PlanarState& p) const {
  return have_origin_ ? std::hypot(p.x - origin_.x, p.y - origin_.y) : 0.0;
}

Command CommandProfile::at(double t_s) const {
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                             [](double t, const Segment& s) { return t < s.t0_s; });
  if (it == segments_.begin()) return segments_.front().from;
  const Segment& s = *(it - 1);
  const double u = std::clamp((t_s - s.t0_s) / kRamp_s, 0.0, 1.0);
  const double w = u * u * (3 - 2 * u);
  return {s.from.v_mps + w * (s.to.v_mps - s.from.v_mps),
          s.from.omega_rad_s + w * (s.to.omega_rad_s - s.from.omega_rad_s)};
}

void CommandProfile::update(double t_s, const PlanarState& p, double v_mps) {
  const Segment& cur = segments_.back();
  bool due = t_s >= cur.t_end_s;
  if (!due && cur.straight && t_s - cur.t0_s >= kRamp_s &&
      distance_from_origin(p) > spec_.arena_radius_m) {
    const double outward =
        std::cos(p.theta) * (p.x - origin_.x) + std::sin(p.theta) * (p.y - origin_.y);
    due = v_mps * outward > 0;
  }
  if (!due) return;
  if (cur.straight)
    plan_turn(t_s, p);
  else
    plan_straight(t_s, p);
}

// A straight run, reversed with reverse_probability; away from the centre, in whichever
// direction leads back to it.
void CommandProfile::plan_straight(double t_s, const PlanarState& p) {
  const double duration = spec_.mean_segment_s * (0.5 + uniform_(rng_));
  const bool reverse = uniform_(rng_) < spec_.reverse_probability;
  uniform_(rng_);  // the turn's sign draw: every segment draws three numbers
  direction_ = reverse ? -1 : 1;
  if (distance_from_origin(p) > kHomeFraction * spec_.arena_radius_m) {
    const double inward =
        std::cos(p.theta) * (origin_.x - p.x) + std::sin(p.theta) * (origin_.y - p.y);
    direction_ = inward >= 0 ? 1 : -1;
  }
  segments_.push_back({t_s, t_s + duration, at(t_s), Command{direction_ * spec_.speed_mps, 0},
                       /*straight=*/true});
}

// A turn on an arc (half the cruising speed, in the last run's direction) to either side;
// away from the centre, on the spot towards the heading (forwards or backwards) that points
// at it.
void CommandProfile::plan_turn(double t_s, const PlanarState& p) {
  const double rate = spec_.turn_rate_deg_s * kDeg;
  double duration = spec_.mean_segment_s * (0.25 + 0.5 * uniform_(rng_));
  uniform_(rng_);  // the straight run's reverse draw
  // Mostly to the other side than the last turn: a robot that roams rather than circles.
  turn_sign_ = uniform_(rng_) < kTurnBackProbability ? -turn_sign_ : turn_sign_;
  double omega = turn_sign_ * rate;
  double v = 0.5 * direction_ * spec_.speed_mps;
  if (distance_from_origin(p) > kHomeFraction * spec_.arena_radius_m) {
    const double home = std::atan2(origin_.y - p.y, origin_.x - p.x);
    const double ahead = wrap_pi(home - p.theta), behind = wrap_pi(home + M_PI - p.theta);
    const double err = std::abs(ahead) <= std::abs(behind) ? ahead : behind;
    duration = std::max(2 * kRamp_s, std::abs(err) / rate);
    omega = err / duration;
    turn_sign_ = err < 0 ? -1 : 1;
    v = 0;
  }
  segments_.push_back({t_s, t_s + duration, at(t_s), Command{v, omega}, /*straight=*/false});
}

}  // namespace chronoscan::laser::detail
