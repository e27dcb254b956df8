// The flood measurement of issue 13: a TimeServer in this process on loopback, one source
// flooding it with valid native requests, and a good client polling at 10 Hz from another
// address, measuring how many of its requests are answered and how fast.
//
// Threads: the server (TimeServer::run), the flooder (a socket bound to flood_source,
// sendmmsg batches paced to flood_rate_hz against the clock; the achieved rate is
// reported as sent, not as asked) and the good client (a socket bound to good_source, one
// request every 1/good_rate_hz s, the round trip measured on CLOCK_MONOTONIC in the
// client thread, i.e. including its own wake-up). The flooder never reads its replies:
// the kernel drops them when its receive buffer is full, as an attacker's would.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "chronoscan/net/time_server.hpp"

namespace chronoscan::net {

struct FloodExperimentOptions {
  double duration_s = 10;
  double flood_rate_hz = 100000;  ///< 0: no flood (the baseline)
  double good_rate_hz = 10;
  std::string flood_source = "127.0.0.2";  ///< an address of this host (all of 127/8 is)
  std::string good_source = "127.0.0.1";
  std::size_t batch = 64;              ///< requests per sendmmsg call
  std::uint32_t flood_client_ids = 1;  ///< the flood cycles through this many client ids
  double good_timeout_s = 1.0;         ///< a later reply counts as unanswered
  /// The server under test. `listen` empty: 127.0.0.1:0. Its rate_limit is the limit
  /// measured (on by default, as in `sync serve`).
  TimeServerOptions server;
  std::string validate() const;
};

struct FloodExperimentResult {
  double duration_s = 0;
  double wall_s = 0;        ///< the whole run, set-up and drain included
  double server_cpu_s = 0;  ///< CPU time of the server's thread (CLOCK_THREAD_CPUTIME_ID)
  double flood_cpu_s = 0;   ///< ... and of the flooder's (sending includes loopback delivery)
  std::uint64_t flood_sent = 0;
  std::uint64_t flood_send_failures = 0;  ///< datagrams sendmmsg did not take
  double flood_rate_hz = 0;               ///< achieved: flood_sent / duration
  std::uint64_t good_sent = 0;
  std::uint64_t good_answered = 0;  ///< within good_timeout_s
  double good_answered_fraction = 0;
  double good_rtt_p50_ns = 0;
  double good_rtt_p99_ns = 0;
  double good_rtt_max_ns = 0;
  ServerStats server;      ///< the server's counters at the end
  std::string rate_limit;  ///< to_string(RateLimitOptions)
  std::string json() const;
};

/// Runs the experiment (about duration_s + good_timeout_s). Throws std::invalid_argument
/// for invalid options and std::runtime_error when a socket cannot be set up (e.g. the
/// flood source is not an address of this host). Returns early when `stop` is set.
FloodExperimentResult run_flood_experiment(const FloodExperimentOptions& options,
                                           const std::atomic<bool>* stop = nullptr);

/// The three-line report of `sync flood` (flood, server, good client; each ending in '\n').
std::string flood_summary(const FloodExperimentOptions& options,
                          const FloodExperimentResult& result);

}  // namespace chronoscan::net
