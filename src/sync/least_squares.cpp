#include "chronoscan/sync/least_squares.hpp"

#include <algorithm>
#include <cmath>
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

/// A model from a line given relative to the reference: tau(ref_t + anchor_rel) =
/// ref_v + offset_rel_ns.
ClockModel make_model(std::int64_t ref_t, std::int64_t ref_v, std::int64_t anchor_rel,
                      double offset_rel_ns, double skew) {
  constexpr double kLimit = 4.0e18;  // keeps the integer conversion defined
  const double clamped =
      std::isfinite(offset_rel_ns) ? std::clamp(offset_rel_ns, -kLimit, kLimit) : 0.0;
  const double whole = std::floor(clamped);
  ClockModel m;
  m.anchor = ServerTime::from_ns(ref_t + anchor_rel);
  m.anchor_offset = Duration(ref_v + static_cast<std::int64_t>(whole));
  m.anchor_offset_frac = clamped - whole;
  m.skew = skew;
  return m;
}

}  // namespace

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
  if (!validate(e).empty()) return {UpdateStatus::kInvalid, SyncEvent::kNone};
  if (have_reference_ && (e.server_recv < last_recv_ || e.server_send < last_send_)) {
    return {UpdateStatus::kOutOfOrder, SyncEvent::kNone};
  }
  std::int64_t ref_t = ref_t_;
  std::int64_t ref_v = ref_v_;
  RelativeExchange r;
  const UpdateStatus st = relative_exchange(e, !have_reference_, &ref_t, &ref_v, &r);
  if (st != UpdateStatus::kAccepted) return {st, SyncEvent::kNone};

  have_reference_ = true;
  ref_t_ = ref_t;
  ref_v_ = ref_v;
  last_recv_ = e.server_recv;
  last_send_ = e.server_send;

  const Sample s{r.t_lower + r.t_upper, r.v_lower + r.v_upper};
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
  have_reference_ = false;
  ref_t_ = ref_v_ = 0;
  last_recv_ = ServerTime{};
  last_send_ = ServerTime{};
}

std::optional<ClockModel> LeastSquaresEstimator::model() const {
  if (n_ == 0) return std::nullopt;
  const double slope = slope_defined() ? sxy_ / sxx_ : 0.0;
  const std::int64_t anchor_rel = std::llround(mean_x_);
  const double offset = mean_y_ + slope * (static_cast<double>(anchor_rel) - mean_x_);
  return make_model(ref_t_, ref_v_, anchor_rel, offset, slope);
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
  eb.from = ServerTime::from_ns(ref_t_ + (first_t2_ >= 0 ? first_t2_ / 2 : (first_t2_ - 1) / 2));
  eb.to = ServerTime::from_ns(ref_t_ + (last_t2_ >= 0 ? (last_t2_ + 1) / 2 : last_t2_ / 2));
  return eb;
}

}  // namespace chronoscan::sync
