// The Moon estimator against an exact brute-force solution of its LP (6.23).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "chronoscan/sync/moon.hpp"

namespace cs = chronoscan::sync;
using cs::int128;

namespace {

// den * sum_i (d_i - line(t_i)) for the line through a with slope num/den: objective
// (6.23) scaled by den > 0, exactly.
int128 scaled_gap(const std::vector<cs::HullPoint>& d, cs::HullPoint a, std::int64_t num,
                  std::int64_t den) {
  int128 total = 0;
  for (const auto& p : d) {
    total += static_cast<int128>(p.v - a.v) * den - static_cast<int128>(num) * (p.t - a.t);
  }
  return total;
}

bool feasible(const std::vector<cs::HullPoint>& d, cs::HullPoint a, cs::Slope s) {
  for (const auto& p : d) {
    if (cs::side_of_line(a, s, p) < 0) return false;
  }
  return true;
}

}  // namespace

// Every feasible line that touches two data points is a candidate optimum of the LP;
// the estimator's hull segment must attain the smallest objective among them.
TEST(MoonEstimator, MatchesBruteForceLp623OnEveryPrefix) {
  int checked = 0;
  for (std::uint64_t seed = 1; seed <= 1500; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<std::int64_t> period(1, 4), delay(0, 40), skew(-50, 50);
    const std::int64_t grid = seed % 3 == 0 ? 10 : 1;
    const std::int64_t k = skew(rng);
    const auto client = [&](std::int64_t x) { return x + (x * k) / 100 + 1000; };
    cs::MoonEstimator moon;
    std::vector<cs::HullPoint> d;  // in the estimator's relative frame
    std::int64_t t = 0, t_ref = 0, v_ref = 0;
    for (int i = 0; i < 25; ++i) {
      t += period(rng) * grid;
      const std::int64_t t0 = t, t1 = t0 + delay(rng) * grid, t2 = t1 + (delay(rng) % 3) * grid,
                         t3 = t2 + delay(rng) * grid;
      t = t3;
      const cs::Exchange e{cs::ClientTime::from_ns(client(t0)), cs::ServerTime::from_ns(t1),
                           cs::ServerTime::from_ns(t2), cs::ClientTime::from_ns(client(t3))};
      ASSERT_TRUE(moon.update(e).accepted());
      if (i == 0) t_ref = t1, v_ref = e.lower_bound().count();
      d.push_back({t2 - t_ref, e.upper_bound().count() - v_ref});
      const auto seg = moon.segment();
      if (!seg) continue;
      ++checked;
      const auto& h = moon.hull();
      const cs::HullPoint a = h[*seg];
      const cs::Slope s = h.segment_slope(*seg);
      ASSERT_TRUE(feasible(d, a, s)) << "seed " << seed << " step " << i;
      // The segment spans t_mid (ties: the later segment).
      int128 sum = 0;
      for (auto& p : d) sum += p.t;
      const int128 n = static_cast<int128>(d.size());
      ASSERT_LE(static_cast<int128>(h[*seg].t) * n, sum) << "seed " << seed;
      ASSERT_GT(static_cast<int128>(h[*seg + 1].t) * n, sum) << "seed " << seed;
      // Optimality against every feasible two-point line.
      const int128 ours = scaled_gap(d, a, s.num, s.den);
      for (std::size_t x = 0; x < d.size(); ++x) {
        for (std::size_t y = x + 1; y < d.size(); ++y) {
          if (d[x].t == d[y].t) continue;
          const cs::HullPoint p = d[x].t < d[y].t ? d[x] : d[y];
          const cs::HullPoint q = d[x].t < d[y].t ? d[y] : d[x];
          const cs::Slope c = cs::Slope::between(p, q);
          if (!feasible(d, p, c)) continue;
          const int128 theirs = scaled_gap(d, p, c.num, c.den);
          // compare ours/s.den <= theirs/c.den
          ASSERT_LE(ours * c.den, theirs * s.den) << "seed " << seed << " step " << i;
        }
      }
    }
  }
  EXPECT_GT(checked, 30000);
}

TEST(MoonEstimator, OffsetIsBiasedByTheMinimumDelay) {
  // Perfectly symmetric fixed delays of 1 ms: the Moon line sits delta above the truth.
  cs::MoonEstimator moon;
  const std::int64_t delta = 1'000'000;
  for (int i = 0; i < 50; ++i) {
    const std::int64_t s = i * 100'000'000LL;
    const auto c = [](std::int64_t x) { return x + 5'000'000; };  // offset 5 ms, no skew
    moon.update({cs::ClientTime::from_ns(c(s)), cs::ServerTime::from_ns(s + delta),
                 cs::ServerTime::from_ns(s + delta), cs::ClientTime::from_ns(c(s + 2 * delta))});
  }
  const auto m = moon.model();
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->offset_at(cs::ServerTime::from_ns(0)).count(), 5'000'000 + delta);
  EXPECT_DOUBLE_EQ(m->skew, 0.0);
}
