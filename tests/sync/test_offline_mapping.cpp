// Retro-stamping: the offline mapping against truth, and against the causal estimate.
#include <gtest/gtest.h>

#include <cmath>

#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/offline_mapping.hpp"
#include "chronoscan/sync/scenarios.hpp"

namespace cs = chronoscan::sync;

namespace {
double abs_err(const std::optional<cs::BoundedTime<cs::ServerTime>>& est, cs::ServerTime truth) {
  return est ? std::fabs(static_cast<double>((est->time - truth).count())) : INFINITY;
}
}  // namespace

TEST(OfflineMapping, BeatsTheCausalEstimateAndFindsTheUpsets) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto o = cs::lan_scenario(seed, 240);
    o.clock.steps = {{60, 0.02}};
    o.clock.skew_changes = {{150, 40e-6}};
    const auto sim = cs::simulate_exchanges(o);
    std::vector<cs::Exchange> xs;
    for (const auto& x : sim) xs.push_back(x.exchange);
    const auto map = cs::OfflineMapping::fit(xs);
    ASSERT_EQ(map.segments().size(), 3u) << "seed " << seed;
    // The split points sit at the upsets (the step exactly, the frequency change within
    // a few seconds, refined from the late causal detection).
    const double step_split = sim[map.segments()[1].first].true_time_s;
    const double skew_split = sim[map.segments()[2].first].true_time_s;
    EXPECT_NEAR(step_split, 60.0, 0.2) << "seed " << seed;
    EXPECT_NEAR(skew_split, 150.0, 5.0) << "seed " << seed;

    cs::TicSyncPlus live;
    double offline_sum = 0, live_sum = 0, offline_max = 0;
    std::size_t n = 0, covered = 0;
    for (const auto& x : sim) {
      live.update(x.exchange);
      if (x.true_time_s < 1) continue;
      const auto off = map.to_server(x.exchange.client_recv);
      const double e = abs_err(off, x.true_server_at_client_recv);
      offline_sum += e;
      offline_max = std::max(offline_max, e);
      covered += e <= off->error_bound_ns;
      live_sum +=
          abs_err(live.to_server_time(x.exchange.client_recv), x.true_server_at_client_recv);
      ++n;
    }
    EXPECT_LT(offline_sum, 0.5 * live_sum) << "seed " << seed;
    EXPECT_LT(offline_max, 200e3) << "seed " << seed;
    EXPECT_GT(static_cast<double>(covered) / static_cast<double>(n), 0.95) << "seed " << seed;
  }
}

TEST(OfflineMapping, EmptyAndInvalidInput) {
  EXPECT_TRUE(cs::OfflineMapping::fit({}).segments().empty());
  const cs::Exchange bad{cs::ClientTime::from_ns(10), cs::ServerTime::from_ns(0),
                         cs::ServerTime::from_ns(1), cs::ClientTime::from_ns(5)};
  const auto map = cs::OfflineMapping::fit({bad, bad});
  EXPECT_TRUE(map.segments().empty());
  EXPECT_FALSE(map.to_server(cs::ClientTime::from_ns(7)).has_value());
}
