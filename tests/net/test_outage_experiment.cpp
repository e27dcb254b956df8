// The outage measurement's machinery (chronoscan sync outage) on a short run: the phases
// are told apart, the application sees holdover while the server is gone, and the scoring
// adds up. Counts with wide margins, not the measurement itself (docs/results.md §7).
#include <gtest/gtest.h>

#include "chronoscan/net/outage_experiment.hpp"

namespace cn = chronoscan::net;

TEST(OutageExperiment, ShortOutageIsSeenAsHoldoverAndScoredPerPhase) {
  cn::OutageExperimentOptions o;
  o.before_s = 4;
  o.outage_s = 4;
  o.after_s = 4;
  o.skew_change_ppm = 2;
  o.seed = 7;
  const cn::OutageExperimentResult r = cn::run_outage_experiment(o);
  ASSERT_TRUE(r.mapping_error.empty()) << r.mapping_error;
  const auto& before = r.phases[static_cast<std::size_t>(cn::OutagePhase::kBefore)];
  const auto& during = r.phases[static_cast<std::size_t>(cn::OutagePhase::kDuring)];
  const auto& after = r.phases[static_cast<std::size_t>(cn::OutagePhase::kAfter)];
  // 10 Hz samples over 4 s each (a few lost at the edges to scheduling).
  for (const auto* p : {&before, &during, &after}) {
    EXPECT_GE(p->samples, 30u) << cn::to_string(p->phase);
    EXPECT_LE(p->samples, 45u) << cn::to_string(p->phase);
  }
  // The daemon keeps its last model through the outage: every sample during it is valid,
  // and after holdover_after (1.3 s at 10 Hz) the status says holdover.
  EXPECT_EQ(during.valid, during.samples);
  EXPECT_GE(during.holdover_fraction, 0.5);
  EXPECT_LE(before.holdover_fraction, 0.05);
  EXPECT_LE(after.holdover_fraction, 0.1);
  EXPECT_GE(during.covered_fraction, 0.95);
  EXPECT_GE(after.covered_fraction, 0.95);
  EXPECT_GT(after.exchanges, 10u);  // the server came back on the same port
  EXPECT_GE(r.client.outages, 1u);
  EXPECT_GT(r.client.lost, 0u);
  // Every sample is in one phase, in time order.
  std::size_t total = 0;
  double last = -1;
  for (const auto& s : r.samples) {
    EXPECT_GE(s.t_s, last);
    last = s.t_s;
    ++total;
  }
  EXPECT_EQ(total, before.samples + during.samples + after.samples);
}
