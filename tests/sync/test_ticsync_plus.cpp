// TICSync+ against the upset scenarios of sec. 8.2 (Figures 8.2-8.7), simulated with
// known truth and fixed seeds; pass limits have margin over the measured behaviour.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>

#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/scenarios.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace cs = chronoscan::sync;

// ---- allocation counting for the no-allocation-per-update property ------------------
// (GCC flags free() of operator new's memory once both are inlined; here both are ours.)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

cs::SimulationOptions lan(std::uint64_t seed, double seconds) {
  return cs::lan_scenario(seed, seconds);
}
cs::SimulationOptions thesis(std::uint64_t seed, double seconds) {
  return cs::thesis_scenario(seed, seconds);
}
cs::TicSyncPlusOptions thesis_bank() { return cs::thesis_bank(); }

std::string ctx(std::uint64_t seed) { return "seed " + std::to_string(seed); }

}  // namespace

TEST(TicSyncPlus, QuietNetworkRaisesNoAlarmAndConverges) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    cs::TicSyncPlus t;
    const auto r = cs::run_scenario(lan(seed, 300), t);
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    const auto s = cs::summarize(r.trace, 60, 300);
    EXPECT_LT(s.mean_abs_ns, 50e3) << ctx(seed);
    EXPECT_LT(s.max_abs_ns, 300e3) << ctx(seed);
    EXPECT_GE(s.coverage, 0.95) << ctx(seed);
    EXPECT_EQ(t.status(), cs::SyncStatus::kSynchronised) << ctx(seed);
  }
}

TEST(TicSyncPlus, NetworkLoadChangeIsNotAnUpset) {
  // Figure 8.6's third event: the network slows (delay scale x2 or x4) but the clocks
  // do not change; the bank must not fire.
  for (double load : {2.0, 4.0}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      auto o = lan(seed, 300);
      o.link.load_changes.push_back({100, load});
      cs::TicSyncPlus t;
      const auto r = cs::run_scenario(o, t);
      EXPECT_EQ(r.false_alarms, 0u) << ctx(seed) << " load x" << load;
    }
  }
}

TEST(TicSyncPlus, LargeResetsAndHiccupsAreDetectedAtOnce) {
  // Figure 8.2: resets larger than the separation make the hulls intersect.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto o = lan(seed, 200);
    o.clock.steps = {{40, 0.05}, {80, -0.02}, {120, 0.03}, {125, -0.03}, {160, 0.5}};
    cs::TicSyncPlus t;
    const auto r = cs::run_scenario(o, t);
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    for (const auto& u : r.upsets) {
      ASSERT_TRUE(u.detected_after_s.has_value()) << ctx(seed) << " reset at " << u.at_s;
      EXPECT_LE(*u.detected_after_s, 0.2) << ctx(seed) << " reset at " << u.at_s;
      // Recovered: within 1 ms five seconds later.
      const auto e = cs::abs_error_at(r.trace, u.at_s + 5);
      ASSERT_TRUE(e.has_value());
      EXPECT_LT(*e, 1e6) << ctx(seed) << " reset at " << u.at_s;
    }
  }
}

TEST(TicSyncPlus, SmallResetsAreDetected) {
  // Figure 8.6: 8 ms resets, smaller than the corridor (2 delta = 10 ms), then a load
  // change that must not be taken for an upset.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto o = thesis(seed, 300);
    o.clock.steps = {{60, 0.008}, {150, -0.008}};
    o.link.load_changes.push_back({230, 3.0});
    cs::TicSyncPlus t(thesis_bank());
    const auto r = cs::run_scenario(o, t);
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    for (const auto& u : r.upsets) {
      ASSERT_TRUE(u.detected_after_s.has_value()) << ctx(seed) << " reset at " << u.at_s;
      EXPECT_LE(*u.detected_after_s, 2.0) << ctx(seed) << " reset at " << u.at_s;
    }
    EXPECT_LT(cs::summarize(r.trace, 20, 300).max_abs_ns, 1e6) << ctx(seed);
  }
}

