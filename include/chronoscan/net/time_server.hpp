// The time server: answers native chronoscan requests and standard NTPv4 client requests
// (RFC 5905 mode 3 -> mode 4) from one thread, statelessly. State is kept only for
// statistics and, with authentication, for replay protection (optionally persisted
// across restarts, see replay_state.hpp).
//
// Each datagram passes these stages (TimeServer::Impl::answer): admit the source (port 0
// and non-unicast sources are dropped unparsed: a reply could not be sent or would go to
// a group) -> admission policy -> classify (native magic or NTP) -> the protocol's
// handler -> send. Nothing a single datagram contains or where it comes from can stop the
// server: every rejection is a counted drop, and a reply the kernel refuses to send is a
// counted send failure.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/net/access_list.hpp"
#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/ntp_auth.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/rate_limiter.hpp"

namespace chronoscan::net {

struct TimeServerOptions {
  /// Addresses to answer on. Each socket answers both protocols (a native packet starts
  /// with the magic "CSNS", which is not a valid NTP first byte).
  std::vector<Endpoint> listen;
  ServerClockKind clock = ServerClockKind::kRealtime;  ///< the time served
  std::optional<Key> key;  ///< when set, native requests must carry a valid tag
  bool answer_ntp = true;  ///< answer NTP client requests (needs a UTC clock: realtime)
  NtpServerParams ntp;     ///< stratum, reference id, ...
  /// NTP symmetric keys (a chrony key file, ntp_auth.hpp). With keys, an NTP request that
  /// carries a MAC is answered only when the MAC verifies with the key of its id, and the
  /// reply carries a MAC with the same key (RFC 5905 sec. 9.2); an unknown id or a wrong
  /// MAC is a counted drop. Without keys a request's MAC is not checked and the reply has
  /// none (a client that asked for authentication then rejects it).
  std::optional<NtpKeyring> ntp_keys;
  bool ntp_require_auth = false;  ///< with ntp_keys: drop NTP requests that carry no MAC
  /// Per-client statistics kept, and authenticated client ids with a replay window
  /// (least recently seen dropped first in both).
  std::size_t max_tracked_clients = 100000;
  /// With `key`: the file that keeps the highest accepted sequence per client id across
  /// restarts ("" = in memory only). Loaded by the constructor (a missing file is a first
  /// start and is created empty, so an unwritable location fails at once; an unreadable
  /// or corrupt file throws std::runtime_error naming file and line,
  /// so the server refuses to start rather than forget what it has answered), saved
  /// atomically from the serving thread about once a second while it changes, when run()
  /// returns, and on destruction. Format and residual risk: replay_state.hpp.
  std::string replay_state_path;
  /// Whom to answer (checked after the source, before the rate limit): access_list.hpp.
  /// Empty: everyone.
  AccessList access;
  /// Per-address rate limit (rate_limiter.hpp), after the access list, before parsing.
  /// On by default at 128 answers/s mean and bursts of 256 per address; turn it off for a
  /// load generator that emulates many clients from one address.
  RateLimitOptions rate_limit;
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
  std::uint64_t dropped_not_request = 0;          ///< responses, NTP modes other than client
  std::uint64_t answered_ntp_authenticated = 0;   ///< of answered_ntp: replies with a MAC
  std::uint64_t dropped_ntp_bad_mac = 0;          ///< NTP MAC with an unknown key id, or wrong
  std::uint64_t dropped_ntp_unauthenticated = 0;  ///< no MAC, with ntp_require_auth
  std::uint64_t dropped_bad_source = 0;    ///< from port 0 or a non-unicast address (not parsed)
  std::uint64_t dropped_denied = 0;        ///< by the access list (not parsed)
  std::uint64_t dropped_rate_limited = 0;  ///< over the address's rate limit (not parsed)
  std::uint64_t leaked = 0;                ///< over the limit but let through (leak)
  std::uint64_t rate_limit_evicted = 0;    ///< rate-limit table entries reused
  /// Replies the kernel did not send (never fatal): the sum of the two classes below.
  std::uint64_t send_failures = 0;
  std::uint64_t send_failures_no_buffer = 0;     ///< EAGAIN, ENOBUFS, ENOMEM: no room right now
  std::uint64_t send_failures_refused = 0;       ///< any other errno: the destination was refused
  int last_send_errno = 0;                       ///< errno of the latest send failure (0: none)
  std::uint64_t replay_state_saves = 0;          ///< state file writes that succeeded
  std::uint64_t replay_state_save_failures = 0;  ///< ... and that failed (retried later)
  std::uint64_t kernel_timestamps = 0;           ///< requests stamped by the kernel on arrival
  std::uint64_t clients = 0;                     ///< distinct clients seen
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
  /// Serves until `stop` is set (checked at least every 100 ms), then saves the replay
  /// state if there is one (std::runtime_error if that fails). Throws only for failures
  /// of the sockets themselves, never because of a datagram's content or source.
  void run(const std::atomic<bool>& stop);
  /// Answers whatever is waiting on the sockets now (for tests driving the loop); saves
  /// the replay state when it changed and the last save is >= 1 s ago (a failure is
  /// counted in replay_state_save_failures and shown in status_json).
  void poll_once(std::int64_t timeout_ns);
  /// Writes the replay state file now if it changed (nothing without replay_state_path);
  /// throws std::runtime_error naming the file on failure.
  void save_replay_state();

  ServerStats stats() const;
  std::vector<ClientRecord> clients() const;
  /// Stats and the busiest clients as one JSON object.
  std::string status_json(std::size_t max_clients = 50) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::net
