// Per-client-address rate limiting for the time server, after chrony's `ratelimit`
// directive (interval, burst, leak) with linear rather than log2 parameters.
//
// Clients are keyed by address, never by port (a flooder can use every port): an IPv4
// address as a whole (ipv4_prefix = 32) and an IPv6 address by its /64 prefix
// (ipv6_prefix = 64), because one IPv6 host normally owns a whole /64 and could otherwise
// take a fresh address per request (chrony groups clients the same way by default). An
// IPv4-mapped IPv6 source (::ffff:a.b.c.d, as seen on a dual-stack socket) is IPv4.
//
// Algorithm: a token bucket in its "virtual scheduling" form (the GCRA of ITU-T I.371):
// each address has a theoretical arrival time TAT. A request at `now` is answered when
// TAT - now <= (burst - 1) * interval, and then TAT = max(TAT, now) + interval. So an
// address gets `burst` answers back to back and, sustained, one answer per `interval`;
// limited requests do not move TAT, so a flooder is answered at exactly the mean rate.
// Of the limited requests, one in 2^leak (chosen at random) is answered anyway ("leaked",
// as chrony does, so that a client caught by the limit still sees the server alive);
// leak = 0 answers none.
//
// The table: a fixed array of max_clients entries, allocated once at construction. An
// address hashes (with a per-limiter random salt, so entries cannot be aimed at) to a
// probe window of 8 consecutive entries; it takes its own entry, else an empty one, else
// evicts the least recently seen entry of the window. So check() costs O(1) and never
// allocates. An evicted address starts afresh (a full burst) when it comes back; an
// active flooder is the most recently seen entry in its window and is not the one evicted.
//
// Time is passed in (monotonic nanoseconds) so the limiter is deterministic to test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/net/access_list.hpp"
#include "chronoscan/net/endpoint.hpp"

namespace chronoscan::net {

struct RateLimitOptions {
  /// On by default with limits far above the project's own clients: a `sync client` polls
  /// at most 50 Hz (fast start), chronyd at most 64 Hz (minpoll -6).
  bool enabled = true;
  double interval_s = 1.0 / 128;    ///< mean minimum interval between answers per address
  unsigned burst = 256;             ///< answers allowed back to back
  unsigned leak = 0;                ///< answer 1 in 2^leak limited requests anyway; 0 = none
  std::size_t max_clients = 65536;  ///< table entries (about 40 bytes each)
  unsigned ipv4_prefix = 32;        ///< IPv4 addresses sharing this prefix are one client
  unsigned ipv6_prefix = 64;        ///< likewise for IPv6
  std::uint64_t seed = 0;           ///< hash salt and leak draws; 0 = random at construction
  /// Empty when valid, else a message naming the field.
  std::string validate() const;
};

/// Parses the `--ratelimit` argument: "off", "on" (the defaults), or comma-separated
/// FIELD=VALUE items of interval (s), burst, leak, clients, ipv4-prefix, ipv6-prefix, each
/// overriding `base` (and turning limiting on). Returns nullopt on failure and, if `error`
/// is not null, stores a message naming the field.
std::optional<RateLimitOptions> parse_rate_limit(std::string_view text,
                                                 const RateLimitOptions& base, std::string* error);
/// "off" or "interval=0.0078125,burst=256,leak=0,clients=65536" (parse_rate_limit form).
std::string to_string(const RateLimitOptions& o);

enum class RateDecision {
  kAnswer,   ///< within the limit
  kLimited,  ///< over the limit: drop
  kLeaked,   ///< over the limit but answered anyway (leak)
};

struct RateLimitStats {
  std::uint64_t answered = 0;  ///< kAnswer decisions
  std::uint64_t limited = 0;   ///< kLimited decisions
  std::uint64_t leaked = 0;    ///< kLeaked decisions
  std::uint64_t evicted = 0;   ///< entries of other addresses reused
  std::uint64_t clients = 0;   ///< entries in use now
};

/// One table entry, for status reports.
struct RateLimitedClient {
  std::string address;  ///< "192.0.2.7", "2001:db8:1:2::/64"
  std::uint64_t requests = 0;
  std::uint64_t limited = 0;  ///< dropped (leaked ones not included)
};

class RateLimiter {
 public:
  /// Throws std::invalid_argument naming the field when the options are invalid.
  explicit RateLimiter(const RateLimitOptions& options);

  /// Decides one request from `from` at monotonic time `now_ns` (non-decreasing across
  /// calls; a step back is treated as no time passing). With limiting disabled every
  /// request is kAnswer and nothing is stored. An empty endpoint is kLimited.
  RateDecision check(const Endpoint& from, std::int64_t now_ns);
  RateDecision check(const IpAddress& from, std::int64_t now_ns);

  const RateLimitOptions& options() const { return opt_; }
  const RateLimitStats& stats() const { return stats_; }
  /// The `n` entries with the most limited requests, most first (scans the table).
  std::vector<RateLimitedClient> most_limited(std::size_t n) const;

 private:
  struct Entry {
    std::uint64_t key_hi = 0, key_lo = 0;  // the masked address (+ family bit in key_hi)
    std::int64_t tat = 0;                  // theoretical arrival time, ns
    std::int64_t last_seen = 0;            // ns
    std::uint32_t requests = 0;            // saturating
    std::uint32_t limited = 0;             // saturating
    bool used = false;
    bool v6 = false;
  };
  std::size_t slot_of(std::uint64_t hi, std::uint64_t lo) const;
  bool leak_draw();

  RateLimitOptions opt_;
  std::int64_t interval_ns_ = 0;
  std::int64_t tolerance_ns_ = 0;  // (burst - 1) * interval
  std::uint64_t salt_ = 0;
  std::uint64_t rng_ = 0;
  std::int64_t last_now_ = 0;
  std::vector<Entry> table_;
  RateLimitStats stats_;
};

}  // namespace chronoscan::net
