// Property tests for the incremental hulls and the MaxSep solver against an exact
// brute-force solution of the LP (6.24) that shares no code with the hull algorithm.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <random>
#include <sstream>
#include <vector>

#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/maxsep.hpp"

namespace cs = chronoscan::sync;
using cs::HullPoint;
using cs::int128;

namespace {

// ---- exact rationals for the oracle --------------------------------------------
struct Q {
  int128 num;
  int128 den;  // > 0
};
bool less(const Q& a, const Q& b) { return a.num * b.den < b.num * a.den; }
bool equal(const Q& a, const Q& b) { return a.num * b.den == b.num * a.den; }

// f(alpha) = min_i (d_i - alpha t_i) + min_j (alpha t'_j - q_j), alpha = p / r, r > 0:
// the MaxSep objective for a fixed slope, Eq. (7.27).
Q objective(const std::vector<HullPoint>& d, const std::vector<HullPoint>& q, std::int64_t p,
            std::int64_t r) {
  int128 best_d = 0, best_q = 0;
  bool first = true;
  for (const auto& x : d) {
    const int128 val = static_cast<int128>(x.v) * r - static_cast<int128>(p) * x.t;
    if (first || val < best_d) best_d = val;
    first = false;
  }
  first = true;
  for (const auto& x : q) {
    const int128 val = static_cast<int128>(p) * x.t - static_cast<int128>(x.v) * r;
    if (first || val < best_q) best_q = val;
    first = false;
  }
  return Q{best_d + best_q, r};
}

struct Oracle {
  bool bounded = false;
  Q best{0, 1};
};

// The LP is bounded iff the time ranges of D and Q overlap (LP duality: the dual asks
// for convex combinations of D and Q at one common time). When bounded, f is concave
// and piecewise linear with breakpoints at slopes between two points of the same set,
// so its maximum is attained at one of those slopes (or f is constant).
Oracle brute_force(const std::vector<HullPoint>& d, const std::vector<HullPoint>& q) {
  Oracle o;
  if (d.empty() || q.empty()) return o;
  std::int64_t dmin = d.front().t, dmax = d.front().t, qmin = q.front().t, qmax = q.front().t;
  for (auto& x : d) dmin = std::min(dmin, x.t), dmax = std::max(dmax, x.t);
  for (auto& x : q) qmin = std::min(qmin, x.t), qmax = std::max(qmax, x.t);
  if (std::max(dmin, qmin) > std::min(dmax, qmax)) return o;
  o.bounded = true;
  o.best = objective(d, q, 0, 1);
  auto consider = [&](const std::vector<HullPoint>& set) {
    for (std::size_t a = 0; a < set.size(); ++a) {
      for (std::size_t b = a + 1; b < set.size(); ++b) {
        std::int64_t dt = set[b].t - set[a].t, dv = set[b].v - set[a].v;
        if (dt == 0) continue;
        if (dt < 0) dt = -dt, dv = -dv;
        const Q val = objective(d, q, dv, dt);
        if (less(o.best, val)) o.best = val;
      }
    }
  };
  consider(d);
  consider(q);
  return o;
}

// Whether the line through `anchor` with slope s lies on or under every point of `set`
// (upper line) or on or over (lower line).
bool line_below_all(HullPoint anchor, cs::Slope s, const std::vector<HullPoint>& set) {
  for (auto& p : set) {
    if (cs::side_of_line(anchor, s, p) < 0) return false;
  }
  return true;
}
bool line_above_all(HullPoint anchor, cs::Slope s, const std::vector<HullPoint>& set) {
  for (auto& p : set) {
    if (cs::side_of_line(anchor, s, p) > 0) return false;
  }
  return true;
}

// ---- random traces --------------------------------------------------------------
struct Trace {
  std::vector<HullPoint> lower;  // Q, in arrival order
  std::vector<HullPoint> upper;  // D
};

// Exchanges between a skewed client and a perfect server, with integer delays. Coarse
// time grids and zero delays create the degenerate cases: equal times on both hulls
// (flat spots), collinear points, parallel segments. Occasionally a reset is injected so
// that the hulls intersect.
Trace random_trace(std::mt19937_64& rng, int exchanges) {
  Trace tr;
  std::uniform_int_distribution<int> style(0, 3);
  const int s = style(rng);
  const std::int64_t grid = s == 0 ? 1 : (s == 1 ? 10 : 1000);
  std::uniform_int_distribution<std::int64_t> period(1, 40);
  std::uniform_int_distribution<std::int64_t> delay(0, s == 3 ? 3 : 60);
  std::uniform_int_distribution<std::int64_t> skew_num(-200, 200);
  std::uniform_int_distribution<std::int64_t> offset(-100000, 100000);
  std::uniform_int_distribution<int> coin(0, 99);
  const std::int64_t num = skew_num(rng), den = 1000;
  std::int64_t off = offset(rng);
  std::int64_t t = 0;
  for (int k = 0; k < exchanges; ++k) {
    if (coin(rng) < 3) off += offset(rng) / 100;  // a reset
    t += period(rng) * grid;
    const std::int64_t t0 = t;
    const std::int64_t t1 = t0 + delay(rng) * grid;
    const std::int64_t t2 = t1 + (coin(rng) < 30 ? 0 : delay(rng)) * grid;
    const std::int64_t t3 = t2 + delay(rng) * grid;
    auto client = [&](std::int64_t x) { return x + (x * num) / den + off; };
    tr.lower.push_back({t1, client(t0) - t1});
    tr.upper.push_back({t2, client(t3) - t2});
    t = t3;
  }
  return tr;
}

std::string describe(std::uint64_t seed, int step) {
  std::ostringstream os;
  os << "seed " << seed << " after " << step << " exchanges";
  return os.str();
}

template <class Hull>
void expect_hull_invariants(const Hull& h, const std::vector<HullPoint>& pts, bool lower,
                            const std::string& ctx) {
  ASSERT_FALSE(h.empty()) << ctx;
  for (std::size_t i = 0; i + 1 < h.size(); ++i) ASSERT_LT(h[i].t, h[i + 1].t) << ctx;
  for (std::size_t i = 0; i + 2 < h.size(); ++i) {
    const int o = cs::orientation(h[i], h[i + 1], h[i + 2]);
    ASSERT_EQ(o, lower ? 1 : -1) << "not strictly convex, " << ctx;
  }
  for (std::size_t i = 0; i < h.size(); ++i) {
    ASSERT_NE(std::find(pts.begin(), pts.end(), h[i]), pts.end()) << "vertex not an input, " << ctx;
  }
  for (const auto& p : pts) {
    const long double v = h.value_at(p.t);
    if (lower) {
      ASSERT_GE(static_cast<long double>(p.v), v) << "point under lower hull, " << ctx;
    } else {
      ASSERT_LE(static_cast<long double>(p.v), v) << "point over upper hull, " << ctx;
    }
  }
}

}  // namespace

