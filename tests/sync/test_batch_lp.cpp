// The batch MaxSep LP (6.24) against an exact brute-force oracle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/sync/batch_lp.hpp"
#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/time.hpp"

namespace cs = chronoscan::sync;
using cs::HullPoint;
using cs::int128;

namespace {

// ---- exact oracle ----------------------------------------------------------------
//
// f(alpha) = min_i (d_i - alpha t_i) - max_j (q_j - alpha t'_j) is concave and piecewise
// linear; its breakpoints are slopes between two upper points or two lower points, so
// its maximum (when bounded) is attained at one of them (or anywhere, when there are no
// breakpoints: then f is constant). Everything below is exact rational arithmetic.

struct Fraction {
  int128 num = 0;
  int128 den = 1;  // > 0
};

int compare(Fraction a, Fraction b) {
  const int128 l = a.num * b.den;
  const int128 r = b.num * a.den;
  return l < r ? -1 : (l > r ? 1 : 0);
}

long double value(Fraction f) {
  return static_cast<long double>(f.num) / static_cast<long double>(f.den);
}

/// f(alpha) for alpha = a.num / a.den.
Fraction objective_at(const std::vector<HullPoint>& upper, const std::vector<HullPoint>& lower,
                      Fraction a) {
  int128 lo = 0, hi = 0;
  bool first = true;
  for (const HullPoint& p : upper) {
    const int128 v = static_cast<int128>(p.v) * a.den - a.num * p.t;
    lo = first ? v : std::min(lo, v);
    first = false;
  }
  first = true;
  for (const HullPoint& p : lower) {
    const int128 v = static_cast<int128>(p.v) * a.den - a.num * p.t;
    hi = first ? v : std::max(hi, v);
    first = false;
  }
  return Fraction{lo - hi, a.den};
}

std::vector<Fraction> candidate_slopes(const std::vector<HullPoint>& upper,
                                       const std::vector<HullPoint>& lower) {
  std::vector<Fraction> c{Fraction{0, 1}};
  for (const auto* set : {&upper, &lower}) {
    for (std::size_t i = 0; i < set->size(); ++i) {
      for (std::size_t j = i + 1; j < set->size(); ++j) {
        const HullPoint a = (*set)[i], b = (*set)[j];
        if (a.t == b.t) continue;
        const int128 dt = static_cast<int128>(b.t) - a.t;
        const int128 dv = static_cast<int128>(b.v) - a.v;
        c.push_back(dt > 0 ? Fraction{dv, dt} : Fraction{-dv, -dt});
      }
    }
  }
  return c;
}

struct OracleResult {
  bool bounded = false;
  Fraction best;
};

OracleResult oracle(const std::vector<HullPoint>& upper, const std::vector<HullPoint>& lower) {
  OracleResult out;
  if (upper.empty() || lower.empty()) return out;
  auto by_t = [](HullPoint a, HullPoint b) { return a.t < b.t; };
  const auto [umin, umax] = std::minmax_element(upper.begin(), upper.end(), by_t);
  const auto [lmin, lmax] = std::minmax_element(lower.begin(), lower.end(), by_t);
  // Bounded exactly when the closed time ranges overlap.
  if (lmin->t > umax->t || umin->t > lmax->t) return out;
  out.bounded = true;
  bool first = true;
  for (const Fraction& a : candidate_slopes(upper, lower)) {
    const Fraction f = objective_at(upper, lower, a);
    if (first || compare(f, out.best) > 0) out.best = f;
    first = false;
  }
  return out;
}

std::string describe(const std::vector<HullPoint>& upper, const std::vector<HullPoint>& lower) {
  std::ostringstream os;
  os << "upper:";
  for (const HullPoint& p : upper) os << " (" << p.t << "," << p.v << ")";
  os << "\nlower:";
  for (const HullPoint& p : lower) os << " (" << p.t << "," << p.v << ")";
  return os.str();
}

// ---- random instances ------------------------------------------------------------

struct Instance {
  std::vector<HullPoint> upper;
  std::vector<HullPoint> lower;
};

std::int64_t uniform(std::mt19937_64& rng, std::int64_t lo, std::int64_t hi) {
  return std::uniform_int_distribution<std::int64_t>(lo, hi)(rng);
}

/// Five families, chosen by seed % 5: exchange-like data with random skew; heavy ties
/// (times and delays from small sets, exactly collinear points); parallel segments; two
/// unrelated point sets (unbounded and crossing cases); a tiny grid (maximal degeneracy).
Instance random_instance(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Instance in;
  const int family = static_cast<int>(seed % 5);
  const int exchanges = static_cast<int>(uniform(rng, 2, 15));
  switch (family) {
    case 0: {  // exchange-like, random skew and delays
      const double skew = std::uniform_real_distribution<double>(-0.05, 0.05)(rng);
      const std::int64_t c = uniform(rng, -500000, 500000);
      std::int64_t s = uniform(rng, 0, 1000);
      for (int k = 0; k < exchanges; ++k) {
        s += uniform(rng, 0, 100000);
        const std::int64_t t1 = s, t2 = s + uniform(rng, 0, 5000);
        const auto tau = [&](std::int64_t t) {
          return c + static_cast<std::int64_t>(std::llround(skew * static_cast<double>(t)));
        };
        in.lower.push_back({t1, tau(t1) - uniform(rng, 0, 20000)});
        in.upper.push_back({t2, tau(t2) + uniform(rng, 0, 20000)});
      }
      break;
    }
    case 1: {  // ties: few distinct times, delays from {0, 50, 100}, exact rational skew
      const std::int64_t num = uniform(rng, -3, 3);  // skew num / 1000
      const std::int64_t c = uniform(rng, -1000, 1000);
      for (int k = 0; k < exchanges; ++k) {
        const std::int64_t t1 = 1000 * uniform(rng, 0, 4);
        const std::int64_t t2 = t1 + 1000 * uniform(rng, 0, 1);
        in.lower.push_back({t1, c + num * t1 / 1000 - 50 * uniform(rng, 0, 2)});
        in.upper.push_back({t2, c + num * t2 / 1000 + 50 * uniform(rng, 0, 2)});
      }
      break;
    }
    case 2: {  // parallel segments: both sets mostly on lines of one slope
      const std::int64_t num = uniform(rng, -20, 20), den = uniform(rng, 1, 10);
      const std::int64_t gap = uniform(rng, 0, 1000), c = uniform(rng, -100000, 100000);
      for (int k = 0; k < exchanges; ++k) {
        const std::int64_t t1 = den * uniform(rng, 0, 100000 / den);
        const std::int64_t t2 = t1 + den * uniform(rng, 0, 3);
        const bool off_line = uniform(rng, 0, 3) == 0;
        in.lower.push_back({t1, c + num * t1 / den - (off_line ? uniform(rng, 1, 500) : 0)});
        in.upper.push_back({t2, c + gap + num * t2 / den + (off_line ? uniform(rng, 1, 500) : 0)});
      }
      break;
    }
    case 3: {  // unrelated sets of different sizes anywhere in [0, 1e6]^2 (offset too)
      const int n = static_cast<int>(uniform(rng, 1, 15)),
                m = static_cast<int>(uniform(rng, 1, 15));
      const std::int64_t tu = uniform(rng, 0, 1000000), tl = uniform(rng, 0, 1000000);
      const std::int64_t span_u = uniform(rng, 0, 1000000), span_l = uniform(rng, 0, 1000000);
      for (int k = 0; k < n; ++k) {
        in.upper.push_back(
            {tu + uniform(rng, 0, span_u) - 500000, uniform(rng, -1000000, 1000000)});
      }
      for (int k = 0; k < m; ++k) {
        in.lower.push_back(
            {tl + uniform(rng, 0, span_l) - 500000, uniform(rng, -1000000, 1000000)});
      }
      break;
    }
    default: {  // tiny grid
      for (int k = 0; k < exchanges; ++k) {
        const std::int64_t t1 = uniform(rng, 0, 3), t2 = t1 + uniform(rng, 0, 1);
        in.lower.push_back({t1, uniform(rng, -2, 1)});
        in.upper.push_back({t2, uniform(rng, -1, 2)});
      }
      break;
    }
  }
  return in;
}

/// Checks the simplex against the oracle; returns an empty string or what went wrong.
std::string check_against_oracle(const std::vector<HullPoint>& upper,
                                 const std::vector<HullPoint>& lower) {
  const cs::LpSolution lp = cs::solve_maxsep_lp(upper, lower);
  const OracleResult want = oracle(upper, lower);
  std::ostringstream err;
  if (lp.bounded != want.bounded) {
    err << "bounded " << lp.bounded << ", oracle says " << want.bounded;
    return err.str();
  }
  if (!want.bounded) return {};
  const long double best = value(want.best);
  const long double tol = 1e-12L * std::max<long double>(1, std::fabs(best));
  if (std::fabs(lp.separation_ns - best) > tol) {
    err.precision(17);
    err << "separation " << lp.separation_ns << ", oracle " << static_cast<double>(best);
    return err.str();
  }
  // beta_1 - beta_2 is the separation.
  if (std::fabs((lp.beta_upper_ns - lp.beta_lower_ns) - lp.separation_ns) >
      1e-9 * std::max(1.0, std::fabs(lp.beta_upper_ns) + std::fabs(lp.beta_lower_ns))) {
    err << "beta_1 - beta_2 != separation";
    return err.str();
  }
  // The slope is one of the candidate slopes (the basis holds two points of one set)
  // and f there is exactly the optimum.
  bool slope_optimal = false;
  for (const Fraction& a : candidate_slopes(upper, lower)) {
    const long double av = value(a);
    if (std::fabs(av - lp.slope) > 1e-12L * std::max<long double>(1, std::fabs(av))) continue;
    if (compare(objective_at(upper, lower, a), want.best) == 0) slope_optimal = true;
  }
  if (!slope_optimal) {
    err.precision(17);
    err << "slope " << lp.slope << " is not an optimal candidate slope";
    return err.str();
  }
  // The lines are feasible for (6.24), up to rounding.
  for (const HullPoint& p : upper) {
    const long double line = lp.slope * static_cast<long double>(p.t) + lp.beta_upper_ns;
    if (line > p.v + 1e-6L * std::max<long double>(1, std::fabs(line))) {
      err << "upper line above (" << p.t << "," << p.v << ")";
      return err.str();
    }
  }
  for (const HullPoint& p : lower) {
    const long double line = lp.slope * static_cast<long double>(p.t) + lp.beta_lower_ns;
    if (line < p.v - 1e-6L * std::max<long double>(1, std::fabs(line))) {
      err << "lower line below (" << p.t << "," << p.v << ")";
      return err.str();
    }
  }
  if (lp.iterations < 0) return "negative iteration count";
  return {};
}

}  // namespace