TEST(TicSyncPlus, SkewChangesOf75And50PpmAreDetected) {
  // Figure 8.5.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto o = thesis(seed, 300);
    o.clock.skew_changes = {{60, 75e-6}, {180, -50e-6}};
    cs::TicSyncPlus t(thesis_bank());
    const auto r = cs::run_scenario(o, t);
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    for (const auto& u : r.upsets) {
      ASSERT_TRUE(u.detected_after_s.has_value()) << ctx(seed) << " change at " << u.at_s;
      EXPECT_LE(*u.detected_after_s, 30.0) << ctx(seed) << " change at " << u.at_s;
    }
    // "At no point does the offset error exceed 500 us" (Figure 8.5), with margin.
    EXPECT_LT(cs::summarize(r.trace, 20, 300).max_abs_ns, 1e6) << ctx(seed);
  }
}

// The live path of issue 3: 10 % loss and 10 % of the packets of each direction held
// 150 ms by a reordering relay. Held packets must neither slow detection (they once
// inflated every window's thresholds and doubled the delay) nor found a new bank on a
// 150 ms corridor (they once gave 0.4 s of error from two exchanges after an upset).
TEST(TicSyncPlus, HeldPacketsNeitherSlowDetectionNorSpoilRecovery) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    auto o = lan(seed, 300);
    o.link.loss = 0.10;
    o.link.hold = 0.10;
    o.link.hold_extra_s = 0.15;
    o.clock.skew_changes = {{100, 50e-6}};
    cs::TicSyncPlus t;
    const auto r = cs::run_scenario(o, t);
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    ASSERT_EQ(r.upsets.size(), 1u);
    ASSERT_TRUE(r.upsets[0].detected_after_s.has_value()) << ctx(seed);
    EXPECT_LE(*r.upsets[0].detected_after_s, 15.0) << ctx(seed);
    // Before the change and after its detection (measured: at most 360 us).
    EXPECT_LT(cs::summarize(r.trace, 10, 100).max_abs_ns, 200e3) << ctx(seed);
    const double after = 100 + *r.upsets[0].detected_after_s;
    const auto s = cs::summarize(r.trace, after, 300);
    EXPECT_LT(s.max_abs_ns, 1e6) << ctx(seed);
    EXPECT_GE(s.coverage, 0.95) << ctx(seed);
  }
}

TEST(TicSyncPlus, ConstantDriftIsTrackedPiecewise) {
  // Figure 8.7: 15 us/s^2 of drift for three minutes.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto o = thesis(seed, 300);
    o.clock.drifts = {{60, 240, 15e-6}};
    cs::TicSyncPlus t(thesis_bank());
    const auto r = cs::run_scenario(o, t);
    ASSERT_EQ(r.upsets.size(), 1u);
    EXPECT_GE(r.upsets[0].detections, 3u) << ctx(seed);  // repeated resets, piecewise linear
    EXPECT_EQ(r.false_alarms, 0u) << ctx(seed);
    EXPECT_LT(cs::summarize(r.trace, 60, 240).max_abs_ns, 1.5e6) << ctx(seed);
    EXPECT_LT(cs::summarize(r.trace, 60, 240).mean_abs_ns, 300e3) << ctx(seed);
  }
}

