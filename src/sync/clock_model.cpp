#include "chronoscan/sync/clock_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace chronoscan::sync {

Duration ClockModel::offset_at(ServerTime s) const {
  return Duration(detail::saturating_add(anchor_offset.count(),
                                         detail::saturating_round(offset_residual_ns(s))));
}

double ClockModel::offset_seconds_at(ServerTime s) const {
  return (static_cast<double>(anchor_offset.count()) + offset_residual_ns(s)) * 1e-9;
}

ClientTime ClockModel::to_client(ServerTime s) const {
  return ClientTime::from_ns(detail::saturating_add(s.ns(), offset_at(s).count()));
}

double ClockModel::to_server_relative_ns(ClientTime c) const {
  // c = s + tau(s) with s = anchor + x:  c - anchor - anchor_offset = x + frac + skew*x
  const std::int64_t delta =
      detail::saturating_sub(detail::saturating_sub(c.ns(), anchor.ns()), anchor_offset.count());
  return (static_cast<double>(delta) - anchor_offset_frac) / (1.0 + skew);
}

ServerTime ClockModel::to_server(ClientTime c) const {
  return anchor + Duration(detail::saturating_round(to_server_relative_ns(c)));
}

double ErrorBound::at(ServerTime s) const {
  if (!available) return std::numeric_limits<double>::infinity();
  const double a = std::fabs(static_cast<double>((s - from).count()));
  const double b = std::fabs(static_cast<double>((s - to).count()));
  const double beyond = std::max(0.0, static_cast<double>((s - to).count()));
  return offset_ns + slope * std::max(a, b) + wander * beyond;
}

}  // namespace chronoscan::sync