TEST(IncrementalHull, InvariantsOnRandomPoints) {
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<std::int64_t> dt(0, 5), v(-50, 50);
    cs::LowerHull lo;
    cs::UpperHull up;
    std::vector<HullPoint> pts;
    std::int64_t t = 0;
    for (int k = 0; k < 60; ++k) {
      t += dt(rng);
      const HullPoint p{t, v(rng)};
      pts.push_back(p);
      lo.push(p);
      up.push(p);
      const std::string ctx = describe(seed, k + 1);
      expect_hull_invariants(lo, pts, true, ctx);
      expect_hull_invariants(up, pts, false, ctx);
    }
  }
}

// insert() in any order builds the same hull as push() in time order.
TEST(IncrementalHull, InsertInAnyOrderEqualsSortedPush) {
  for (std::uint64_t seed = 1; seed <= 500; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<std::int64_t> t(0, 60), v(-30, 30);
    std::vector<HullPoint> pts(1 + seed % 40);
    for (auto& p : pts) p = {t(rng), v(rng)};
    cs::LowerHull lo_any, lo_sorted;
    cs::UpperHull up_any, up_sorted;
    for (const auto& p : pts) lo_any.insert(p), up_any.insert(p);
    auto sorted = pts;
    std::stable_sort(sorted.begin(), sorted.end(), [](auto a, auto b) { return a.t < b.t; });
    for (const auto& p : sorted) lo_sorted.push(p), up_sorted.push(p);
    ASSERT_EQ(lo_any.vertices(), lo_sorted.vertices()) << "seed " << seed;
    ASSERT_EQ(up_any.vertices(), up_sorted.vertices()) << "seed " << seed;
  }
}

TEST(IncrementalHull, RejectsOutOfOrderAndDominatedPoints) {
  cs::LowerHull h;
  EXPECT_EQ(h.push({10, 5}), cs::HullPush::kAdded);
  EXPECT_EQ(h.push({5, 0}), cs::HullPush::kOutOfOrder);
  EXPECT_EQ(h.push({10, 7}), cs::HullPush::kDominated);
  EXPECT_EQ(h.size(), 1u);
  EXPECT_EQ(h.push({10, 3}), cs::HullPush::kAdded);  // tighter at the same time
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].v, 3);
}

TEST(IncrementalHull, ExactNearTheCoordinateLimit) {
  // Products of 62-bit differences: a double-based test would misjudge these.
  const std::int64_t big = cs::kMaxHullCoordinate - 1;
  cs::LowerHull h;
  h.push({-big, -big});
  h.push({0, 0});
  h.push({big, big});  // exactly collinear: the middle vertex must go
  EXPECT_EQ(h.size(), 2u);
  cs::LowerHull g;
  g.push({-big, -big});
  g.push({0, -1});
  g.push({big, big});  // one below the line: stays convex with three vertices
  EXPECT_EQ(g.size(), 3u);
}

