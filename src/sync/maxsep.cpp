#include "chronoscan/sync/maxsep.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::sync {

MaxSepSolver::MaxSepSolver(std::size_t hull_capacity) : d_(hull_capacity), q_(hull_capacity) {}

void MaxSepSolver::clear() {
  d_.clear();
  q_.clear();
  has_solution_ = false;
  hint_d_ = hint_q_ = 0;
}

HullPush MaxSepSolver::add_upper(HullPoint p) {
  if (!d_.empty() && p.t < d_.back().t) return insert_late(d_, p);
  const HullPush r = d_.push(p);
  if (r != HullPush::kAdded) return r;
  if (!has_solution_) {
    resolve();
  } else if (solution_.flat || side_of_line(solution_.upper_contact, solution_.slope_lo, p) <= 0) {
    // The new point is on or under the upper line of maximum separation (or the optimum
    // was a range, which any new point may narrow): the closest point moves right.
    search_from(solution_.contact_time);
  }
  return r;
}

HullPush MaxSepSolver::add_lower(HullPoint p) {
  if (!q_.empty() && p.t < q_.back().t) return insert_late(q_, p);
  const HullPush r = q_.push(p);
  if (r != HullPush::kAdded) return r;
  if (!has_solution_) {
    resolve();
  } else if (solution_.flat || side_of_line(solution_.lower_contact, solution_.slope_lo, p) >= 0) {
    search_from(solution_.contact_time);
  }
  return r;
}

template <class Hull>
HullPush MaxSepSolver::insert_late(Hull& hull, HullPoint p) {
  // A late (reordered) measurement can change the hull anywhere, and the closest point
  // may move either way: search again from the left. O(h); late points are rare.
  const HullPush r = hull.insert(p);
  if (r == HullPush::kAdded) {
    ++stats_.late_points;
    has_solution_ = false;
    resolve();
  }
  return r;
}

void MaxSepSolver::resolve() {
  if (d_.empty() || q_.empty()) return;
  const std::int64_t left = std::max(d_.front().t, q_.front().t);
  const std::int64_t right = std::min(d_.back().t, q_.back().t);
  if (left > right) return;  // time ranges disjoint: the LP (6.24) is unbounded
  hint_d_ = hint_q_ = 0;
  search_from(left);
}

namespace {

// Index of the last vertex with t <= time, starting from a hint.
template <class Hull>
std::size_t locate(const Hull& h, std::size_t hint, std::int64_t time) {
  std::size_t i = std::min(hint, h.size() - 1);
  while (i > 0 && h[i].t > time) --i;
  while (i + 1 < h.size() && h[i + 1].t <= time) ++i;
  return i;
}

struct Fraction {
  int128 num;
  std::int64_t den;
};

// Hull value at `time` as an exact fraction; i is the last vertex with t <= time.
template <class Hull>
Fraction value_at(const Hull& h, std::size_t i, std::int64_t time) {
  const HullPoint a = h[i];
  if (a.t == time) return {a.v, 1};
  const HullPoint b = h[i + 1];
  const std::int64_t dt = b.t - a.t;
  return {static_cast<int128>(a.v) * dt + static_cast<int128>(b.v - a.v) * (time - a.t), dt};
}

}  // namespace

