// Deterministic simulation of two clocks exchanging packets over a delaying network,
// with known truth: the Monte Carlo of sec. 7.6 and the upset scenarios of sec. 8.2.
//
// True time is the server clock (Cs(s) = s, sec. 6.5). The client clock reads
// Cc(s) = s + tau(s) with tau piecewise: an initial offset and skew, resets (steps),
// frequency resets (skew changes) and periods of constant drift. Network delays are a
// minimum delay plus a Weibull excess per direction (sec. 7.5.1), with optional load
// changes and loss. Sequences depend only on the seed (see Rng), on every platform.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/sync/time.hpp"
#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::sync {

/// tau(s) = Cc(s) - Cs(s) as a function of true time s (seconds since the start).
struct ClockScenario {
  double initial_offset_s = 0;  ///< tau(0), seconds
  double skew = 0;              ///< alpha at s = 0, dimensionless (1e-6 = 1 PPM)

  struct Step {
    double at_s;      ///< true time of the reset, seconds
    double offset_s;  ///< jump in tau, seconds
  };
  struct SkewChange {
    double at_s;   ///< true time of the frequency reset, seconds
    double delta;  ///< change of alpha, dimensionless
  };
  struct Drift {
    double from_s;  ///< start of the drift period, seconds
    double to_s;    ///< end, seconds
    double rate;    ///< d(alpha)/ds, 1/s (15e-6 is the 15 us/s^2 of Figure 8.7)
  };
  std::vector<Step> steps;
  std::vector<SkewChange> skew_changes;
  std::vector<Drift> drifts;

  std::string validate() const;
  /// tau(s), seconds.
  double offset_at(double s) const;
  /// alpha(s) = d tau / ds (right derivative).
  double skew_at(double s) const;
};

/// One direction of the network path: delay = min_delay_s + w, w ~ Weibull(excess).
struct DelayModel {
  double min_delay_s = 0.5e-3;              ///< delta, seconds
  WeibullParams excess{2.52, 350e-6, 0.0};  ///< w (location is ignored), seconds
  std::string validate() const;
};

struct LinkScenario {
  DelayModel up;                       ///< client -> server (request)
  DelayModel down;                     ///< server -> client (response)
  double server_turnaround_s = 20e-6;  ///< t2 - t1 in true time, seconds
  double loss = 0;                     ///< probability an exchange is lost, [0, 1)
  double hold = 0;                     ///< probability a packet is held (each direction), [0, 1)
  double hold_extra_s = 0.15;          ///< extra delay of a held packet (a reordering relay), s
  struct LoadChange {
    double at_s;   ///< from this true time on ...
    double scale;  ///< ... the Weibull scales of both directions are multiplied by this
  };
  std::vector<LoadChange> load_changes;
  std::string validate() const;
};

struct SimulationOptions {
  double duration_s = 60;      ///< seconds of true time
  double rate_hz = 10;         ///< steady polling rate
  double fast_rate_hz = 0;     ///< initial rate for fast start (sec. 7.5.3); 0 = off
  double fast_duration_s = 0;  ///< how long the fast start lasts, seconds
  std::uint64_t seed = 1;
  ClockScenario clock;
  LinkScenario link;
  std::int64_t server_epoch_ns = 1'700'000'000'000'000'000;  ///< Cs at s = 0 (a realtime epoch)
  std::int64_t client_epoch_ns = 1'000'000'000'000;          ///< Cc - tau at s = 0 (an uptime)
  std::string validate() const;
};

/// An exchange with the truth behind it.
struct SimulatedExchange {
  Exchange exchange;
  /// The server reading at the instant the client read exchange.client_recv.
  ServerTime true_server_at_client_recv;
  double true_time_s = 0;  ///< true time of client_recv, seconds since the start
};

/// Generates exchanges one at a time (no storage; suitable for 24 h runs).
class ExchangeSimulator {
 public:
  /// Throws std::invalid_argument if the options do not validate.
  explicit ExchangeSimulator(const SimulationOptions& options);

  /// The next exchange that was not lost; false when the duration is exhausted.
  bool next(SimulatedExchange* out);

  /// The client reading at true time s (seconds), and the server reading.
  ClientTime client_reading(double s) const;
  ServerTime server_reading(double s) const;
  const SimulationOptions& options() const { return opt_; }
  std::size_t lost() const { return lost_; }

 private:
  double delay(const DelayModel& m, double at_s);

  SimulationOptions opt_;
  Rng rng_;
  std::size_t poll_ = 0;
  std::size_t lost_ = 0;
};

/// All exchanges of a run.
std::vector<SimulatedExchange> simulate_exchanges(const SimulationOptions& options);

}  // namespace chronoscan::sync
