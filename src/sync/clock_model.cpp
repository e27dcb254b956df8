#include "chronoscan/sync/clock_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace chronoscan::sync {

namespace {
std::int64_t round_to_int64(double x) { return static_cast<std::int64_t>(std::llround(x)); }
}  // namespace

Duration ClockModel::offset_at(ServerTime s) const {
  return anchor_offset + Duration(round_to_int64(offset_residual_ns(s)));
}

double ClockModel::offset_seconds_at(ServerTime s) const {
  return (static_cast<double>(anchor_offset.count()) + offset_residual_ns(s)) * 1e-9;
}

ClientTime ClockModel::to_client(ServerTime s) const {
  return ClientTime(s.since_epoch() + offset_at(s));
}

double ClockModel::to_server_relative_ns(ClientTime c) const {
  // c = s + tau(s) with s = anchor + x:  c - anchor - anchor_offset = x + frac + skew*x
  const std::int64_t delta = c.ns() - anchor.ns() - anchor_offset.count();
  return (static_cast<double>(delta) - anchor_offset_frac) / (1.0 + skew);
}

ServerTime ClockModel::to_server(ClientTime c) const {
  return anchor + Duration(round_to_int64(to_server_relative_ns(c)));
}

double ErrorBound::at(ServerTime s) const {
  if (!available) return std::numeric_limits<double>::infinity();
  const double a = std::fabs(static_cast<double>((s - from).count()));
  const double b = std::fabs(static_cast<double>((s - to).count()));
  return offset_ns + slope * std::max(a, b);
}

}  // namespace chronoscan::sync
