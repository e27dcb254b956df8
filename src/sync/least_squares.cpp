#include "chronoscan/sync/least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::sync {

std::string LeastSquaresOptions::validate() const {
  if (window == 1) return "LeastSquaresOptions.window must be 0 (all exchanges) or at least 2";
  return {};
}

double student_t_975(std::size_t df) {
  static constexpr double kTable[31] = {0.0,   12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365,
                                        2.306, 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
                                        2.120, 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069,
                                        2.064, 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (df == 0) return std::numeric_limits<double>::infinity();
  if (df <= 30) return kTable[df];
  // Beyond the table t is very nearly linear in 1/df: interpolate between the
  // tabulated df = 30, 40, 60, 120 and infinity.
  struct Knot {
    double df;
    double t;
  };
  static constexpr Knot kKnots[] = {{30, 2.042}, {40, 2.021}, {60, 2.000}, {120, 1.980}};
  const double inv = 1.0 / static_cast<double>(df);
  for (std::size_t i = 0; i + 1 < std::size(kKnots); ++i) {
    const double a = 1.0 / kKnots[i].df, b = 1.0 / kKnots[i + 1].df;
    if (inv <= a && inv >= b) {
      return kKnots[i + 1].t + (kKnots[i].t - kKnots[i + 1].t) * (inv - b) / (a - b);
    }
  }
  const double b = 1.0 / kKnots[3].df;
  return 1.960 + (kKnots[3].t - 1.960) * inv / b;
}

LeastSquaresEstimator::LeastSquaresEstimator(LeastSquaresOptions options) : options_(options) {
  if (const std::string why = options_.validate(); !why.empty()) throw std::invalid_argument(why);
  ring_.resize(options_.window);
}

void LeastSquaresEstimator::add(double x, double y) {
  ++n_;
  const double n = static_cast<double>(n_);
  const double dx = x - mean_x_;
  const double dy = y - mean_y_;
  mean_x_ += dx / n;
  mean_y_ += dy / n;
  sxx_ += dx * (x - mean_x_);
  syy_ += dy * (y - mean_y_);
  sxy_ += dx * (y - mean_y_);
}

void LeastSquaresEstimator::remove(double x, double y) {
  if (n_ <= 1) {
    n_ = 0;
    mean_x_ = mean_y_ = sxx_ = syy_ = sxy_ = 0;
    return;
  }
  --n_;
  const double n = static_cast<double>(n_);
  const double dx = x - mean_x_;  // against the means that still include (x, y)
  const double dy = y - mean_y_;
  mean_x_ -= dx / n;
  mean_y_ -= dy / n;
  sxx_ = std::max(0.0, sxx_ - dx * (x - mean_x_));
  syy_ = std::max(0.0, syy_ - dy * (y - mean_y_));
  sxy_ -= dy * (x - mean_x_);
}

void LeastSquaresEstimator::recompute() {
  const std::size_t w = options_.window;
  double sx = 0, sy = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    const Sample& s = ring_[(ring_head_ + i) % w];
    sx += 0.5 * static_cast<double>(s.t2);
    sy += 0.5 * static_cast<double>(s.v2);
  }
  const double n = static_cast<double>(n_);
  mean_x_ = sx / n;
  mean_y_ = sy / n;
  sxx_ = syy_ = sxy_ = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    const Sample& s = ring_[(ring_head_ + i) % w];
    const double dx = 0.5 * static_cast<double>(s.t2) - mean_x_;
    const double dy = 0.5 * static_cast<double>(s.v2) - mean_y_;
    sxx_ += dx * dx;
    syy_ += dy * dy;
    sxy_ += dx * dy;
  }
  removals_ = 0;
}

UpdateResult LeastSquaresEstimator::update(const Exchange& e) {
  const Admission admitted = admit_exchange(frame_, e, &order_);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;

  order_.advance(e);

  const Sample s{pts->lower.t + pts->upper.t, pts->lower.v + pts->upper.v};
  const std::size_t w = options_.window;
  if (w != 0 && n_ == w) {
    const Sample old = ring_[ring_head_];
    remove(0.5 * static_cast<double>(old.t2), 0.5 * static_cast<double>(old.v2));
    ring_head_ = (ring_head_ + 1) % w;
    ++removals_;
  }
  if (w != 0) ring_[(ring_head_ + n_) % w] = s;
  if (n_ == 0) first_t2_ = s.t2;
  last_t2_ = s.t2;
  add(0.5 * static_cast<double>(s.t2), 0.5 * static_cast<double>(s.v2));
  if (w != 0) {
    first_t2_ = ring_[ring_head_].t2;
    if (removals_ >= w) recompute();
  }
  return {UpdateStatus::kAccepted, SyncEvent::kNone};
}

void LeastSquaresEstimator::reset() {
  ring_head_ = 0;
  removals_ = 0;
  n_ = 0;
  mean_x_ = mean_y_ = sxx_ = syy_ = sxy_ = 0;
  first_t2_ = last_t2_ = 0;
  frame_.clear();
  order_ = ServerOrder{};
}

std::optional<ClockModel> LeastSquaresEstimator::model() const {
  if (n_ == 0) return std::nullopt;
  const double slope = slope_defined() ? sxy_ / sxx_ : 0.0;
  const std::int64_t anchor_rel = std::llround(mean_x_);
  const double offset = mean_y_ + slope * (static_cast<double>(anchor_rel) - mean_x_);
  return frame_.model_at(anchor_rel, offset, slope);
}

std::optional<double> LeastSquaresEstimator::residual_std_ns() const {
  if (n_ < 3 || !slope_defined()) return std::nullopt;
  const double sse = std::max(0.0, syy_ - sxy_ * sxy_ / sxx_);
  return std::sqrt(sse / static_cast<double>(n_ - 2));
}

ErrorBound LeastSquaresEstimator::error_bound() const {
  const auto s = residual_std_ns();
  if (!s) return {};
  const double q = student_t_975(n_ - 2);
  const double n = static_cast<double>(n_);
  ErrorBound eb;
  eb.available = true;
  eb.confidence = 0.95;
  eb.offset_ns = q * *s * std::sqrt(1.0 + 1.0 / n);
  eb.slope = q * *s / std::sqrt(sxx_);
  // Midpoint times are whole or half nanoseconds: round outwards.
  eb.from = frame_.time_origin() + Duration(first_t2_ >= 0 ? first_t2_ / 2 : (first_t2_ - 1) / 2);
  eb.to = frame_.time_origin() + Duration(last_t2_ >= 0 ? (last_t2_ + 1) / 2 : last_t2_ / 2);
  return eb;
}

}  // namespace chronoscan::sync
