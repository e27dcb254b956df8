// The client daemon: polls a time server (native protocol or any NTP server), feeds the
// exchanges to TICSync+ and publishes the mapping between the local clock
// (CLOCK_MONOTONIC_RAW, never stepped) and the server's clock to local applications.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/shared_mapping.hpp"
#include "chronoscan/net/time_client.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::net {

enum class SyncProtocol { kNative, kNtp };

struct SyncClientOptions {
  Endpoint server;
  SyncProtocol protocol = SyncProtocol::kNative;
  double rate_hz = 10;                         ///< steady polling rate
  double fast_rate_hz = 50;                    ///< fast start (sec. 7.5.3): this rate ...
  double fast_duration_s = 3;                  ///< ... for the first seconds and after each upset
  double duration_s = 0;                       ///< stop after this long (0 = until stopped)
  double request_timeout_s = 1;                ///< a request unanswered this long is lost
  std::optional<Key> key;                      ///< authenticate native requests and replies
  std::uint32_t client_id = 0;                 ///< 0 = random
  std::string shm_name = kDefaultMappingPath;  ///< mapping file published here ("" = none)
  std::string socket_path;                     ///< Unix-domain query socket ("" = none)
  std::string log_exchanges;                   ///< CSV of exchanges (the `sync replay` format)
  std::string log_estimates;                   ///< CSV of estimates, one row per exchange
  std::string status_json;                     ///< rewritten atomically once a second
  ClockEmulation emulation;                    ///< test mode: the local clock is a known transform
  ServerClockKind truth_clock = ServerClockKind::kRealtime;  ///< for true_server_time
  sync::TicSyncPlusOptions estimator;

  // Defences against a hostile or broken server (see docs/net.md, "threat model").
  /// A model whose |skew| exceeds this (beyond its own slope bound) is physically
  /// impossible for two computer clocks: it is never published as valid, and the
  /// estimator starts again (counted as implausible_skew). Crystal oscillators are
  /// within +-100 PPM; NTP's own limit on frequency corrections is 500 PPM (RFC 5905).
  double max_skew_ppm = 500;
  /// Once a model exists, a reply whose offset differs from the model's prediction by
  /// more than max(step_threshold_s, 10 x (bound + half the round trip)) is held, not
  /// used, until step_confirmations consecutive replies agree with each other: then it
  /// is a genuine server step and they are fed to the estimator in order.
  double step_threshold_s = 1;
  std::size_t step_confirmations = 3;
  /// The published bound grows by this frequency wander (PPM) beyond the last exchange,
  /// and from the last exchange before an outage until the estimator has been able to
  /// verify the skew again (ErrorBound::wander). 5 PPM covers a crystal's frequency
  /// change over a large temperature swing; NTP's PHI (15 PPM) is a bound on the whole
  /// frequency error of an undisciplined clock, which TICSync+ measures instead.
  double holdover_wander_ppm = 5;
  /// Longest polling interval a kiss-o'-death (RATE, DENY, RSTR) can back off to, s.
  /// 64 s is NTP's default minimum poll (2^6 s), which no server's rate limit refuses.
  double max_poll_interval_s = 64;
  /// Called (from the thread in run()) with a one-line message when something a
  /// operator should know happens: an implausible server, a kiss-o'-death, a step. The
  /// library never prints; the CLI logs these. May be empty.
  std::function<void(std::string_view)> on_event;
  std::string validate() const;
};

struct SyncClientStats {
  std::uint64_t sent = 0;
  std::uint64_t answered = 0;     ///< replies used as exchanges
  std::uint64_t lost = 0;         ///< requests that timed out
  std::uint64_t duplicates = 0;   ///< replies to requests already answered
  std::uint64_t unmatched = 0;    ///< replies matching no outstanding request
  std::uint64_t bad_packets = 0;  ///< malformed, wrong key, tampered
  std::uint64_t rejected = 0;     ///< exchanges the estimator did not use
  std::uint64_t upsets = 0;       ///< resets, skew changes and small resets detected
  std::uint64_t send_failures = 0;
  std::uint64_t wrong_source = 0;           ///< replies from another address than the server's
  std::uint64_t implausible_exchanges = 0;  ///< t2 < t1, or a turnaround longer than the round trip
  std::uint64_t implausible_skew = 0;       ///< models beyond max_skew_ppm (estimator restarted)
  std::uint64_t implausible_replies = 0;    ///< replies held as step candidates
  std::uint64_t steps_confirmed = 0;        ///< steps accepted after step_confirmations replies
  std::uint64_t kiss_of_death = 0;          ///< NTP KoD replies matching a request
  std::uint64_t outages = 0;                ///< gaps of more than holdover_after with no exchange
  double poll_interval_s = 0;               ///< current polling interval (after any backoff)
  std::string last_error;                   ///< latest problem with the server ("" = none)
};

class SyncClient {
 public:
  /// Opens the socket, the shared mapping, the query socket and the logs; throws
  /// std::runtime_error naming what failed.
  explicit SyncClient(const SyncClientOptions& options);
  ~SyncClient();

  /// Polls until `stop` is set or the duration has passed.
  void run(const std::atomic<bool>& stop);

  SyncClientStats stats() const;
  MappingSnapshot snapshot() const;
  /// When applications should report holdover: max(1 s, 3 polling intervals + the
  /// request timeout), with the current (possibly backed-off) interval.
  std::int64_t holdover_after_ns() const;
  /// The status file's content.
  std::string status_json() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::net
