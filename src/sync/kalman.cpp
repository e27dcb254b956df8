#include "chronoscan/sync/kalman.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::sync {

namespace {

/// floor(x / 2) for any sign.
constexpr std::int64_t floor_half(std::int64_t x) {
  return x / 2 - ((x % 2 != 0 && x < 0) ? 1 : 0);
}

constexpr double kHalfNsInSeconds = 0.5e-9;
constexpr double kZ95 = 1.96;

bool finite_nonnegative(double x) { return std::isfinite(x) && x >= 0; }
bool finite_positive(double x) { return std::isfinite(x) && x > 0; }

}  // namespace

std::string KalmanOptions::validate() const {
  if (!finite_positive(sigma_init_offset)) return "KalmanOptions.sigma_init_offset must be > 0";
  if (!finite_positive(sigma_init_skew)) return "KalmanOptions.sigma_init_skew must be > 0";
  if (!finite_positive(sigma_offset)) return "KalmanOptions.sigma_offset must be > 0";
  if (!finite_nonnegative(sigma_skew)) return "KalmanOptions.sigma_skew must be >= 0";
  if (!finite_nonnegative(update_cooldown_secs)) {
    return "KalmanOptions.update_cooldown_secs must be >= 0";
  }
  if (!finite_nonnegative(outlier_threshold)) {
    return "KalmanOptions.outlier_threshold must be >= 0 (0 disables gating)";
  }
  return {};
}

KalmanEstimator::KalmanEstimator(KalmanOptions options) : options_(options) {
  if (const std::string why = options_.validate(); !why.empty()) throw std::invalid_argument(why);
  // 2^62 half-ns (73 years) is beyond any relative time an update can see.
  const double half_ns = options_.update_cooldown_secs * 2e9;
  cooldown_t2_ =
      half_ns >= 0x1p62 ? (std::int64_t{1} << 62) : static_cast<std::int64_t>(std::ceil(half_ns));
}

UpdateResult KalmanEstimator::update(const Exchange& e) {
  const bool first = !frame_.is_set();
  // The first exchange that fits becomes the reference.
  const Admission admitted = admit_exchange(frame_, e, &order_);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;

  order_.advance(e);
  const std::int64_t t2 = pts->lower.t + pts->upper.t;  // twice the midpoint time
  const double z = static_cast<double>(pts->lower.v + pts->upper.v) * kHalfNsInSeconds;

  if (first) {
    state_t2_ = t2;
    x0_ = z;
    x1_ = 0;
    p00_ = options_.sigma_init_offset * options_.sigma_init_offset;
    p01_ = 0;
    p11_ = options_.sigma_init_skew * options_.sigma_init_skew;
    used_ = 1;
    return {UpdateStatus::kAccepted, SyncEvent::kNone};
  }

  // The cooldown is compared in exact integer half-nanoseconds.
  if (t2 - state_t2_ < cooldown_t2_) return {UpdateStatus::kAccepted, SyncEvent::kNone};
  const double dt = static_cast<double>(t2 - state_t2_) * kHalfNsInSeconds;

  // Prediction: x = F x, P = F P F' + dt Q.
  state_t2_ = t2;
  x0_ += dt * x1_;
  p00_ += dt * (2.0 * p01_ + dt * p11_);
  p01_ += dt * p11_;
  p11_ += dt * options_.sigma_skew * options_.sigma_skew;

  // Measurement z = H x + noise, H = [1, 0].
  const double s = p00_ + options_.sigma_offset * options_.sigma_offset;
  const double residual = z - x0_;
  const double mahalanobis = std::fabs(residual) / std::sqrt(s);
  if (options_.outlier_threshold > 0 && mahalanobis > options_.outlier_threshold) {
    ++outliers_;
    return {UpdateStatus::kAccepted, SyncEvent::kOutlier};
  }
  const double k0 = p00_ / s;
  const double k1 = p01_ / s;
  x0_ += k0 * residual;
  x1_ += k1 * residual;
  // P = (I - K H) P, written so that it stays symmetric.
  const double n00 = p00_ * (1.0 - k0);
  const double n01 = p01_ * (1.0 - k0);
  const double n11 = p11_ - k1 * p01_;
  p00_ = std::max(n00, 0.0);
  p01_ = n01;
  p11_ = std::max(n11, 0.0);
  ++used_;
  return {UpdateStatus::kAccepted, SyncEvent::kNone};
}

void KalmanEstimator::reset() {
  frame_.clear();
  state_t2_ = 0;
  x0_ = x1_ = 0;
  p00_ = p01_ = p11_ = 0;
  used_ = 0;
  outliers_ = 0;
  order_ = ServerOrder{};
}

std::optional<ClockModel> KalmanEstimator::model() const {
  if (!frame_.is_set()) return std::nullopt;
  const std::int64_t anchor_rel = floor_half(state_t2_);
  // The state time is anchor_rel or anchor_rel + 1/2 ns: move the offset back to anchor.
  const double back_ns = 0.5 * static_cast<double>(state_t2_ - 2 * anchor_rel);
  return frame_.model_at(anchor_rel, x0_ * 1e9 - x1_ * back_ns, x1_);
}

ErrorBound KalmanEstimator::error_bound() const {
  if (!frame_.is_set()) return {};
  ErrorBound eb;
  eb.available = true;
  eb.confidence = 0.95;
  eb.offset_ns = kZ95 * std::sqrt(p00_) * 1e9;
  eb.slope = kZ95 * std::sqrt(p11_);
  eb.from = eb.to = frame_.time_origin() + Duration(floor_half(state_t2_));
  return eb;
}

std::optional<KalmanEstimator::State> KalmanEstimator::state() const {
  if (!frame_.is_set()) return std::nullopt;
  return State{frame_.time_origin() + Duration(floor_half(state_t2_)), x0_, x1_, p00_, p01_, p11_};
}

}  // namespace chronoscan::sync