TEST(MaxSepLp, MatchesExactOracleOnRandomInstances) {
  constexpr std::uint64_t kInstances = 3000;
  int bounded = 0, unbounded = 0, crossing = 0;
  for (std::uint64_t seed = 0; seed < kInstances; ++seed) {
    const Instance in = random_instance(seed);
    const std::string why = check_against_oracle(in.upper, in.lower);
    ASSERT_TRUE(why.empty()) << "seed " << seed << " (family " << seed % 5 << "): " << why << "\n"
                             << describe(in.upper, in.lower);
    const cs::LpSolution lp = cs::solve_maxsep_lp(in.upper, in.lower);
    if (!lp.bounded) {
      ++unbounded;
    } else {
      ++bounded;
      if (lp.separation_ns < 0) ++crossing;
    }
  }
  // The families do reach every kind of case.
  EXPECT_GT(bounded, 2000);
  EXPECT_GT(unbounded, 50);
  EXPECT_GT(crossing, 50);
}

TEST(MaxSepLp, HandComputedExample) {
  // f(a) = min(10, 12 - 10a, 9 - 5a) - max(0, -10a, 2 - 3a), maximal at a = -1/5:
  // beta_1 = 10, beta_2 = 2.6.
  const std::vector<HullPoint> upper{{0, 10}, {10, 10}, {5, 9}};
  const std::vector<HullPoint> lower{{0, 0}, {10, 0}, {3, 2}};
  const cs::LpSolution lp = cs::solve_maxsep_lp(upper, lower);
  ASSERT_TRUE(lp.bounded);
  EXPECT_DOUBLE_EQ(lp.slope, -0.2);
  EXPECT_DOUBLE_EQ(lp.beta_upper_ns, 10.0);
  EXPECT_DOUBLE_EQ(lp.beta_lower_ns, 2.6);
  EXPECT_DOUBLE_EQ(lp.separation_ns, 7.4);
  EXPECT_GT(lp.iterations, 0);
}

