// The simulated platform's commanded wheel motion (internal to platform.cpp): segments of
// straight runs and turns, each ramping smoothly from the command in force when it starts to
// its own, planned online from the true pose so that the robot stays in its arena.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "chronoscan/laser/platform.hpp"

namespace chronoscan::laser::detail {

struct PlanarState {
  double x = 0, y = 0;  ///< m
  double theta = 0;     ///< heading of the forward axis from world +x, rad
};

struct Command {
  double v_mps = 0;        ///< forward wheel speed (negative: reversing)
  double omega_rad_s = 0;  ///< the wheels' yaw rate
};

/// A seed for one part of the run (splitmix64 of seed and stream): independent generators,
/// so that changing one part's draws leaves the others alone.
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream);

class CommandProfile {
 public:
  explicit CommandProfile(const PlatformSpec& spec);
  /// The first segment, from `t`: a straight run forward at cruising speed, no ramp.
  void start(double t_s, const PlanarState& p);
  /// The pose at t = 0: the centre of the arena. Segments planned before it ignore the arena.
  void set_origin(const PlanarState& p);
  /// Starts the next segment at `t_s` when the current one is over, or when a straight run
  /// leaves the arena moving outwards (`v_mps`: the wheel speed now).
  void update(double t_s, const PlanarState& p, double v_mps);
  /// The command at `t_s` (before the first segment: its starting command).
  Command at(double t_s) const;

 private:
  struct Segment {
    double t0_s = 0, t_end_s = 0;
    Command from, to;
    bool straight = true;
  };
  void plan_straight(double t_s, const PlanarState& p);
  void plan_turn(double t_s, const PlanarState& p);
  double distance_from_origin(const PlanarState& p) const;

  PlatformSpec spec_;
  std::vector<Segment> segments_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  bool have_origin_ = false;
  PlanarState origin_;
  double direction_ = 1;  ///< +1 forward, -1 reversing: the last straight run's
  double turn_sign_ = 1;  ///< +1 anticlockwise, -1 clockwise: the last turn's
};

}  // namespace chronoscan::laser::detail
