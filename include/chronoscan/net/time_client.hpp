// The application library: converts between the local clock and the server's clock with
// the mapping the sync daemon publishes in shared memory. No network traffic, no system
// call on the fast path (clock_gettime is a vDSO call).
//
//   std::string error;
//   auto client = chronoscan::net::TimeClient::open("/chronoscan-sync", &error);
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

/// The daemon's default shared-memory name.
inline constexpr const char* kDefaultMappingName = "/chronoscan-sync";

/// All methods are const and safe to call from any number of threads at once, and take no
/// lock while the daemon is up. Copies share one attachment. If the daemon exits (it
/// marks the mapping closed), calls report valid = false, and the client re-attaches by
/// name to a restarted daemon (trying at most every 100 ms; the old mapping, one page,
/// stays mapped until the last copy of the client is destroyed). A daemon that crashed
/// leaves its last snapshot in place: check snapshot()->updated_local_ns for staleness.
class TimeClient {
 public:
  /// Attaches to the daemon's published mapping (default name "/chronoscan-sync", the
  /// daemon's default). On failure returns nullopt and, if `error` is not null, a message
  /// naming the object. Never throws for a missing or malformed object.
  static std::optional<TimeClient> open(const std::string& name_or_path = kDefaultMappingName,
                                        std::string* error = nullptr);

  /// The server reading at the instant the local clock reads `local`; error_bound_ns is
  /// the snapshot's ErrorBound::at(that server reading).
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