TEST(MaxSepLp, UnboundedWhenTimeRangesDoNotOverlap) {
  EXPECT_FALSE(cs::solve_maxsep_lp({}, {}).bounded);
  EXPECT_FALSE(cs::solve_maxsep_lp({{0, 5}}, {}).bounded);
  EXPECT_FALSE(cs::solve_maxsep_lp({}, {{0, 5}}).bounded);
  // One exchange: lower point at server_recv, upper at server_send > server_recv.
  EXPECT_FALSE(cs::solve_maxsep_lp({{10, 7}}, {{0, 3}}).bounded);
  EXPECT_FALSE(cs::solve_maxsep_lp({{0, 1}, {10, 2}}, {{20, 0}, {30, 0}}).bounded);
  EXPECT_FALSE(cs::solve_maxsep_lp({{20, 1}, {30, 2}}, {{0, 0}, {10, 0}}).bounded);
  // Touching ranges are bounded.
  const cs::LpSolution touch = cs::solve_maxsep_lp({{0, 4}, {10, 6}}, {{10, 1}, {20, 2}});
  ASSERT_TRUE(touch.bounded);
  EXPECT_TRUE(check_against_oracle({{0, 4}, {10, 6}}, {{10, 1}, {20, 2}}).empty());
}

TEST(MaxSepLp, AllPointsAtOneTime) {
  // The time row is redundant and alpha is free: 0 is reported, beta_1 = min d and
  // beta_2 = max q. A single exchange with zero turnaround is this case.
  const cs::LpSolution lp = cs::solve_maxsep_lp({{7, 9}, {7, 5}}, {{7, 1}, {7, -3}});
  ASSERT_TRUE(lp.bounded);
  EXPECT_EQ(lp.slope, 0.0);
  EXPECT_EQ(lp.beta_upper_ns, 5.0);
  EXPECT_EQ(lp.beta_lower_ns, 1.0);
  EXPECT_EQ(lp.separation_ns, 4.0);
  // Different single times: unbounded.
  EXPECT_FALSE(cs::solve_maxsep_lp({{7, 9}}, {{8, 1}}).bounded);
}