// FIND-CLOSEST-HULL-VERTICES (sec. 8.0.1), resumed at t_start: sweep right over the
// breakpoints of d(t) = D(t) - Q(t) until its right derivative is no longer negative
// (d is convex, Lemma 7.3.1), then read the optimal slopes off the contact vertices.
void MaxSepSolver::search_from(std::int64_t t_start) {
  ++stats_.searches;
  const std::int64_t right = std::min(d_.back().t, q_.back().t);
  std::int64_t t = std::min(t_start, right);
  std::size_t i = locate(d_, hint_d_, t);
  std::size_t j = locate(q_, hint_q_, t);
  for (;;) {
    ++stats_.sweep_steps;
    if (t >= right) break;
    // t < right <= both hulls' last times, so both segments to the right exist.
    const Slope sd = d_.segment_slope(i);
    const Slope sq = q_.segment_slope(j);
    if (sd >= sq) break;  // d'(t+) >= 0: t is a minimiser
    t = std::min(d_[i + 1].t, q_[j + 1].t);
    while (i + 1 < d_.size() && d_[i + 1].t <= t) ++i;
    while (j + 1 < q_.size() && q_[j + 1].t <= t) ++j;
  }
  hint_d_ = i;
  hint_q_ = j;

  // Slopes either side of t on each hull. D is convex (left <= right); Q is concave.
  const bool d_vertex = d_[i].t == t;
  const bool q_vertex = q_[j].t == t;
  Slope d_left, d_right, q_left, q_right;
  if (d_vertex) {
    d_left = i > 0 ? d_.segment_slope(i - 1) : Slope::minus_infinity();
    d_right = i + 1 < d_.size() ? d_.segment_slope(i) : Slope::plus_infinity();
  } else {
    d_left = d_right = d_.segment_slope(i);
  }
  if (q_vertex) {
    q_left = j > 0 ? q_.segment_slope(j - 1) : Slope::plus_infinity();
    q_right = j + 1 < q_.size() ? q_.segment_slope(j) : Slope::minus_infinity();
  } else {
    q_left = q_right = q_.segment_slope(j);
  }
  if (!d_vertex && !q_vertex) {
    // Every stop is at a vertex time of one hull (see docs/ticsync.md); reaching here
    // would mean the monotonicity argument was violated.
    throw std::logic_error("MaxSepSolver: contact time is not a hull vertex");
  }
  // Slopes a line may take while touching D at t from below and Q at t from above.
  const Slope lo = std::max(d_left, q_right);
  const Slope hi = std::min(d_right, q_left);
  if (lo > hi) throw std::logic_error("MaxSepSolver: empty optimal slope range");

  MaxSepSolution& s = solution_;
  s.contact_time = t;
  s.upper_contact = d_[i];
  s.lower_contact = q_[j];
  s.slope_lo = lo;
  s.slope_hi = hi;
  s.flat = !(lo == hi);
  if (!s.flat) {
    s.slope = lo.value();
  } else if (lo.finite() && hi.finite()) {
    // Flat spot: both hulls have a vertex at t and every slope in [lo, hi] is optimal;
    // take the middle of the range (sec. 8.0.1), or its finite end at a hull end.
    s.slope = 0.5 * (lo.value() + hi.value());
  } else if (lo.finite()) {
    s.slope = lo.value();
  } else if (hi.finite()) {
    s.slope = hi.value();
  } else {
    s.slope = 0;
  }
  const Fraction dv = value_at(d_, i, t);
  const Fraction qv = value_at(q_, j, t);
  // One of the two denominators is 1 (t is a vertex time of that hull).
  s.separation_num = dv.num * qv.den - qv.num * dv.den;
  s.separation_den = dv.den * qv.den;
  has_solution_ = true;
}

// ---------------------------------------------------------------------------------

ClockModel midline_model(const ReferenceFrame& frame, const MaxSepSolution& sol) {
  // tau at t* halfway between the lines; the integer part stays exact.
  const std::int64_t t = sol.contact_time;
  const std::int64_t base = sol.upper_contact.v + sol.lower_contact.v;  // < 2^62
  const double frac =
      0.5 * static_cast<double>(base % 2) +
      0.5 * sol.slope * static_cast<double>((t - sol.upper_contact.t) + (t - sol.lower_contact.t));
  ClockModel m = frame.model_at(t, static_cast<double>(base / 2), sol.slope);
  m.anchor_offset_frac += frac;
  return m;
}

// ---------------------------------------------------------------------------------

void MaxSepWindow::add(const ReferenceFrame::Points& p, bool is_fast, double delay_s) {
  solver.add_lower(p.lower);
  solver.add_upper(p.upper);
  if (n == 0) {
    first_t = p.lower.t;
    last_t = p.upper.t;
    scored = 0;
    fast = 0;
    delay_sum_s = 0;
  }
  first_t = std::min(first_t, p.lower.t);
  last_t = std::max(last_t, p.upper.t);
  if (!std::isnan(delay_s)) {
    ++scored;
    fast += is_fast;
    delay_sum_s += delay_s;
  }
  ++n;
}

void MaxSepWindow::clear() {
  solver.clear();
  n = 0;
}

}  // namespace chronoscan::sync
