// The interface every clock estimator offers: TICSync, TICSync+, and the peer
// baselines run side by side in the CLI and the benchmarks.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// What an update revealed about the clocks (sec. 8.2).
enum class SyncEvent : unsigned char {
  kNone,
  kReset,       ///< large reset or hiccup: the hulls intersect (sec. 8.2.1)
  kSkewChange,  ///< a bank estimator's slope disagrees beyond its bound (Algorithm 5)
  kSmallReset,  ///< a bank estimator's offset disagrees beyond its bound (Algorithm 6)
  kOutlier,     ///< the exchange's delay was gated out of the delay statistics (sec. 8.1.2)
};

/// Whether an exchange was used.
enum class UpdateStatus : unsigned char {
  kAccepted,
  kInvalid,     ///< not causal: client_send > client_recv or server_recv > server_send
  kOutOfOrder,  ///< server times earlier than data already used
  kOutOfRange,  ///< too far (> 73 years) from the estimator's reference reading
};

struct UpdateResult {
  UpdateStatus status = UpdateStatus::kAccepted;
  SyncEvent event = SyncEvent::kNone;
  bool accepted() const { return status == UpdateStatus::kAccepted; }
};

/// The state of an estimate, as an application should read it.
enum class SyncStatus : unsigned char {
  kUnsynchronised,   ///< no estimate yet
  kConverging,       ///< an estimate, but its error bound is not yet available or small
  kSynchronised,     ///< an estimate with an error bound below the estimator's target
  kUpsetRecovering,  ///< an upset was detected recently; the estimate is being rebuilt
  kHoldover,  ///< no fresh exchange (server unreachable or daemon gone): the last estimate is
              ///< extrapolated and its bound grows with the frequency-wander term
};

std::string_view to_string(SyncEvent e);
std::string_view to_string(UpdateStatus s);
std::string_view to_string(SyncStatus s);

/// The server readings of the last exchange an estimator used (for the order check).
struct ServerOrder {
  ServerTime last_recv;
  ServerTime last_send;
  /// Whether e's server readings come before those already used.
  bool precedes(const Exchange& e) const {
    return e.server_recv < last_recv || e.server_send < last_send;
  }
  void advance(const Exchange& e) {
    last_recv = e.server_recv;
    last_send = e.server_send;
  }
};

/// The outcome of admit_exchange: the exchange's points in the frame, or why not.
struct Admission {
  UpdateStatus status = UpdateStatus::kAccepted;
  std::optional<ReferenceFrame::Points> points;  ///< set iff status is kAccepted
  bool accepted() const { return status == UpdateStatus::kAccepted; }
  /// What update() returns for a refused exchange.
  UpdateResult refusal() const { return {status, SyncEvent::kNone}; }
};

/// The admit-an-exchange check the estimators share: kInvalid if the exchange is not causal
/// (validate()), kOutOfOrder if `order` is given, the frame is set and the exchange's server
/// readings precede the last used ones, kOutOfRange if its points do not fit the frame (the
/// first exchange that fits becomes the frame's reference, ReferenceFrame::locate()).
/// Nothing is committed: callers advance their ServerOrder once they use the exchange.
Admission admit_exchange(ReferenceFrame& frame, const Exchange& e,
                         const ServerOrder* order = nullptr);

/// A mapped time with its confidence bound (infinity when no bound is available).
template <class Time>
struct BoundedTime {
  Time time;
  double error_bound_ns = 0;
};

/// Common interface. Implementations are single-threaded value types; the network
/// daemon publishes snapshots of their ClockModel to readers.
class ClockEstimator {
 public:
  virtual ~ClockEstimator() = default;

  virtual std::string_view name() const = 0;
  /// Feeds one exchange. Never throws on bad data: a bad exchange is reported in the
  /// result and leaves the estimate unchanged.
  virtual UpdateResult update(const Exchange& e) = 0;
  /// Forgets all data.
  virtual void reset() = 0;
  /// The current mapping, or nullopt before the estimator has one.
  virtual std::optional<ClockModel> model() const = 0;
  /// The current confidence bound on the offset error (unavailable by default).
  virtual ErrorBound error_bound() const { return {}; }
  virtual SyncStatus status() const {
    if (!model()) return SyncStatus::kUnsynchronised;
    return error_bound().available ? SyncStatus::kSynchronised : SyncStatus::kConverging;
  }
  /// Number of exchanges behind the current estimate.
  virtual std::size_t samples() const = 0;

  // Query API ----------------------------------------------------------------------
  bool is_stable() const { return status() == SyncStatus::kSynchronised; }
  std::optional<double> skew() const {
    auto m = model();
    if (!m) return std::nullopt;
    return m->skew;
  }
  std::optional<Duration> offset_at(ServerTime s) const {
    auto m = model();
    if (!m) return std::nullopt;
    return m->offset_at(s);
  }
  std::optional<BoundedTime<ServerTime>> to_server_time(ClientTime c) const;
  std::optional<BoundedTime<ClientTime>> to_client_time(ServerTime s) const;
};

}  // namespace chronoscan::sync