TEST(MaxSepLp, CrossingSetsGiveNegativeSeparation) {
  // A reset: the corridor closes. The LP still has an optimum, below zero.
  const std::vector<HullPoint> upper{{0, 100}, {10, 100}, {20, 0}, {30, 0}};
  const std::vector<HullPoint> lower{{0, 90}, {10, 90}, {20, -10}, {30, -10}};
  const cs::LpSolution lp = cs::solve_maxsep_lp(upper, lower);
  ASSERT_TRUE(lp.bounded);
  EXPECT_LT(lp.separation_ns, 0);
  EXPECT_TRUE(check_against_oracle(upper, lower).empty());
}

TEST(MaxSepLp, ExactNearTheCoordinateLimit) {
  // (6.24) is invariant, in its separation, under t -> t + T and v -> v + k t + V (the
  // slope moves by k). Shift oracle-checked instances close to +-2^61 and compare.
  const std::int64_t big = (std::int64_t{1} << 60) + 12345;
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    const Instance in = random_instance(seed);
    const cs::LpSolution base = cs::solve_maxsep_lp(in.upper, in.lower);
    for (const std::int64_t k : {std::int64_t{0}, std::int64_t{3}, std::int64_t{-1000}}) {
      // Keep |k t + V| < 2^61: times stay below 2e6 relative to -big.
      const std::int64_t shift_v = k == 0 ? big : (k > 0 ? -big : big / 2);
      auto map = [&](const std::vector<HullPoint>& pts) {
        std::vector<HullPoint> out;
        for (const HullPoint& p : pts) {
          out.push_back({p.t - big, p.v + k * (p.t - 500000) + shift_v});
        }
        return out;
      };
      const auto up = map(in.upper), lo = map(in.lower);
      const cs::LpSolution lp = cs::solve_maxsep_lp(up, lo);
      ASSERT_EQ(lp.bounded, base.bounded) << "seed " << seed << " k " << k;
      if (!lp.bounded) continue;
      EXPECT_NEAR(lp.separation_ns, base.separation_ns,
                  1e-12 * std::max(1.0, std::fabs(base.separation_ns)))
          << "seed " << seed << " k " << k;
      // Where the optimum is flat the two solves may pick different optimal slopes: the
      // check is that lp.slope - k is an optimal slope of the unshifted instance.
      const OracleResult want = oracle(in.upper, in.lower);
      const long double unshifted = static_cast<long double>(lp.slope) - k;
      const long double tol = 1e-12L * std::max<long double>(1, std::fabs(lp.slope));
      bool optimal = false;
      for (const Fraction& a : candidate_slopes(in.upper, in.lower)) {
        if (std::fabs(value(a) - unshifted) > tol) continue;
        if (compare(objective_at(in.upper, in.lower, a), want.best) == 0) optimal = true;
      }
      EXPECT_TRUE(optimal) << "seed " << seed << " k " << k << " slope " << lp.slope;
    }
  }
}

