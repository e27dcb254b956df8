#include "chronoscan/sync/reference_frame.hpp"

#include <cmath>

namespace chronoscan::sync {

void ReferenceFrame::set(const Exchange& first) {
  t_ref_ = first.server_recv.ns();
  v_ref_ = first.lower_bound().count();
  set_ = true;
}

namespace {
bool relative(std::int64_t x, std::int64_t ref, std::int64_t* out) {
  std::int64_t r = 0;
  if (__builtin_sub_overflow(x, ref, &r)) return false;
  if (r <= -kMaxHullCoordinate || r >= kMaxHullCoordinate) return false;
  *out = r;
  return true;
}
}  // namespace

std::optional<std::int64_t> ReferenceFrame::relative_time(ServerTime s) const {
  std::int64_t r = 0;
  if (!relative(s.ns(), t_ref_, &r)) return std::nullopt;
  return r;
}

std::optional<ReferenceFrame::Points> ReferenceFrame::points(const Exchange& e) const {
  std::int64_t lb = 0, ub = 0;
  if (__builtin_sub_overflow(e.client_send.ns(), e.server_recv.ns(), &lb)) return std::nullopt;
  if (__builtin_sub_overflow(e.client_recv.ns(), e.server_send.ns(), &ub)) return std::nullopt;
  Points p;
  if (!relative(e.server_recv.ns(), t_ref_, &p.lower.t) || !relative(lb, v_ref_, &p.lower.v) ||
      !relative(e.server_send.ns(), t_ref_, &p.upper.t) || !relative(ub, v_ref_, &p.upper.v)) {
    return std::nullopt;
  }
  return p;
}

std::optional<ReferenceFrame::Points> ReferenceFrame::locate(const Exchange& e) {
  if (set_) return points(e);
  set(e);
  auto p = points(e);
  if (!p) clear();
  return p;
}

ClockModel ReferenceFrame::model_at(std::int64_t anchor_rel, double offset_rel_ns,
                                    double skew) const {
  const double whole = std::floor(std::isfinite(offset_rel_ns) ? offset_rel_ns : 0.0);
  const std::int64_t whole_ns = detail::saturating_round(whole);
  ClockModel m;
  m.anchor = ServerTime::from_ns(detail::saturating_add(t_ref_, anchor_rel));
  m.anchor_offset = Duration(detail::saturating_add(v_ref_, whole_ns));
  m.anchor_offset_frac =
      std::isfinite(offset_rel_ns) ? offset_rel_ns - static_cast<double>(whole_ns) : 0.0;
  m.skew = skew;
  return m;
}

}  // namespace chronoscan::sync