TEST(TicSyncPlus, ServerClockGoingBackIsAReset) {
  // The server clock is stepped back by 10 s: the next exchanges land 10 s in the past
  // of the hulls with offsets 10 s higher, so the hulls intersect at once.
  auto o = lan(5, 60);
  const auto xs = cs::simulate_exchanges(o);
  cs::TicSyncPlus t;
  std::size_t resets = 0, rejected = 0, first_reset = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    cs::Exchange e = xs[i].exchange;
    if (i >= 300) {
      e.server_recv -= cs::Duration(10'000'000'000);
      e.server_send -= cs::Duration(10'000'000'000);
    }
    const auto u = t.update(e);
    rejected += !u.accepted();
    if (u.event == cs::SyncEvent::kReset && resets++ == 0) first_reset = i;
  }
  EXPECT_EQ(rejected, 0u);
  EXPECT_EQ(resets, 1u);
  EXPECT_EQ(first_reset, 300u);
  ASSERT_TRUE(t.model().has_value());
  // The new mapping follows the stepped server clock.
  const auto& last = xs.back();
  const auto est = t.model()->to_server(last.exchange.client_recv);
  const double err = static_cast<double>(
      (est - (last.true_server_at_client_recv - cs::Duration(10'000'000'000))).count());
  EXPECT_LT(std::fabs(err), 1e6);
}

TEST(TicSyncPlus, ReorderedAndLateExchangesAreUsed) {
  // Exchanges delivered out of order (a late reply, reordering on the network) are
  // inserted where they belong instead of being dropped or taken for a server reset.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto xs = cs::simulate_exchanges(lan(seed, 120));
    cs::Rng rng(seed);
    for (std::size_t i = 0; i + 8 < xs.size(); ++i) {
      if (rng.uniform() < 0.1)
        std::swap(xs[i], xs[i + 1 + static_cast<std::size_t>(rng.uniform() * 7)]);
    }
    cs::TicSyncPlus t;
    std::size_t rejected = 0, alarms = 0;
    for (const auto& x : xs) {
      const auto u = t.update(x.exchange);
      rejected += !u.accepted();
      alarms += u.event == cs::SyncEvent::kReset || u.event == cs::SyncEvent::kSkewChange ||
                u.event == cs::SyncEvent::kSmallReset;
    }
    EXPECT_EQ(rejected, 0u) << ctx(seed);
    EXPECT_EQ(alarms, 0u) << ctx(seed);
    const auto& last = xs.back();
    const auto s = t.to_server_time(last.exchange.client_recv);
    ASSERT_TRUE(s.has_value());
    EXPECT_LT(std::fabs(static_cast<double>((s->time - last.true_server_at_client_recv).count())),
              100e3)
        << ctx(seed);
  }
}

TEST(TicSyncPlus, BankWindowsStayWithinTheirBounds) {
  // Algorithm 4: E_i never exceeds w 2^(i-1) and, once warm, holds at least w 2^(i-2).
  cs::TicSyncPlusOptions opt;
  opt.bank_size = 5;
  opt.min_window = 8;
  cs::TicSyncPlus t(opt);
  const auto xs = cs::simulate_exchanges(lan(9, 200));
  for (std::size_t k = 0; k < xs.size(); ++k) {
    ASSERT_TRUE(t.update(xs[k].exchange).accepted());
    ASSERT_EQ(t.member(0).n, k + 1);
    for (std::size_t i = 1; i <= opt.bank_size; ++i) {
      const std::size_t cap = opt.min_window << (i - 1);
      ASSERT_LE(t.member(i).n, cap) << "E_" << i << " after " << k + 1;
      if (k + 1 >= 2 * cap) {
        ASSERT_GE(t.member(i).n, i == 1 ? 1 : cap / 2) << "E_" << i << " after " << k + 1;
      }
    }
  }
}

TEST(TicSyncPlus, NoHeapAllocationPerUpdateOnceWarm) {
  cs::TicSyncPlus t;
  cs::ExchangeSimulator sim(lan(11, 2000));
  cs::SimulatedExchange x;
  for (int i = 0; i < 5000 && sim.next(&x); ++i) t.update(x.exchange);
  const long before = g_allocations.load();
  int n = 0;
  for (; n < 10000 && sim.next(&x); ++n) t.update(x.exchange);
  EXPECT_EQ(n, 10000);
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations during 10000 warm updates";
}

TEST(TicSyncPlus, StatusMovesThroughItsStates) {
  cs::TicSyncPlus t;
  EXPECT_EQ(t.status(), cs::SyncStatus::kUnsynchronised);
  EXPECT_FALSE(t.to_server_time(cs::ClientTime::from_ns(0)).has_value());
  auto o = lan(2, 60);
  o.clock.steps = {{30, 0.05}};
  const auto xs = cs::simulate_exchanges(o);
  bool converging = false, synchronised = false, recovering = false;
  for (const auto& x : xs) {
    t.update(x.exchange);
    const auto st = t.status();
    converging |= st == cs::SyncStatus::kConverging;
    synchronised |= st == cs::SyncStatus::kSynchronised;
    recovering |= st == cs::SyncStatus::kUpsetRecovering;
  }
  EXPECT_TRUE(converging);
  EXPECT_TRUE(synchronised);
  EXPECT_TRUE(recovering);
  EXPECT_TRUE(t.is_stable());
  // Both directions of the query API agree and carry a bound.
  const auto& last = xs.back();
  const auto s = t.to_server_time(last.exchange.client_recv);
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(std::isfinite(s->error_bound_ns));
  const auto c = t.to_client_time(s->time);
  ASSERT_TRUE(c.has_value());
  EXPECT_LE(std::llabs((c->time - last.exchange.client_recv).count()), 1);
}

TEST(TicSyncPlus, BadExchangesLeaveTheEstimateUnchanged) {
  cs::TicSyncPlus t;
  const auto xs = cs::simulate_exchanges(lan(4, 20));
  for (const auto& x : xs) t.update(x.exchange);
  const auto before = t.model();
  ASSERT_TRUE(before.has_value());
  cs::Exchange bad = xs.back().exchange;
  std::swap(bad.client_send, bad.client_recv);  // not causal
  EXPECT_EQ(t.update(bad).status, cs::UpdateStatus::kInvalid);
  cs::Exchange old = xs.front().exchange;  // a duplicate from the past: harmless
  EXPECT_TRUE(t.update(old).accepted());
  const auto after = t.model();
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(before->anchor, after->anchor);
  EXPECT_EQ(before->skew, after->skew);
  EXPECT_EQ(t.stats().rejected, 1u);
}

TEST(TicSyncPlusOptions, ValidationNamesTheField) {
  cs::TicSyncPlusOptions o;
  o.bank_size = 0;
  EXPECT_NE(o.validate().find("bank_size"), std::string::npos);
  EXPECT_THROW(cs::TicSyncPlus{o}, std::invalid_argument);
  o = {};
  o.detection_confidence = 1.0;
  EXPECT_NE(o.validate().find("detection_confidence"), std::string::npos);
}

// Found by fuzz_estimators: an exchange whose own bounds span more than the hulls can
// hold must neither become the reference reading nor restart TICSync+ on bad points.
TEST(AllEstimators, HostileExchangesDoNotPoisonTheReference) {
  const auto xs = cs::simulate_exchanges(lan(8, 30));
  const std::int64_t big = std::int64_t{1} << 62;
  const cs::Exchange hostile{cs::ClientTime::from_ns(0), cs::ServerTime::from_ns(big),
                             cs::ServerTime::from_ns(big), cs::ClientTime::from_ns(big)};
  for (const auto& name : cs::estimator_names()) {
    auto est = cs::make_estimator(name);
    for (int i = 0; i < 5; ++i) EXPECT_FALSE(est->update(hostile).accepted()) << name;
    for (const auto& x : xs) est->update(x.exchange);
    const auto s = est->to_server_time(xs.back().exchange.client_recv);
    ASSERT_TRUE(s.has_value()) << name;
    const double err =
        static_cast<double>((s->time - xs.back().true_server_at_client_recv).count());
    EXPECT_LT(std::fabs(err), name == "moon" ? 2e6 : 1e6) << name;
  }
}
