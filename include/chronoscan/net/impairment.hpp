// A user-space network impairment relay for UDP (there is no netem on the target
// kernels): clients send to the proxy's listening address, the proxy forwards each
// datagram to the server after a random delay, and the server's replies come back the
// same way, with the delay model of sec. 7.5.1 / 8.1 (minimum delay plus a Weibull
// excess) applied independently in each direction, plus loss, duplication and
// reordering.
//
// Routing: each distinct client source address gets its own upstream socket (created on
// the first datagram, closed least-recently-used beyond max_clients), so the server sees
// one source port per client and its replies on that socket go back to that client.
// Datagrams arriving on an upstream socket from anyone but the forward address are
// dropped and counted.
//
// Timing: a datagram's intended send time is its kernel arrival timestamp (so time spent
// in the socket buffer before the proxy read it is not added) plus its modelled delay.
// The single thread sleeps in ppoll until shortly before the next intended send (with the
// thread's timer slack lowered to 1 ns while run() executes) and spins for the last
// `spin_s`. The actual send is never earlier than intended, but scheduling jitter adds to
// the modelled delay (the lateness fields of ImpairmentStats measure it). Measured on a
// 2-core VM with other builds running: ~97 % of sends within 1 us of the intended time,
// p99 <= 50 us, the odd outlier of a few ms; with the CPUs oversubscribed (four busy
// loops) ~40 % of sends were 0.2-10 ms late, unless realtime_priority was set (then
// p99 <= 20 us, max 0.4 ms). A modelled delay shorter than the thread's wake-up latency
// (20-50 us there) effectively becomes that latency. Delays observed by the endpoints also
// include the loopback path itself (2-5 us per hop).
//
// Reproducibility: the up and down directions each have their own sync::Rng stream
// (up: Rng(seed), down: Rng(seed ^ 0x5851f42d4c957f2d)), and every datagram received in a
// direction consumes exactly five uniforms of that stream, in this order: loss, duplicate,
// reorder, delay of the first copy, delay of the second copy. So the k-th datagram of a
// direction always gets the same decisions for a given seed and options, whatever the
// timing, and changing one probability does not shift the stream for later datagrams.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::net {

/// The delay model of one direction: min_delay_s plus a Weibull excess.
struct DirectionImpairment {
  double min_delay_s = 0.5e-3;  ///< seconds, >= 0
  /// The excess over the minimum; `location` is ignored (the minimum plays its role).
  /// Single draws are capped at 3600 s.
  sync::WeibullParams excess{2.52, 350e-6, 0};
};

struct ImpairmentOptions {
  DirectionImpairment up;    ///< client -> server
  DirectionImpairment down;  ///< server -> client
  double loss = 0;           ///< probability a datagram is dropped, per datagram, each direction
  /// Probability a datagram is sent twice; each copy gets its own delay draw.
  double duplicate = 0;
  /// Probability a datagram (both copies, if duplicated) is held back by an extra
  /// reorder_extra_s, so that datagrams sent after it overtake it.
  double reorder = 0;
  double reorder_extra_s = 2e-3;
  std::uint64_t seed = 1;
  /// Distinct client source addresses relayed at once; beyond this the least recently
  /// used client's upstream socket is closed (its replies still in flight are lost).
  std::size_t max_clients = 10000;
  /// Bounds on the datagrams waiting for their send time; beyond either, new datagrams
  /// are dropped and counted in dropped_queue.
  std::size_t max_queue_packets = 100000;
  std::size_t max_queue_bytes = std::size_t{64} << 20;
  /// The last part of each wait that is spent spinning on the clock instead of sleeping
  /// (0 disables spinning: cheaper, but sends are then typically 20-100 us late).
  double spin_s = 75e-6;
  /// If > 0, run() switches its thread to SCHED_FIFO at this priority (1..99) and restores
  /// the previous policy on return. Best effort: it needs CAP_SYS_NICE (or a suitable
  /// RLIMIT_RTPRIO); ImpairmentStats::realtime tells whether it was granted. On a busy
  /// machine this is what keeps sends on time (with it, p99 lateness stayed under 50 us
  /// next to four CPU hogs on two cores; without it, milliseconds). The kernel's real-time
  /// throttling (sched_rt_runtime_us) bounds what a flood can take from other tasks.
  int realtime_priority = 0;

