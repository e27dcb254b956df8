// The best mapping for data recorded in the past (retro-stamping): with all exchanges
// at hand, each stretch between clock upsets is fitted by MaxSep on *all* of its data,
// before and after any timestamp being converted — the hulls give the optimal line for
// all past data — instead of the causal estimate a live daemon had at the time.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// A stretch of exchanges with one linear clock relation.
struct MappingSegment {
  std::size_t first = 0;  ///< index of its first exchange
  std::size_t last = 0;   ///< index of its last exchange
  ClientTime from;        ///< client_send of the first exchange
  ClientTime to;          ///< client_recv of the last exchange
  bool fitted = false;    ///< a line was found (at least two consistent exchanges)
  ClockModel model;
  ErrorBound bound;
  SyncEvent started_by = SyncEvent::kNone;  ///< the upset that opened it (none for the first)
};

struct OfflineMappingOptions {
  TicSyncPlusOptions detector;  ///< finds the upsets (causally) that split the data
  double bound_confidence = 0.95;
  std::string validate() const;
};

class OfflineMapping {
 public:
  /// Fits all exchanges (in the order they were completed). Invalid exchanges are skipped.
  static OfflineMapping fit(const std::vector<Exchange>& exchanges,
                            const OfflineMappingOptions& options = {});

  const std::vector<MappingSegment>& segments() const { return segments_; }
  /// Server time for a client reading: the segment whose client span holds it (or the
  /// nearest one in time, for readings in a gap or beyond the data), with its bound.
  std::optional<BoundedTime<ServerTime>> to_server(ClientTime c) const;
  /// The segment used for a client reading, if any.
  const MappingSegment* segment_for(ClientTime c) const;

 private:
  std::vector<MappingSegment> segments_;
};

}  // namespace chronoscan::sync
