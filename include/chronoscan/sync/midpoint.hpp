// Cristian's algorithm (sec. 6.8.1) as a sliding-window baseline: the offset is the
// midpoint of the exchange with the smallest round trip among the last `window`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

struct MidpointOptions {
  std::size_t window = 16;  ///< exchanges kept; the smallest round trip among them is used (>= 1)

  /// Empty when the options are usable, otherwise the reason they are not.
  std::string validate() const;
};

/// Minimum-RTT midpoint estimator (Cristian). Keeps the last `window` exchanges in a
/// fixed ring buffer (allocated once, at construction) and a monotonic queue of their
/// round trips, so an update is O(1) amortised and never allocates.
///
/// The estimate is the midpoint offset (lower + upper bound) / 2 of the exchange with the
/// smallest round trip (the newest one on ties), with skew 0: Cristian does not estimate
/// skew. Its error bound is RTT / 2 of that exchange with confidence 1 and slope 0. That
/// bound is a certainty only if the clocks have no skew: it ignores skew, so the real
/// error grows by |alpha| * |s - midpoint time| away from the chosen exchange.
///
/// Exchanges are out of order (rejected) when their server_recv or server_send is
/// earlier than that of the previous accepted exchange.
class MinRttMidpointEstimator final : public ClockEstimator {
 public:
  /// Throws std::invalid_argument when options.validate() is not empty.
  explicit MinRttMidpointEstimator(MidpointOptions options = {});

  std::string_view name() const override { return "midpoint"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  /// Exchanges currently in the window.
  std::size_t samples() const override { return count_; }

  const MidpointOptions& options() const { return options_; }
  /// Round trip of the exchange the estimate uses, or nullopt before the first exchange.
  std::optional<Duration> best_round_trip() const;

 private:
  /// One exchange, relative to the reference reading (ref_t, ref_v) of frame_.
  struct Entry {
    std::int64_t t_lower = 0;  ///< server_recv - ref_t, ns
    std::int64_t t_upper = 0;  ///< server_send - ref_t, ns
    std::int64_t v_sum = 0;    ///< (lower + upper bound) - 2 * ref_v, ns: twice the midpoint
    std::int64_t rtt = 0;      ///< round trip, ns
  };
  const Entry* best() const;

  MidpointOptions options_;
  std::vector<Entry> ring_;           // slot = sequence number % window
  std::vector<std::uint64_t> queue_;  // monotonic queue of sequence numbers (ring)
  std::size_t queue_head_ = 0;
  std::size_t queue_size_ = 0;
  std::uint64_t next_seq_ = 0;
  std::size_t count_ = 0;

  ReferenceFrame frame_;  ///< (server_recv, lower bound) of the first exchange
  ServerOrder order_;     ///< server readings of the last exchange used
};

}  // namespace chronoscan::sync