  /// Empty when valid; otherwise a description of the first problem found.
  std::string validate() const;
};

/// Counters since construction (a consistent snapshot).
struct ImpairmentStats {
  std::uint64_t received_up = 0;        ///< datagrams accepted from clients
  std::uint64_t received_down = 0;      ///< datagrams accepted from the server
  std::uint64_t forwarded_up = 0;       ///< datagrams sent to the server (copies count)
  std::uint64_t forwarded_down = 0;     ///< datagrams sent to clients (copies count)
  std::uint64_t dropped_loss = 0;       ///< dropped by the loss model (both directions)
  std::uint64_t duplicated = 0;         ///< datagrams given a second copy
  std::uint64_t reordered = 0;          ///< datagrams held back by reorder_extra_s
  std::uint64_t dropped_queue = 0;      ///< copies refused because the queue was full
  std::uint64_t dropped_send = 0;       ///< copies the kernel did not accept (see last_send_error)
  std::uint64_t dropped_no_socket = 0;  ///< copies for which no upstream socket could be opened
  /// Datagrams from an unusable source: on an upstream socket from anyone but the forward
  /// address, or on the listening socket with source port 0.
  std::uint64_t dropped_foreign = 0;
  std::uint64_t dropped_truncated = 0;  ///< datagrams longer than 65536 bytes
  std::uint64_t clients = 0;            ///< upstream sockets open now
  std::uint64_t clients_evicted = 0;    ///< upstream sockets closed by the LRU bound
  std::uint64_t queued = 0;             ///< copies waiting for their send time now
  /// Whether run() is executing (or last executed) with the SCHED_FIFO priority asked for.
  bool realtime = false;

  /// Lateness of sends (the time just before sendto minus the intended send time): total,
  /// maximum, and a histogram whose bucket i counts lateness below kLateEdgesNs[i] (and
  /// at least the previous edge); the last bucket counts the rest.
  static constexpr std::array<std::int64_t, 13> kLateEdgesNs = {
      1000,   2000,   5000,    10000,   20000,   50000,   100000,
      200000, 500000, 1000000, 2000000, 5000000, 10000000};
  std::uint64_t late_sum_ns = 0;
  std::uint64_t late_max_ns = 0;
  std::array<std::uint64_t, kLateEdgesNs.size() + 1> late_histogram{};

  /// The message of the most recent send failure, if any.
  std::string last_send_error;

  /// Number of sends measured (the sum of late_histogram).
  std::uint64_t late_count() const;
  /// An upper bound on the q-quantile of the lateness (0 <= q <= 1): the upper edge of the
  /// histogram bucket holding it, or late_max_ns for the last bucket. 0 without sends.
  std::int64_t late_quantile_bound_ns(double q) const;
};

/// The relay (see the file comment). Not copyable or movable. run() must be called from
/// one thread at a time; stats() and listen_endpoint() may be called from any thread.
class ImpairmentProxy {
 public:
  /// Binds `listen` (port 0: an ephemeral port) and prepares to relay to `forward`, which
  /// needs a specific address and a non-zero port. Throws std::invalid_argument for
  /// invalid options or endpoints (including forward == the listening address) and
  /// std::runtime_error if the socket cannot be set up.
  ImpairmentProxy(const Endpoint& listen, const Endpoint& forward,
                  const ImpairmentOptions& options);
  ~ImpairmentProxy();
  ImpairmentProxy(const ImpairmentProxy&) = delete;
  ImpairmentProxy& operator=(const ImpairmentProxy&) = delete;

  /// The bound listening address (with the actual port).
  Endpoint listen_endpoint() const;
  /// The address datagrams are relayed to.
  Endpoint forward_endpoint() const;

  /// Relays until `stop` becomes true (checked at least every 50 ms). Datagrams still
  /// waiting when it returns stay queued for the next run(). Throws std::logic_error if
  /// already running, std::runtime_error if waiting or receiving fails (send failures are
  /// counted, not thrown).
  void run(const std::atomic<bool>& stop);

  /// A snapshot of the counters (updated by run() at least every 50 ms and on return).
  ImpairmentStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::net
