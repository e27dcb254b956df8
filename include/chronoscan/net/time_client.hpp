// The application library: converts between the local clock and the server's clock with
// the mapping the sync daemon publishes in a shared file (shared_mapping.hpp: where it
// lives and whom a reader trusts). No network traffic, no system call on the fast path
// (clock_gettime is a vDSO call).
//
//   std::string error;
//   auto client = chronoscan::net::TimeClient::open(chronoscan::net::kDefaultMappingName,
//                                                   &error);
//   if (!client) { /* report error */ }
//   auto t = client->now_server();
//   if (t.valid) use(t.time, t.error_bound_ns);
#pragma once

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/shared_mapping.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::net {

/// A converted time with its confidence bound. When valid is false (no mapping yet, or
/// the daemon is gone), time is 0, error_bound_ns infinity and status kUnsynchronised.
template <class Time>
struct Stamped {
  Time time{};
  double error_bound_ns = std::numeric_limits<double>::infinity();
  sync::SyncStatus status = sync::SyncStatus::kUnsynchronised;
  bool valid = false;
};

/// Where the daemon publishes its mapping by default: a file in a directory owned by the
/// daemon's user (systemd: RuntimeDirectory=chronoscan).
inline constexpr const char* kDefaultMappingPath = "/run/chronoscan/sync.mapping";
/// The former name of kDefaultMappingPath (it was a POSIX shared-memory name until layout 2).
inline constexpr const char* kDefaultMappingName = kDefaultMappingPath;

/// All methods are const and safe to call from any number of threads at once, and take no
/// lock while the daemon is up. Copies share one attachment. If the daemon exits (it
/// marks the mapping closed), calls report valid = false, and the client re-attaches by
/// name to a restarted daemon (trying at most every 100 ms; the old mapping, one page,
/// stays mapped until the last copy of the client is destroyed). Every (re)attach checks
/// the object's owner and mode (MappingReader::open). A daemon that crashed or hung leaves
/// its last snapshot in place: its heartbeat stops, and after kWriterTimeoutNs the status
/// reported is kHoldover (effective_status), with the bound growing by ErrorBound::wander.
class TimeClient {
 public:
  /// Attaches to the daemon's published mapping (default kDefaultMappingPath, the
  /// daemon's default). On failure (missing, not trusted, malformed) returns nullopt and,
  /// if `error` is not null, a message naming the object and the reason. Never throws for
  /// a missing, untrusted or malformed object.
  static std::optional<TimeClient> open(const std::string& path = kDefaultMappingPath,
                                        std::string* error = nullptr);
  /// The same, trusting also `options.trusted_uids` (e.g. the daemon's user), on every
  /// re-attach too.
  static std::optional<TimeClient> open(const std::string& path, std::string* error,
                                        const MappingReaderOptions& options);

  /// The server reading at the instant the local clock reads `local`; error_bound_ns is
  /// the snapshot's ErrorBound::at(that server reading). In all three conversions status
  /// is effective_status(snapshot, local clock now, CLOCK_MONOTONIC_RAW now), read with
  /// the published clock emulation: kHoldover once the daemon has used no exchange for
  /// holdover_after_ns or its heartbeat is older than kWriterTimeoutNs.
  Stamped<sync::ServerTime> to_server_time(sync::ClientTime local) const;
  /// The local reading at the instant the server clock reads `server`; error_bound_ns is
  /// ErrorBound::at(server).
  Stamped<sync::ClientTime> to_local_time(sync::ServerTime server) const;
  /// Reads the local clock (with the daemon's published clock emulation) and converts it,
  /// both with one snapshot.
  Stamped<sync::ServerTime> now_server() const;
  /// The local clock now, as the daemon reads it (CLOCK_MONOTONIC_RAW, or its emulation).
  /// Without a snapshot, the emulation last seen is used.
  sync::ClientTime now_local() const;
  /// The latest published snapshot, or nullopt if none could be read.
  std::optional<MappingSnapshot> snapshot() const;

  const std::string& name() const;

 private:
  struct State;
  explicit TimeClient(std::shared_ptr<State> state) : state_(std::move(state)) {}
  std::shared_ptr<State> state_;
};

}  // namespace chronoscan::net