TEST(MaxSepLp, RejectsCoordinatesOutsideTheHullRange) {
  const std::int64_t limit = cs::kMaxHullCoordinate;
  EXPECT_THROW(cs::solve_maxsep_lp({{limit, 0}}, {{0, 0}}), std::invalid_argument);
  EXPECT_THROW(cs::solve_maxsep_lp({{0, 0}}, {{0, -limit}}), std::invalid_argument);
  EXPECT_NO_THROW(cs::solve_maxsep_lp({{limit - 1, 0}}, {{-(limit - 1), limit - 1}}));
}

// ---- the estimator -----------------------------------------------------------------

namespace {

cs::Exchange make_exchange(std::int64_t t0, std::int64_t t1, std::int64_t t2, std::int64_t t3) {
  return cs::Exchange{cs::ClientTime::from_ns(t0), cs::ServerTime::from_ns(t1),
                      cs::ServerTime::from_ns(t2), cs::ClientTime::from_ns(t3)};
}

}  // namespace

TEST(BatchLpEstimator, OneExchangeHasNoModel) {
  cs::BatchLpEstimator est;
  EXPECT_EQ(est.name(), "batch-lp");
  EXPECT_FALSE(est.model());
  ASSERT_TRUE(est.update(make_exchange(1000, 2000, 2500, 3700)).accepted());
  EXPECT_EQ(est.samples(), 1u);
  EXPECT_FALSE(est.solution().bounded);
  EXPECT_FALSE(est.model());
  EXPECT_EQ(est.status(), cs::SyncStatus::kUnsynchronised);
  EXPECT_FALSE(est.error_bound().available);

  ASSERT_TRUE(est.update(make_exchange(1000001000, 1000002000, 1000002500, 1000003700)).accepted());
  EXPECT_TRUE(est.solution().bounded);
  ASSERT_TRUE(est.model());
  EXPECT_EQ(est.status(), cs::SyncStatus::kConverging);  // no error bound, ever
}

