#include "chronoscan/sync/estimator.hpp"

namespace chronoscan::sync {

Admission admit_exchange(ReferenceFrame& frame, const Exchange& e, const ServerOrder* order) {
  Admission a;
  if (!validate(e).empty()) {
    a.status = UpdateStatus::kInvalid;
  } else if (order && frame.is_set() && order->precedes(e)) {
    a.status = UpdateStatus::kOutOfOrder;
  } else if (!(a.points = frame.locate(e))) {
    a.status = UpdateStatus::kOutOfRange;
  }
  return a;
}

std::string_view to_string(SyncEvent e) {
  switch (e) {
    case SyncEvent::kNone:
      return "none";
    case SyncEvent::kReset:
      return "reset";
    case SyncEvent::kSkewChange:
      return "skew_change";
    case SyncEvent::kSmallReset:
      return "small_reset";
    case SyncEvent::kOutlier:
      return "outlier";
  }
  return "none";
}

std::string_view to_string(UpdateStatus s) {
  switch (s) {
    case UpdateStatus::kAccepted:
      return "accepted";
    case UpdateStatus::kInvalid:
      return "invalid";
    case UpdateStatus::kOutOfOrder:
      return "out_of_order";
    case UpdateStatus::kOutOfRange:
      return "out_of_range";
  }
  return "invalid";
}

std::string_view to_string(SyncStatus s) {
  switch (s) {
    case SyncStatus::kUnsynchronised:
      return "unsynchronised";
    case SyncStatus::kConverging:
      return "converging";
    case SyncStatus::kSynchronised:
      return "synchronised";
    case SyncStatus::kUpsetRecovering:
      return "upset_recovering";
    case SyncStatus::kHoldover:
      return "holdover";
  }
  return "unsynchronised";
}

std::optional<BoundedTime<ServerTime>> ClockEstimator::to_server_time(ClientTime c) const {
  auto m = model();
  if (!m) return std::nullopt;
  const ServerTime s = m->to_server(c);
  return BoundedTime<ServerTime>{s, error_bound().at(s)};
}

std::optional<BoundedTime<ClientTime>> ClockEstimator::to_client_time(ServerTime s) const {
  auto m = model();
  if (!m) return std::nullopt;
  return BoundedTime<ClientTime>{m->to_client(s), error_bound().at(s)};
}

}  // namespace chronoscan::sync
