#include "chronoscan/sync/midpoint.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "chronoscan/sync/convex_hull.hpp"

namespace chronoscan::sync {

namespace {

// ---- exchange -> relative integer points (same rules in every baseline) -----------

struct RelativeExchange {
  std::int64_t t_lower = 0;  ///< server_recv - ref_t
  std::int64_t v_lower = 0;  ///< lower bound - ref_v
  std::int64_t t_upper = 0;  ///< server_send - ref_t
  std::int64_t v_upper = 0;  ///< upper bound - ref_v
};

bool fits_int64(int128 x) {
  return x >= std::numeric_limits<std::int64_t>::min() &&
         x <= std::numeric_limits<std::int64_t>::max();
}
bool fits_coordinate(int128 x) { return x > -kMaxHullCoordinate && x < kMaxHullCoordinate; }

/// The exchange's points relative to (ref_t, ref_v), computed without overflow. When
/// `first`, the reference is taken from the exchange itself (server_recv, lower bound).
UpdateStatus relative_exchange(const Exchange& e, bool first, std::int64_t* ref_t,
                               std::int64_t* ref_v, RelativeExchange* out) {
  const int128 t1 = e.server_recv.ns();
  const int128 t2 = e.server_send.ns();
  const int128 lower = static_cast<int128>(e.client_send.ns()) - t1;
  const int128 upper = static_cast<int128>(e.client_recv.ns()) - t2;
  if (!fits_int64(lower) || !fits_int64(upper)) return UpdateStatus::kOutOfRange;
  const int128 rt = first ? t1 : static_cast<int128>(*ref_t);
  const int128 rv = first ? lower : static_cast<int128>(*ref_v);
  const int128 tl = t1 - rt, tu = t2 - rt, vl = lower - rv, vu = upper - rv;
  if (!fits_coordinate(tl) || !fits_coordinate(tu) || !fits_coordinate(vl) ||
      !fits_coordinate(vu)) {
    return UpdateStatus::kOutOfRange;
  }
  if (first) {
    *ref_t = static_cast<std::int64_t>(rt);
    *ref_v = static_cast<std::int64_t>(rv);
  }
  *out = RelativeExchange{static_cast<std::int64_t>(tl), static_cast<std::int64_t>(vl),
                          static_cast<std::int64_t>(tu), static_cast<std::int64_t>(vu)};
  return UpdateStatus::kAccepted;
}

/// floor(x / 2) for any sign.
constexpr std::int64_t floor_half(std::int64_t x) {
  return x / 2 - ((x % 2 != 0 && x < 0) ? 1 : 0);
}

}  // namespace

std::string MidpointOptions::validate() const {
  if (window < 1) return "MidpointOptions.window must be at least 1";
  return {};
}

MinRttMidpointEstimator::MinRttMidpointEstimator(MidpointOptions options) : options_(options) {
  if (const std::string why = options_.validate(); !why.empty()) throw std::invalid_argument(why);
  ring_.resize(options_.window);
  queue_.resize(options_.window);
}

UpdateResult MinRttMidpointEstimator::update(const Exchange& e) {
  if (!validate(e).empty()) return {UpdateStatus::kInvalid, SyncEvent::kNone};
  if (have_reference_ && (e.server_recv < last_recv_ || e.server_send < last_send_)) {
    return {UpdateStatus::kOutOfOrder, SyncEvent::kNone};
  }
  std::int64_t ref_t = ref_t_;
  std::int64_t ref_v = ref_v_;
  RelativeExchange r;
  const UpdateStatus st = relative_exchange(e, !have_reference_, &ref_t, &ref_v, &r);
  if (st != UpdateStatus::kAccepted) return {st, SyncEvent::kNone};

  // Commit.
  have_reference_ = true;
  ref_t_ = ref_t;
  ref_v_ = ref_v;
  last_recv_ = e.server_recv;
  last_send_ = e.server_send;

  const std::size_t w = options_.window;
  const std::uint64_t seq = next_seq_++;
  // Expire the exchange leaving the window (if still queued it is the queue's front).
  if (seq >= w && queue_size_ > 0 && queue_[queue_head_] == seq - w) {
    queue_head_ = (queue_head_ + 1) % w;
    --queue_size_;
  }
  const Entry entry{r.t_lower, r.t_upper, r.v_lower + r.v_upper, r.v_upper - r.v_lower};
  ring_[seq % w] = entry;
  // Keep round trips strictly increasing from front to back: newer wins ties.
  while (queue_size_ > 0) {
    const std::size_t back = (queue_head_ + queue_size_ - 1) % w;
    if (ring_[queue_[back] % w].rtt < entry.rtt) break;
    --queue_size_;
  }
  queue_[(queue_head_ + queue_size_) % w] = seq;
  ++queue_size_;
  count_ = std::min<std::size_t>(count_ + 1, w);
  return {UpdateStatus::kAccepted, SyncEvent::kNone};
}

void MinRttMidpointEstimator::reset() {
  queue_head_ = 0;
  queue_size_ = 0;
  next_seq_ = 0;
  count_ = 0;
  have_reference_ = false;
  ref_t_ = 0;
  ref_v_ = 0;
  last_recv_ = ServerTime{};
  last_send_ = ServerTime{};
}

const MinRttMidpointEstimator::Entry* MinRttMidpointEstimator::best() const {
  if (queue_size_ == 0) return nullptr;
  return &ring_[queue_[queue_head_] % options_.window];
}

std::optional<ClockModel> MinRttMidpointEstimator::model() const {
  const Entry* b = best();
  if (!b) return std::nullopt;
  ClockModel m;
  m.anchor = ServerTime::from_ns(ref_t_ + floor_half(b->t_lower + b->t_upper));
  const std::int64_t half = floor_half(b->v_sum);
  m.anchor_offset = Duration(ref_v_ + half);
  m.anchor_offset_frac = b->v_sum - 2 * half == 0 ? 0.0 : 0.5;
  m.skew = 0;
  return m;
}

ErrorBound MinRttMidpointEstimator::error_bound() const {
  const Entry* b = best();
  if (!b) return {};
  ErrorBound eb;
  eb.available = true;
  eb.confidence = 1.0;
  // A negative round trip (bounds crossing) can only come from skew or bad stamps; the
  // midpoint is then still the best guess, with no width of its own.
  eb.offset_ns = 0.5 * static_cast<double>(std::max<std::int64_t>(b->rtt, 0));
  eb.slope = 0;
  eb.from = ServerTime::from_ns(ref_t_ + b->t_lower);
  eb.to = ServerTime::from_ns(ref_t_ + b->t_upper);
  return eb;
}

std::optional<Duration> MinRttMidpointEstimator::best_round_trip() const {
  const Entry* b = best();
  if (!b) return std::nullopt;
  return Duration(b->rtt);
}

}  // namespace chronoscan::sync