TEST(BatchLpEstimator, RecoversSkewAndMatchesOracleOnSimulatedStream) {
  // tau(s) = c + alpha s with alpha = 40 ppm; delays 20..520 us, turnaround <= 50 us.
  std::mt19937_64 rng(7);
  const std::int64_t s0 = 1'700'000'000'000'000'000;
  const std::int64_t c = 1'000'000'000'000 - s0;
  const double alpha = 40e-6;
  auto client = [&](std::int64_t s) {
    return s + c + static_cast<std::int64_t>(std::llround(alpha * static_cast<double>(s - s0)));
  };
  cs::BatchLpEstimator est;
  std::int64_t s = s0;
  std::int64_t first_s = 0;
  for (int k = 0; k < 300; ++k) {
    s += 100'000'000 + uniform(rng, 0, 1'000'000);
    if (k == 0) first_s = s;
    const std::int64_t out = 20'000 + uniform(rng, 0, 500'000);
    const std::int64_t back = 20'000 + uniform(rng, 0, 500'000);
    const std::int64_t turn = uniform(rng, 0, 50'000);
    ASSERT_TRUE(est.update(make_exchange(client(s - out), s, s + turn, client(s + turn + back)))
                    .accepted());
  }
  const cs::LpSolution& lp = est.solution();
  ASSERT_TRUE(lp.bounded);
  EXPECT_GT(lp.separation_ns, 0);
  EXPECT_NEAR(lp.slope, alpha, 1e-5);
  const std::string why = check_against_oracle(est.upper_points(), est.lower_points());
  EXPECT_TRUE(why.empty()) << why;

  const auto m = est.model();
  ASSERT_TRUE(m);
  EXPECT_EQ(m->skew, lp.slope);
  const auto ref = est.reference();
  ASSERT_TRUE(ref);
  EXPECT_EQ(ref->first, cs::ServerTime::from_ns(first_s));
  EXPECT_EQ(m->anchor, ref->first + cs::Duration(est.upper_points().back().t));
  // The offset line lies within the corridor of the data: at every exchange the model
  // offset is between the lower and upper bound up to the separation.
  for (std::size_t i = 0; i < est.upper_points().size(); ++i) {
    const HullPoint u = est.upper_points()[i], l = est.lower_points()[i];
    const cs::ServerTime su = ref->first + cs::Duration(u.t);
    const cs::ServerTime sl = ref->first + cs::Duration(l.t);
    const double model_u =
        static_cast<double>((m->anchor_offset - ref->second).count()) + m->offset_residual_ns(su);
    const double model_l =
        static_cast<double>((m->anchor_offset - ref->second).count()) + m->offset_residual_ns(sl);
    EXPECT_LE(model_u, static_cast<double>(u.v) + 1e-3) << i;
    EXPECT_GE(model_l, static_cast<double>(l.v) - 1e-3) << i;
  }
  // Truth at the last exchange, within the corridor's half-width.
  const double truth = alpha * static_cast<double>(s - s0);
  const double est_at_s = static_cast<double>((m->anchor_offset - cs::Duration(c)).count()) +
                          m->offset_residual_ns(cs::ServerTime::from_ns(s));
  EXPECT_NEAR(est_at_s, truth, 520'000.0);
}

TEST(BatchLpEstimator, RejectsBadExchangesWithoutChangingState) {
  cs::BatchLpEstimator est;
  ASSERT_TRUE(est.update(make_exchange(0, 10, 20, 40)).accepted());
  ASSERT_TRUE(est.update(make_exchange(1000, 1010, 1020, 1040)).accepted());
  const cs::LpSolution before = est.solution();
  EXPECT_EQ(est.update(make_exchange(2000, 2010, 2020, 1999)).status, cs::UpdateStatus::kInvalid);
  EXPECT_EQ(est.update(make_exchange(500, 510, 520, 540)).status, cs::UpdateStatus::kOutOfOrder);
  EXPECT_EQ(est.samples(), 2u);
  EXPECT_EQ(est.solution().separation_ns, before.separation_ns);
  EXPECT_EQ(est.solution().slope, before.slope);
  est.reset();
  EXPECT_EQ(est.samples(), 0u);
  EXPECT_FALSE(est.model());
  EXPECT_FALSE(est.reference());
}
