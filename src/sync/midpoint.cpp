#include "chronoscan/sync/midpoint.hpp"

#include <algorithm>
#include <stdexcept>

namespace chronoscan::sync {

namespace {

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
  const Admission admitted = admit_exchange(frame_, e, &order_);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;

  // Commit.
  order_.advance(e);

  const std::size_t w = options_.window;
  const std::uint64_t seq = next_seq_++;
  // Expire the exchange leaving the window (if still queued it is the queue's front).
  if (seq >= w && queue_size_ > 0 && queue_[queue_head_] == seq - w) {
    queue_head_ = (queue_head_ + 1) % w;
    --queue_size_;
  }
  const Entry entry{pts->lower.t, pts->upper.t, pts->lower.v + pts->upper.v,
                    pts->upper.v - pts->lower.v};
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
  frame_.clear();
  order_ = ServerOrder{};
}

const MinRttMidpointEstimator::Entry* MinRttMidpointEstimator::best() const {
  if (queue_size_ == 0) return nullptr;
  return &ring_[queue_[queue_head_] % options_.window];
}

std::optional<ClockModel> MinRttMidpointEstimator::model() const {
  const Entry* b = best();
  if (!b) return std::nullopt;
  // The midpoint is a whole or half ns: model_at gets the half and the whole part is
  // added exactly (as a double it would round beyond 2^53 ns). The sum lies between the
  // exchange's two bounds, so it cannot overflow.
  const std::int64_t half = floor_half(b->v_sum);
  ClockModel m =
      frame_.model_at(floor_half(b->t_lower + b->t_upper), b->v_sum - 2 * half == 0 ? 0.0 : 0.5, 0);
  m.anchor_offset += Duration(half);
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
  eb.from = frame_.time_origin() + Duration(b->t_lower);
  eb.to = frame_.time_origin() + Duration(b->t_upper);
  return eb;
}

std::optional<Duration> MinRttMidpointEstimator::best_round_trip() const {
  const Entry* b = best();
  if (!b) return std::nullopt;
  return Duration(b->rtt);
}

}  // namespace chronoscan::sync