// The core property of the issue: on every prefix of thousands of random traces, the
// incremental solver's separation equals the exact LP optimum, its lines are feasible
// and its slope attains the optimum (or is mid-range on a flat spot).
TEST(MaxSepSolver, EqualsBruteForceLpOnEveryPrefix) {
  int flats = 0, intersecting = 0, checked = 0;
  for (std::uint64_t seed = 1; seed <= 3000; ++seed) {
    std::mt19937_64 rng(seed);
    const Trace tr = random_trace(rng, 2 + static_cast<int>(seed % 24));
    cs::MaxSepSolver solver;
    std::vector<HullPoint> d, q;
    for (std::size_t k = 0; k < tr.lower.size(); ++k) {
      solver.add_lower(tr.lower[k]);
      q.push_back(tr.lower[k]);
      solver.add_upper(tr.upper[k]);
      d.push_back(tr.upper[k]);
      const std::string ctx = describe(seed, static_cast<int>(k + 1));
      const Oracle o = brute_force(d, q);
      ASSERT_EQ(solver.has_solution(), o.bounded) << ctx;
      if (!o.bounded) continue;
      ++checked;
      const cs::MaxSepSolution& s = solver.solution();
      const Q sep{s.separation_num, s.separation_den};
      ASSERT_TRUE(equal(sep, o.best))
          << ctx << ": solver " << s.separation() << " vs LP "
          << static_cast<double>(o.best.num) / static_cast<double>(o.best.den);
      flats += s.flat;
      intersecting += s.intersecting();
      // Both ends of the optimal slope range give feasible lines through the contacts
      // that achieve the optimum.
      for (const cs::Slope sl : {s.slope_lo, s.slope_hi}) {
        if (!sl.finite()) continue;
        ASSERT_TRUE(line_below_all(s.upper_contact, sl, d)) << ctx;
        ASSERT_TRUE(line_above_all(s.lower_contact, sl, q)) << ctx;
        ASSERT_TRUE(equal(objective(d, q, sl.num, sl.den), o.best)) << ctx;
      }
      if (s.flat && s.slope_lo.finite() && s.slope_hi.finite()) {
        ASSERT_DOUBLE_EQ(s.slope, 0.5 * (s.slope_lo.value() + s.slope_hi.value())) << ctx;
      }
      if (!s.flat) {
        ASSERT_TRUE(s.slope_lo == s.slope_hi) << ctx;
      }
    }
  }
  // The generator must actually reach the degenerate cases this test exists for.
  EXPECT_GT(flats, 50);
  EXPECT_GT(intersecting, 50);
  EXPECT_GT(checked, 20000);
}

