// The time server: answers native chronoscan requests and standard NTPv4 client requests
// (RFC 5905 mode 3 -> mode 4) from one thread, statelessly. State is kept only for
// statistics and, with authentication, for replay protection.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/ntp_packet.hpp"

namespace chronoscan::net {

struct TimeServerOptions {
  /// Addresses to answer on. Each socket answers both protocols (a native packet starts
  /// with the magic "CSNS", which is not a valid NTP first byte).
  std::vector<Endpoint> listen;
  ServerClockKind clock = ServerClockKind::kRealtime;  ///< the time served
  std::optional<Key> key;  ///< when set, native requests must carry a valid tag
  bool answer_ntp = true;  ///< answer NTP client requests (needs a UTC clock: realtime)
  NtpServerParams ntp;     ///< stratum, reference id, ...
  std::size_t max_tracked_clients = 100000;  ///< per-client statistics kept (oldest dropped)
  std::string validate() const;
};

/// Counters since start.
struct ServerStats {
  std::uint64_t received = 0;
  std::uint64_t answered_native = 0;
  std::uint64_t answered_ntp = 0;
  std::uint64_t dropped_malformed = 0;  ///< neither protocol, or a bad field
  std::uint64_t dropped_truncated = 0;  ///< larger than any valid packet
  std::uint64_t dropped_unauthenticated = 0;
  std::uint64_t dropped_bad_tag = 0;  ///< wrong key or tampered
  std::uint64_t dropped_replay = 0;
  std::uint64_t dropped_not_request = 0;  ///< responses, NTP modes other than client
  std::uint64_t send_failures = 0;
  std::uint64_t kernel_timestamps = 0;  ///< requests stamped by the kernel on arrival
  std::uint64_t clients = 0;            ///< distinct clients seen
  /// Server turnaround t2 - t1, ns: percentiles over all answered requests (1 us bins).
  double turnaround_p50_ns = 0;
  double turnaround_p99_ns = 0;
  double turnaround_max_ns = 0;
};

struct ClientRecord {
  std::string address;          ///< last source address
  std::uint32_t client_id = 0;  ///< native client id (0 for NTP clients)
  bool ntp = false;
  std::uint64_t requests = 0;
  std::uint64_t dropped = 0;
  std::int64_t last_seen_server_ns = 0;
};

class TimeServer {
 public:
  /// Binds every listen address; throws std::runtime_error naming the address on failure.
  explicit TimeServer(const TimeServerOptions& options);
  ~TimeServer();

  /// The bound addresses (port 0 in the options becomes the ephemeral port).
  std::vector<Endpoint> endpoints() const;
  /// Serves until `stop` is set (checked at least every 100 ms).
  void run(const std::atomic<bool>& stop);
  /// Answers whatever is waiting on the sockets now (for tests driving the loop).
  void poll_once(std::int64_t timeout_ns);

  ServerStats stats() const;
  std::vector<ClientRecord> clients() const;
  /// Stats and the busiest clients as one JSON object.
  std::string status_json(std::size_t max_clients = 50) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::net
