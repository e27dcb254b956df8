// The client daemon: polls a time server (native protocol or any NTP server), feeds the
// exchanges to TICSync+ and publishes the mapping between the local clock
// (CLOCK_MONOTONIC_RAW, never stepped) and the server's clock to local applications.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/shared_mapping.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::net {

enum class SyncProtocol { kNative, kNtp };

struct SyncClientOptions {
  Endpoint server;
  SyncProtocol protocol = SyncProtocol::kNative;
  double rate_hz = 10;                        ///< steady polling rate
  double fast_rate_hz = 50;                   ///< fast start (sec. 7.5.3): this rate ...
  double fast_duration_s = 3;                 ///< ... for the first seconds and after each upset
  double duration_s = 0;                      ///< stop after this long (0 = until stopped)
  double request_timeout_s = 1;               ///< a request unanswered this long is lost
  std::optional<Key> key;                     ///< authenticate native requests and replies
  std::uint32_t client_id = 0;                ///< 0 = random
  std::string shm_name = "/chronoscan-sync";  ///< mapping published here ("" = not at all)
  std::string socket_path;                    ///< Unix-domain query socket ("" = none)
  std::string log_exchanges;                  ///< CSV of exchanges (the `sync replay` format)
  std::string log_estimates;                  ///< CSV of estimates, one row per exchange
  std::string status_json;                    ///< rewritten atomically once a second
  ClockEmulation emulation;                   ///< test mode: the local clock is a known transform
  ServerClockKind truth_clock = ServerClockKind::kRealtime;  ///< for true_server_time
  sync::TicSyncPlusOptions estimator;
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
  /// The status file's content.
  std::string status_json() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::net