// Late points (reordered exchanges) are inserted and the solution stays the LP optimum.
TEST(MaxSepSolver, EqualsBruteForceLpWithReorderedExchanges) {
  int late = 0;
  for (std::uint64_t seed = 1; seed <= 1000; ++seed) {
    std::mt19937_64 rng(seed);
    Trace tr = random_trace(rng, 2 + static_cast<int>(seed % 20));
    std::vector<std::size_t> order(tr.lower.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::uniform_int_distribution<int> coin(0, 3);
    for (std::size_t k = 0; k + 1 < order.size(); ++k) {
      if (coin(rng) == 0)
        std::swap(order[k],
                  order[k + 1 + (coin(rng) % std::min<std::size_t>(3, order.size() - k - 1))]);
    }
    cs::MaxSepSolver solver;
    std::vector<HullPoint> d, q;
    for (std::size_t k = 0; k < order.size(); ++k) {
      solver.add_lower(tr.lower[order[k]]);
      q.push_back(tr.lower[order[k]]);
      solver.add_upper(tr.upper[order[k]]);
      d.push_back(tr.upper[order[k]]);
      const Oracle o = brute_force(d, q);
      ASSERT_EQ(solver.has_solution(), o.bounded) << describe(seed, static_cast<int>(k + 1));
      if (!o.bounded) continue;
      const auto& s = solver.solution();
      ASSERT_TRUE(equal({s.separation_num, s.separation_den}, o.best))
          << describe(seed, static_cast<int>(k + 1));
      for (const cs::Slope sl : {s.slope_lo, s.slope_hi}) {
        if (!sl.finite()) continue;
        ASSERT_TRUE(line_below_all(s.upper_contact, sl, d))
            << describe(seed, static_cast<int>(k + 1));
        ASSERT_TRUE(line_above_all(s.lower_contact, sl, q))
            << describe(seed, static_cast<int>(k + 1));
      }
    }
    late += static_cast<int>(solver.stats().late_points);
  }
  EXPECT_GT(late, 1000);
}

// A flat spot exactly as sec. 8.0.1 describes: each line passes through one vertex only.
TEST(MaxSepSolver, FlatSpotTakesMidRangeSlope) {
  cs::MaxSepSolver s;
  // Q vertices (0,0), (10,0), (20,0)... make Q's only vertex at t=10 the peak.
  s.add_lower({0, -10});
  s.add_upper({0, 50});
  s.add_lower({10, 0});
  s.add_upper({10, 10});
  s.add_lower({20, -10});
  s.add_upper({20, 50});
  ASSERT_TRUE(s.has_solution());
  const auto& sol = s.solution();
  EXPECT_TRUE(sol.flat);
  EXPECT_EQ(sol.contact_time, 10);
  EXPECT_DOUBLE_EQ(sol.separation(), 10.0);
  // D's slopes at t=10 are [-4, 4], Q's [-1, 1]: the optimal range is [-1, 1].
  EXPECT_DOUBLE_EQ(sol.slope_lo.value(), -1.0);
  EXPECT_DOUBLE_EQ(sol.slope_hi.value(), 1.0);
  EXPECT_DOUBLE_EQ(sol.slope, 0.0);
}

TEST(MaxSepSolver, ParallelSegmentsGiveTheirCommonSlope) {
  cs::MaxSepSolver s;
  s.add_lower({0, 0});
  s.add_upper({1, 20});
  s.add_lower({10, 5});
  s.add_upper({11, 25});
  s.add_lower({20, 0});
  s.add_upper({21, 40});
  ASSERT_TRUE(s.has_solution());
  const auto& sol = s.solution();
  EXPECT_FALSE(sol.flat);
  // Upper segment (1,20)-(11,25) and lower segment (0,0)-(10,5) are parallel: slope 1/2.
  EXPECT_DOUBLE_EQ(sol.slope, 0.5);
  EXPECT_DOUBLE_EQ(sol.separation(), 19.5);
}

TEST(MaxSepSolver, UnboundedUntilTheTimeRangesOverlap) {
  cs::MaxSepSolver s;
  s.add_lower({0, 0});
  s.add_upper({5, 10});
  EXPECT_FALSE(s.has_solution());  // one exchange: any slope is feasible
  s.add_lower({10, 1});
  EXPECT_TRUE(s.has_solution());
}

// Shifting all times, or all offsets, by a constant moves the solution with them.
TEST(MaxSepSolver, InvariantUnderTimeAndOffsetShifts) {
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    std::mt19937_64 rng(seed);
    const Trace tr = random_trace(rng, 30);
    std::uniform_int_distribution<std::int64_t> shift(-(std::int64_t{1} << 50),
                                                      std::int64_t{1} << 50);
    const std::int64_t dt = shift(rng), dv = shift(rng);
    cs::MaxSepSolver a, b;
    for (std::size_t k = 0; k < tr.lower.size(); ++k) {
      a.add_lower(tr.lower[k]);
      a.add_upper(tr.upper[k]);
      b.add_lower({tr.lower[k].t + dt, tr.lower[k].v + dv});
      b.add_upper({tr.upper[k].t + dt, tr.upper[k].v + dv});
      ASSERT_EQ(a.has_solution(), b.has_solution()) << describe(seed, static_cast<int>(k));
      if (!a.has_solution()) continue;
      const auto &sa = a.solution(), &sb = b.solution();
      const std::string ctx = describe(seed, static_cast<int>(k + 1));
      ASSERT_TRUE(sa.slope_lo == sb.slope_lo && sa.slope_hi == sb.slope_hi) << ctx;
      ASSERT_EQ(sa.contact_time + dt, sb.contact_time) << ctx;
      ASSERT_TRUE(
          equal({sa.separation_num, sa.separation_den}, {sb.separation_num, sb.separation_den}))
          << ctx;
    }
  }
}

TEST(MaxSepSolver, ClearReusesWithoutStaleState) {
  std::mt19937_64 rng(7);
  const Trace tr = random_trace(rng, 20);
  cs::MaxSepSolver s;
  for (std::size_t k = 0; k < tr.lower.size(); ++k)
    s.add_lower(tr.lower[k]), s.add_upper(tr.upper[k]);
  s.clear();
  EXPECT_FALSE(s.has_solution());
  cs::MaxSepSolver fresh;
  for (std::size_t k = 0; k < 5; ++k) {
    s.add_lower(tr.lower[k]);
    s.add_upper(tr.upper[k]);
    fresh.add_lower(tr.lower[k]);
    fresh.add_upper(tr.upper[k]);
  }
  ASSERT_TRUE(s.has_solution());
  EXPECT_EQ(s.solution().contact_time, fresh.solution().contact_time);
  EXPECT_DOUBLE_EQ(s.solution().slope, fresh.solution().slope);
}
