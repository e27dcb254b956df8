// The peer baselines: min-RTT midpoint (Cristian), least squares, Kalman, and the
// common contract they share with the batch LP.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/sync/batch_lp.hpp"
#include "chronoscan/sync/kalman.hpp"
#include "chronoscan/sync/least_squares.hpp"
#include "chronoscan/sync/midpoint.hpp"
#include "chronoscan/sync/time.hpp"

namespace cs = chronoscan::sync;

namespace {

constexpr std::int64_t kServerEpoch = 1'700'000'000'000'000'000;  // ~2023 in ns
constexpr std::int64_t kClientEpoch = 1'000'000'000'000;          // ~17 min of uptime
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kUs = 1'000;
constexpr std::int64_t kSec = 1'000'000'000;

/// A client clock against the server: tau(s) = offset0 + alpha (s - epoch), so the
/// client reads s + tau(s) at the instant the server reads s (rounded to the ns).
struct SimLink {
  std::int64_t epoch = kServerEpoch;
  std::int64_t offset0 = kClientEpoch - kServerEpoch;
  double alpha = 0;

  std::int64_t client_at(std::int64_t s) const {
    return s + offset0 +
           static_cast<std::int64_t>(std::llround(alpha * static_cast<double>(s - epoch)));
  }
  /// tau(s) - offset0, ns.
  double tau_rel(std::int64_t s) const { return alpha * static_cast<double>(s - epoch); }

  /// An exchange received by the server at s after `out` ns, answered after `turn` ns,
  /// and back at the client after `back` ns (all on the server clock).
  cs::Exchange exchange(std::int64_t s, std::int64_t out, std::int64_t turn,
                        std::int64_t back) const {
    return cs::Exchange{cs::ClientTime::from_ns(client_at(s - out)), cs::ServerTime::from_ns(s),
                        cs::ServerTime::from_ns(s + turn),
                        cs::ClientTime::from_ns(client_at(s + turn + back))};
  }
};

/// A stream of exchanges with delays min_delay + Exp(mean_extra) each way.
struct Stream {
  SimLink link;
  std::int64_t period = 100 * kMs;
  std::int64_t jitter = 1 * kMs;  // uniform extra spacing
  std::int64_t min_delay = 50 * kUs;
  double mean_extra = 100e3;  // ns
  std::int64_t max_turn = 20 * kUs;
  std::mt19937_64 rng{12345};
  std::int64_t s = kServerEpoch;

  cs::Exchange next() {
    s += period + std::uniform_int_distribution<std::int64_t>(0, jitter)(rng);
    std::exponential_distribution<double> extra(1.0 / mean_extra);
    const std::int64_t out = min_delay + static_cast<std::int64_t>(extra(rng));
    const std::int64_t back = min_delay + static_cast<std::int64_t>(extra(rng));
    const std::int64_t turn = std::uniform_int_distribution<std::int64_t>(0, max_turn)(rng);
    return link.exchange(s, out, turn, back);
  }
};

/// Model offset minus true offset at s, ns (all in small relative quantities).
double model_error_ns(const cs::ClockModel& m, const SimLink& link, cs::ServerTime s) {
  return static_cast<double>((m.anchor_offset - cs::Duration(link.offset0)).count()) +
         m.offset_residual_ns(s) - link.tau_rel(s.ns());
}

cs::Exchange make_exchange(std::int64_t t0, std::int64_t t1, std::int64_t t2, std::int64_t t3) {
  return cs::Exchange{cs::ClientTime::from_ns(t0), cs::ServerTime::from_ns(t1),
                      cs::ServerTime::from_ns(t2), cs::ClientTime::from_ns(t3)};
}

using Factory = std::function<std::unique_ptr<cs::ClockEstimator>()>;

std::vector<std::pair<std::string, Factory>> all_estimators() {
  return {
      {"midpoint", [] { return std::make_unique<cs::MinRttMidpointEstimator>(); }},
      {"least-squares", [] { return std::make_unique<cs::LeastSquaresEstimator>(); }},
      {"least-squares-window",
       [] { return std::make_unique<cs::LeastSquaresEstimator>(cs::LeastSquaresOptions{8}); }},
      {"kalman", [] { return std::make_unique<cs::KalmanEstimator>(); }},
      {"batch-lp", [] { return std::make_unique<cs::BatchLpEstimator>(); }},
  };
}

void expect_same_model(const std::optional<cs::ClockModel>& a,
                       const std::optional<cs::ClockModel>& b, const std::string& who) {
  ASSERT_EQ(a.has_value(), b.has_value()) << who;
  if (!a) return;
  EXPECT_EQ(a->anchor, b->anchor) << who;
  EXPECT_EQ(a->anchor_offset, b->anchor_offset) << who;
  EXPECT_EQ(a->anchor_offset_frac, b->anchor_offset_frac) << who;
  EXPECT_EQ(a->skew, b->skew) << who;
}

void expect_same_bound(const cs::ErrorBound& a, const cs::ErrorBound& b, const std::string& who) {
  EXPECT_EQ(a.available, b.available) << who;
  EXPECT_EQ(a.confidence, b.confidence) << who;
  EXPECT_EQ(a.offset_ns, b.offset_ns) << who;
  EXPECT_EQ(a.slope, b.slope) << who;
  EXPECT_EQ(a.from, b.from) << who;
  EXPECT_EQ(a.to, b.to) << who;
}

}  // namespace

// ---- contract shared by every baseline ------------------------------------------------

TEST(Baselines, Names) {
  EXPECT_EQ(cs::MinRttMidpointEstimator().name(), "midpoint");
  EXPECT_EQ(cs::LeastSquaresEstimator().name(), "least-squares");
  EXPECT_EQ(cs::KalmanEstimator().name(), "kalman");
  EXPECT_EQ(cs::BatchLpEstimator().name(), "batch-lp");
}

TEST(Baselines, RejectInvalidOutOfOrderAndOutOfRangeWithoutChangingState) {
  for (const auto& [who, make] : all_estimators()) {
    auto est = make();
    // A fresh estimator ignores bad first exchanges too.
    EXPECT_EQ(est->update(make_exchange(10, 0, 5, 9)).status, cs::UpdateStatus::kInvalid) << who;
    EXPECT_EQ(est->update(make_exchange(0, 5, 4, 9)).status, cs::UpdateStatus::kInvalid) << who;
    // Offsets that do not fit in int64 ns: validate() refuses them.
    EXPECT_EQ(est->update(make_exchange(std::numeric_limits<std::int64_t>::max() - 10,
                                        std::numeric_limits<std::int64_t>::min(),
                                        std::numeric_limits<std::int64_t>::min() + 5,
                                        std::numeric_limits<std::int64_t>::max()))
                  .status,
              cs::UpdateStatus::kInvalid)
        << who;
    EXPECT_FALSE(est->model()) << who;
    EXPECT_EQ(est->samples(), 0u) << who;

    Stream stream;
    stream.period = kSec;  // beyond the Kalman cooldown
    stream.link.alpha = 3e-6;
    cs::Exchange last;
    for (int k = 0; k < 12; ++k) {
      last = stream.next();
      ASSERT_TRUE(est->update(last).accepted()) << who << " " << k;
    }
    const auto model = est->model();
    const auto bound = est->error_bound();
    const auto samples = est->samples();
    const auto status = est->status();

    cs::Exchange bad = stream.next();
    std::swap(bad.client_send, bad.client_recv);  // client_recv < client_send
    EXPECT_EQ(est->update(bad).status, cs::UpdateStatus::kInvalid) << who;
    bad = stream.next();
    std::swap(bad.server_recv, bad.server_send);
    if (bad.server_recv != bad.server_send) {
      EXPECT_EQ(est->update(bad).status, cs::UpdateStatus::kInvalid) << who;
    }
    // Back in server time: receive earlier than the last receive...
    cs::Exchange early = last;
    early.server_recv -= cs::Duration(1);
    early.client_send -= cs::Duration(1);
    EXPECT_EQ(est->update(early).status, cs::UpdateStatus::kOutOfOrder) << who;
    // ... or send earlier than the last send.
    early = last;
    early.server_send -= cs::Duration(1);
    early.client_recv -= cs::Duration(1);
    if (early.server_send >= early.server_recv) {
      EXPECT_EQ(est->update(early).status, cs::UpdateStatus::kOutOfOrder) << who;
    }
    // More than 2^61 ns (73 years) from the reference, in offset or in time.
    cs::Exchange far = last;
    const cs::Duration leap((std::int64_t{1} << 61) + 100 * kSec);
    far.client_send -= leap;
    far.client_recv -= leap;
    EXPECT_EQ(est->update(far).status, cs::UpdateStatus::kOutOfRange) << who;
    far = last;
    far.server_recv += leap;
    far.server_send += leap;
    far.client_send += leap;
    far.client_recv += leap;
    EXPECT_EQ(est->update(far).status, cs::UpdateStatus::kOutOfRange) << who;

    expect_same_model(model, est->model(), who);
    expect_same_bound(bound, est->error_bound(), who);
    EXPECT_EQ(samples, est->samples()) << who;
    EXPECT_EQ(status, est->status()) << who;

    // Equal server times are not out of order, and good data still goes in afterwards.
    EXPECT_TRUE(est->update(last).accepted()) << who;
    EXPECT_TRUE(est->update(stream.next()).accepted()) << who;
  }
}

TEST(Baselines, ResetForgetsEverything) {
  for (const auto& [who, make] : all_estimators()) {
    auto est = make();
    Stream stream;
    stream.period = kSec;
    for (int k = 0; k < 10; ++k) ASSERT_TRUE(est->update(stream.next()).accepted()) << who;
    ASSERT_TRUE(est->model()) << who;
    est->reset();
    EXPECT_FALSE(est->model()) << who;
    EXPECT_FALSE(est->error_bound().available) << who;
    EXPECT_EQ(est->samples(), 0u) << who;
    EXPECT_EQ(est->status(), cs::SyncStatus::kUnsynchronised) << who;
    // A new epoch (earlier, and 50 years away) is a fresh start, not out of order or range.
    Stream other;
    other.s = 42 * kSec;
    other.period = kSec;
    other.link.epoch = 0;
    other.link.offset0 = 5 * kSec;
    for (int k = 0; k < 5; ++k) EXPECT_TRUE(est->update(other.next()).accepted()) << who;
    ASSERT_TRUE(est->model()) << who;
    EXPECT_NEAR(model_error_ns(*est->model(), other.link, cs::ServerTime::from_ns(other.s)), 0,
                1 * kMs)
        << who;
  }
}

TEST(Baselines, HugeEpochConversionsAreExact) {
  // Server near 1.7e18 ns, client near 1e12 ns, no skew, symmetric constant delays: every
  // baseline must give the offset to the nanosecond and map both ways exactly.
  SimLink link;
  for (const auto& [who, make] : all_estimators()) {
    auto est = make();
    std::int64_t s = kServerEpoch + 123456789;
    for (int k = 0; k < 20; ++k) {
      s += kSec + 7;
      ASSERT_TRUE(est->update(link.exchange(s, 30 * kUs, 20 * kUs, 30 * kUs)).accepted()) << who;
    }
    const auto m = est->model();
    ASSERT_TRUE(m) << who;
    EXPECT_EQ(m->skew, 0.0) << who;
    for (const std::int64_t probe :
         {s, s + 1, s - 86'400 * kSec, s + 86'400 * kSec, kServerEpoch + 999'999'999'999'999}) {
      const cs::ServerTime st = cs::ServerTime::from_ns(probe);
      const cs::ClientTime ct = cs::ClientTime::from_ns(probe + link.offset0);
      EXPECT_EQ(m->offset_at(st).count(), link.offset0) << who << " at " << probe;
      EXPECT_EQ(m->to_client(st), ct) << who << " at " << probe;
      EXPECT_EQ(m->to_server(ct), st) << who << " at " << probe;
      const auto back = est->to_server_time(ct);
      ASSERT_TRUE(back) << who;
      EXPECT_EQ(back->time, st) << who;
    }
  }

  // With skew the models are approximate, but to_server inverts to_client exactly,
  // except on a rounding tie: both directions round half away from zero, so a model
  // with skew 0 and a fractional offset of exactly 1/2 (the midpoint of an odd round
  // trip) comes back 1 ns late.
  link.alpha = 12.5e-6;
  for (const auto& [who, make] : all_estimators()) {
    auto est = make();
    std::int64_t s = kServerEpoch;
    for (int k = 0; k < 20; ++k) {
      s += kSec;
      ASSERT_TRUE(est->update(link.exchange(s, 30 * kUs, 20 * kUs, 30 * kUs)).accepted()) << who;
    }
    const auto m = est->model();
    ASSERT_TRUE(m) << who;
    for (std::int64_t probe = s - 5 * kSec; probe < s + 5 * kSec; probe += 333'333'333) {
      const cs::ServerTime st = cs::ServerTime::from_ns(probe);
      const bool tie = m->skew == 0 && m->anchor_offset_frac == 0.5;
      EXPECT_LE(std::abs((m->to_server(m->to_client(st)) - st).count()), tie ? 1 : 0)
          << who << " at " << probe;
    }
    if (who != "midpoint") {  // the others estimate skew; this data is an exact line
      EXPECT_NEAR(m->skew, link.alpha, who == "kalman" ? 1e-6 : 1e-9) << who;
    }
  }
}

// ---- MinRttMidpointEstimator ------------------------------------------------------

TEST(MinRttMidpoint, OptionsAreValidated) {
  EXPECT_TRUE(cs::MidpointOptions{}.validate().empty());
  EXPECT_EQ(cs::MidpointOptions{}.window, 16u);
  EXPECT_FALSE(cs::MidpointOptions{0}.validate().empty());
  EXPECT_THROW(cs::MinRttMidpointEstimator(cs::MidpointOptions{0}), std::invalid_argument);
}

TEST(MinRttMidpoint, UsesSmallestRoundTripInTheWindow) {
  cs::MinRttMidpointEstimator est(cs::MidpointOptions{3});
  // Exchange k at server time 1000 k; offset 500 exactly; round trip 2 * delay.
  auto ex = [](std::int64_t k, std::int64_t out, std::int64_t back) {
    const std::int64_t s = 1000 * k;
    return make_exchange(s - out + 500, s, s, s + back + 500);
  };
  EXPECT_FALSE(est.best_round_trip());
  ASSERT_TRUE(est.update(ex(1, 40, 40)).accepted());  // rtt 80
  EXPECT_EQ(est.best_round_trip()->count(), 80);
  ASSERT_TRUE(est.update(ex(2, 10, 20)).accepted());  // rtt 30, midpoint 505
  EXPECT_EQ(est.best_round_trip()->count(), 30);
  auto m = est.model();
  ASSERT_TRUE(m);
  EXPECT_EQ(m->anchor, cs::ServerTime::from_ns(2000));
  EXPECT_EQ(m->anchor_offset.count(), 505);
  EXPECT_EQ(m->anchor_offset_frac, 0.0);
  EXPECT_EQ(m->skew, 0.0);
  ASSERT_TRUE(est.update(ex(3, 30, 30)).accepted());  // rtt 60, midpoint 500
  ASSERT_TRUE(est.update(ex(4, 35, 35)).accepted());  // rtt 70
  EXPECT_EQ(est.samples(), 3u);
  EXPECT_EQ(est.best_round_trip()->count(), 30);  // exchange 2 still in [2, 4]
  EXPECT_EQ(est.model()->anchor, cs::ServerTime::from_ns(2000));
  ASSERT_TRUE(est.update(ex(5, 20, 40)).accepted());  // [3, 5]: 2 has left; 3 and 5 tie
  EXPECT_EQ(est.best_round_trip()->count(), 60);
  EXPECT_EQ(est.model()->anchor, cs::ServerTime::from_ns(5000));  // the newer wins
  EXPECT_EQ(est.model()->anchor_offset.count(), 510);
  ASSERT_TRUE(est.update(ex(6, 20, 21)).accepted());  // rtt 41, midpoint 500.5
  m = est.model();
  EXPECT_EQ(m->anchor_offset.count(), 500);
  EXPECT_EQ(m->anchor_offset_frac, 0.5);
  const cs::ErrorBound eb = est.error_bound();
  ASSERT_TRUE(eb.available);
  EXPECT_EQ(eb.confidence, 1.0);
  EXPECT_EQ(eb.offset_ns, 20.5);
  EXPECT_EQ(eb.slope, 0.0);
  EXPECT_EQ(est.status(), cs::SyncStatus::kSynchronised);
}

TEST(MinRttMidpoint, ErrorWithinHalfRoundTripOfChosenExchangeWithoutSkew) {
  Stream stream;
  stream.max_turn = 2 * kMs;
  stream.mean_extra = 300e3;
  cs::MinRttMidpointEstimator est;
  std::vector<cs::Exchange> history;
  for (int k = 0; k < 2000; ++k) {
    const cs::Exchange e = stream.next();
    history.push_back(e);
    ASSERT_TRUE(est.update(e).accepted());
    // The window's minimum round trip, found independently.
    std::int64_t min_rtt = std::numeric_limits<std::int64_t>::max();
    for (std::size_t i = history.size() > 16 ? history.size() - 16 : 0; i < history.size(); ++i) {
      min_rtt = std::min(min_rtt, history[i].round_trip().count());
    }
    ASSERT_EQ(est.best_round_trip()->count(), min_rtt) << k;
    const auto m = est.model();
    const cs::ErrorBound eb = est.error_bound();
    ASSERT_TRUE(m && eb.available);
    ASSERT_EQ(eb.offset_ns, 0.5 * static_cast<double>(min_rtt));
    // No skew: the error is the same everywhere and within RTT / 2.
    for (const cs::ServerTime s : {e.server_recv, m->anchor, e.server_send + cs::Duration(kSec)}) {
      ASSERT_LE(std::fabs(model_error_ns(*m, stream.link, s)), eb.offset_ns) << k;
      ASSERT_LE(std::fabs(model_error_ns(*m, stream.link, s)), eb.at(s)) << k;
    }
  }
}

// ---- LeastSquaresEstimator ---------------------------------------------------------

TEST(LeastSquares, OptionsAreValidated) {
  EXPECT_TRUE(cs::LeastSquaresOptions{}.validate().empty());
  EXPECT_EQ(cs::LeastSquaresOptions{}.window, 0u);
  EXPECT_TRUE(cs::LeastSquaresOptions{2}.validate().empty());
  EXPECT_FALSE(cs::LeastSquaresOptions{1}.validate().empty());
  EXPECT_THROW(cs::LeastSquaresEstimator(cs::LeastSquaresOptions{1}), std::invalid_argument);
}

TEST(LeastSquares, StudentTTable) {
  EXPECT_DOUBLE_EQ(cs::student_t_975(1), 12.706);
  EXPECT_DOUBLE_EQ(cs::student_t_975(2), 4.303);
  EXPECT_DOUBLE_EQ(cs::student_t_975(30), 2.042);
  EXPECT_NEAR(cs::student_t_975(60), 2.000, 1e-12);
  EXPECT_NEAR(cs::student_t_975(120), 1.980, 1e-12);
  EXPECT_NEAR(cs::student_t_975(1000000), 1.960, 1e-4);
  double prev = cs::student_t_975(1);
  for (std::size_t df = 2; df < 2000; ++df) {
    const double t = cs::student_t_975(df);
    ASSERT_LE(t, prev) << df;
    ASSERT_GT(t, 1.96) << df;
    prev = t;
  }
}

TEST(LeastSquares, RecoversSkewAndOffset) {
  Stream stream;
  stream.link.alpha = 25e-6;
  stream.period = 50 * kMs;
  cs::LeastSquaresEstimator est;
  double sum_t = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    const cs::Exchange e = stream.next();
    ASSERT_TRUE(est.update(e).accepted());
    sum_t += 0.5 * static_cast<double>((e.server_recv.ns() - kServerEpoch) +
                                       (e.server_send.ns() - kServerEpoch));
  }
  EXPECT_EQ(est.samples(), static_cast<std::size_t>(n));
  const auto m = est.model();
  ASSERT_TRUE(m);
  // Midpoint noise: (back - out) / 2 with iid Exp(100 us) delays, sd 71 us. Over 200 s
  // and 4000 points the skew's sd is ~2e-8 and the centroid offset's ~1.1 us.
  EXPECT_NEAR(m->skew, stream.link.alpha, 1.5e-7);
  const cs::ServerTime centroid =
      cs::ServerTime::from_ns(kServerEpoch + static_cast<std::int64_t>(sum_t / n));
  EXPECT_LT(std::fabs(model_error_ns(*m, stream.link, centroid)), 10e3);
  EXPECT_LT(std::fabs(model_error_ns(*m, stream.link, cs::ServerTime::from_ns(stream.s))), 30e3);
  const auto sd = est.residual_std_ns();
  ASSERT_TRUE(sd);
  EXPECT_NEAR(*sd, 100e3 / std::sqrt(2.0), 10e3);
  const cs::ErrorBound eb = est.error_bound();
  ASSERT_TRUE(eb.available);
  EXPECT_EQ(eb.confidence, 0.95);
  EXPECT_NEAR(eb.offset_ns, 1.96 * *sd, 0.01 * *sd);
  EXPECT_GT(eb.slope, 0);
  EXPECT_LT(eb.slope, 1e-7);
  EXPECT_LE(std::fabs(model_error_ns(*m, stream.link, centroid)), eb.at(centroid));
  EXPECT_EQ(est.status(), cs::SyncStatus::kSynchronised);
}

TEST(LeastSquares, ErrorBoundFormulaOnHandData) {
  // Midpoints (x, y): (0, 0), (10, 11), (20, 19), (30, 31) with zero turnaround and RTT.
  cs::LeastSquaresEstimator est;
  const std::int64_t ys[] = {0, 11, 19, 31};
  for (int k = 0; k < 4; ++k) {
    const std::int64_t s = kServerEpoch + 10 * k;
    const std::int64_t c = s + (kClientEpoch - kServerEpoch) + ys[k];
    ASSERT_TRUE(est.update(make_exchange(c, s, s, c)).accepted());
    if (k < 2) {
      EXPECT_FALSE(est.error_bound().available) << k;
      EXPECT_EQ(est.status(), cs::SyncStatus::kConverging);
    }
  }
  // Sxx = 500, Sxy = 505, slope = 1.01, intercept = 0.1, residuals -0.1, 0.8, -1.3, 0.6:
  // SSE = 2.7, s = sqrt(2.7 / 2).
  const auto m = est.model();
  ASSERT_TRUE(m);
  EXPECT_NEAR(m->skew, 1.01, 1e-12);
  const double s = std::sqrt(2.7 / 2);
  ASSERT_TRUE(est.residual_std_ns());
  EXPECT_NEAR(*est.residual_std_ns(), s, 1e-9);
  const cs::ErrorBound eb = est.error_bound();
  ASSERT_TRUE(eb.available);
  EXPECT_NEAR(eb.offset_ns, 4.303 * s * std::sqrt(1.25), 1e-9);
  EXPECT_NEAR(eb.slope, 4.303 * s / std::sqrt(500.0), 1e-12);
  EXPECT_EQ(eb.from, cs::ServerTime::from_ns(kServerEpoch));
  EXPECT_EQ(eb.to, cs::ServerTime::from_ns(kServerEpoch + 30));
  // tau at x = 15 on the fitted line: 0.1 + 1.01 * 15.
  const cs::ServerTime mid = cs::ServerTime::from_ns(kServerEpoch + 15);
  EXPECT_NEAR(
      static_cast<double>((m->anchor_offset - cs::Duration(kClientEpoch - kServerEpoch)).count()) +
          m->offset_residual_ns(mid),
      0.1 + 1.01 * 15, 1e-9);
  // The relaxed bound dominates the exact prediction interval everywhere.
  for (const double x : {-100.0, 0.0, 7.0, 15.0, 30.0, 1000.0}) {
    const double exact = 4.303 * s * std::sqrt(1 + 0.25 + (x - 15) * (x - 15) / 500.0);
    EXPECT_GE(eb.at(cs::ServerTime::from_ns(kServerEpoch + static_cast<std::int64_t>(x))),
              exact - 1e-9)
        << x;
  }
}

namespace {

struct DirectFit {
  long double slope = 0;
  long double mean_x = 0;
  long double mean_y = 0;
};

/// Two-pass long double least squares over midpoints, relative to (t_ref, v_ref).
DirectFit direct_fit(const std::vector<cs::Exchange>& ex, std::size_t from, std::int64_t t_ref,
                     std::int64_t v_ref) {
  long double sx = 0, sy = 0;
  const std::size_t n = ex.size() - from;
  std::vector<long double> xs, ys;
  for (std::size_t i = from; i < ex.size(); ++i) {
    xs.push_back(0.5L * static_cast<long double>((ex[i].server_recv.ns() - t_ref) +
                                                 (ex[i].server_send.ns() - t_ref)));
    ys.push_back(0.5L * static_cast<long double>((ex[i].lower_bound().count() - v_ref) +
                                                 (ex[i].upper_bound().count() - v_ref)));
    sx += xs.back();
    sy += ys.back();
  }
  DirectFit f;
  f.mean_x = sx / n;
  f.mean_y = sy / n;
  long double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += (xs[i] - f.mean_x) * (xs[i] - f.mean_x);
    sxy += (xs[i] - f.mean_x) * (ys[i] - f.mean_y);
  }
  f.slope = sxy / sxx;
  return f;
}

}  // namespace

TEST(LeastSquares, IncrementalSumsMatchDirectFitOver100kSamples) {
  // 100k exchanges at 10 Hz (2.8 h) at a 1.7e18 ns epoch; the all-data fit and a sliding
  // window of 500 (which downdates ~100k times) must both equal a two-pass fit. The count
  // is not a multiple of the window, so the window's sums have been downdated 237 times
  // since their last recompute.
  constexpr int kCount = 100'237;
  Stream stream;
  stream.link.alpha = -37e-6;
  cs::LeastSquaresEstimator all;
  cs::LeastSquaresEstimator windowed(cs::LeastSquaresOptions{500});
  std::vector<cs::Exchange> ex;
  ex.reserve(kCount);
  for (int k = 0; k < kCount; ++k) {
    ex.push_back(stream.next());
    ASSERT_TRUE(all.update(ex.back()).accepted());
    ASSERT_TRUE(windowed.update(ex.back()).accepted());
  }
  EXPECT_EQ(all.samples(), static_cast<std::size_t>(kCount));
  EXPECT_EQ(windowed.samples(), 500u);
  const std::int64_t t_ref = ex.front().server_recv.ns();
  const std::int64_t v_ref = ex.front().lower_bound().count();
  const struct {
    const cs::LeastSquaresEstimator* est;
    std::size_t from;
  } cases[] = {{&all, 0}, {&windowed, ex.size() - 500}};
  for (const auto& c : cases) {
    const DirectFit f = direct_fit(ex, c.from, t_ref, v_ref);
    const auto m = c.est->model();
    ASSERT_TRUE(m);
    EXPECT_NEAR(m->skew, static_cast<double>(f.slope),
                1e-9 * std::fabs(static_cast<double>(f.slope)))
        << c.from;
    // Offset of both lines at the direct fit's centroid, relative to the reference.
    const std::int64_t at = t_ref + static_cast<std::int64_t>(std::llround(f.mean_x));
    const double model_rel = static_cast<double>(m->anchor_offset.count() - v_ref) +
                             m->offset_residual_ns(cs::ServerTime::from_ns(at));
    const double direct_rel =
        static_cast<double>(f.mean_y + f.slope * (static_cast<long double>(at - t_ref) - f.mean_x));
    EXPECT_NEAR(model_rel, direct_rel, 1e-3) << c.from;
  }
}

TEST(LeastSquares, WindowForgetsOldData) {
  // A skew change: the all-data fit averages it, a short window follows it.
  Stream stream;
  stream.link.alpha = 10e-6;
  cs::LeastSquaresEstimator all;
  cs::LeastSquaresEstimator windowed(cs::LeastSquaresOptions{500});
  for (int k = 0; k < 1000; ++k) {
    const cs::Exchange e = stream.next();
    all.update(e);
    windowed.update(e);
  }
  // Continue with skew -10 ppm, keeping the offset continuous.
  SimLink after = stream.link;
  after.offset0 = stream.link.client_at(stream.s) - stream.s;
  after.epoch = stream.s;
  after.alpha = -10e-6;
  stream.link = after;
  for (int k = 0; k < 1000; ++k) {
    const cs::Exchange e = stream.next();
    all.update(e);
    windowed.update(e);
  }
  EXPECT_NEAR(windowed.model()->skew, -10e-6, 1.5e-6);  // sd ~2e-7
  EXPECT_GT(all.model()->skew, -8e-6);
}

// ---- KalmanEstimator -----------------------------------------------------------------

TEST(Kalman, OptionsDefaultToKalmanOwtAndAreValidated) {
  const cs::KalmanOptions d;
  EXPECT_EQ(d.sigma_init_offset, 2e-3);
  EXPECT_EQ(d.sigma_init_skew, 1e-3);
  EXPECT_EQ(d.sigma_offset, 2e-3);
  EXPECT_EQ(d.sigma_skew, 2e-6);
  EXPECT_EQ(d.update_cooldown_secs, 0.5);
  EXPECT_EQ(d.outlier_threshold, 1.0);
  EXPECT_TRUE(d.validate().empty());
  auto bad = [](auto mutate) {
    cs::KalmanOptions o;
    mutate(o);
    return !o.validate().empty();
  };
  EXPECT_TRUE(bad([](cs::KalmanOptions& o) { o.sigma_init_offset = 0; }));
  EXPECT_TRUE(bad([](cs::KalmanOptions& o) { o.sigma_init_skew = -1; }));
  EXPECT_TRUE(bad([](cs::KalmanOptions& o) { o.sigma_offset = std::nan(""); }));
  EXPECT_TRUE(bad([](cs::KalmanOptions& o) { o.sigma_skew = -1e-9; }));
  EXPECT_TRUE(bad([](cs::KalmanOptions& o) { o.update_cooldown_secs = -0.1; }));
  EXPECT_TRUE(bad(
      [](cs::KalmanOptions& o) { o.outlier_threshold = std::numeric_limits<double>::infinity(); }));
  EXPECT_FALSE(bad([](cs::KalmanOptions& o) {
    o.sigma_skew = 0;
    o.update_cooldown_secs = 0;
    o.outlier_threshold = 0;
  }));
  cs::KalmanOptions o;
  o.sigma_offset = -1;
  EXPECT_THROW(cs::KalmanEstimator{o}, std::invalid_argument);
}

TEST(Kalman, ConvergesOnSimulatedStream) {
  Stream stream;
  stream.link.alpha = 20e-6;
  stream.period = kSec;
  stream.mean_extra = 200e3;
  cs::KalmanEstimator est;
  for (int k = 0; k < 3000; ++k) {
    const cs::UpdateResult r = est.update(stream.next());
    ASSERT_TRUE(r.accepted()) << k;
  }
  EXPECT_EQ(est.samples() + est.outliers(), 3000u);
  const auto m = est.model();
  ASSERT_TRUE(m);
  // The defaults (R = (2 ms)^2, skew random walk 2e-6 / sqrt(s)) track with a time
  // constant of ~30 s: ~1e-6 in skew and tens of us in offset from 200 us delays.
  EXPECT_NEAR(m->skew, stream.link.alpha, 3e-6);
  const double err = model_error_ns(*m, stream.link, cs::ServerTime::from_ns(stream.s));
  EXPECT_LT(std::fabs(err), 200e3);
  const cs::ErrorBound eb = est.error_bound();
  ASSERT_TRUE(eb.available);
  EXPECT_EQ(eb.confidence, 0.95);
  EXPECT_EQ(eb.from, eb.to);
  EXPECT_LE(std::fabs(err), eb.at(cs::ServerTime::from_ns(stream.s)));
  const auto st = est.state();
  ASSERT_TRUE(st);
  EXPECT_NEAR(eb.offset_ns, 1.96 * std::sqrt(st->p00) * 1e9, 1e-6);
  EXPECT_NEAR(eb.slope, 1.96 * std::sqrt(st->p11), 1e-15);
  EXPECT_LT(st->p00, 2e-3 * 2e-3);  // tighter than the prior
}

TEST(Kalman, GatesAnInjectedOutlier) {
  Stream stream;
  stream.link.alpha = -5e-6;
  stream.period = kSec;
  cs::KalmanEstimator est;
  for (int k = 0; k < 300; ++k) ASSERT_EQ(est.update(stream.next()).event, cs::SyncEvent::kNone);
  const auto before = est.model();
  const std::size_t used = est.samples();
  ASSERT_TRUE(before);

  // The client stamps of one exchange are 50 ms late: its midpoint is 50 ms off.
  cs::Exchange spike = stream.next();
  spike.client_send += cs::Duration(50 * kMs);
  spike.client_recv += cs::Duration(50 * kMs);
  const cs::UpdateResult r = est.update(spike);
  EXPECT_TRUE(r.accepted());
  EXPECT_EQ(r.event, cs::SyncEvent::kOutlier);
  EXPECT_EQ(est.outliers(), 1u);
  EXPECT_EQ(est.samples(), used);
  // Only the prediction ran: the model is the same line.
  const auto after = est.model();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->skew, before->skew);
  for (const std::int64_t at : {stream.s - 10 * kSec, stream.s, stream.s + 100 * kSec}) {
    const cs::ServerTime s = cs::ServerTime::from_ns(at);
    EXPECT_NEAR(model_error_ns(*after, stream.link, s), model_error_ns(*before, stream.link, s),
                1e-3);
  }
  // Normal data is used again.
  EXPECT_EQ(est.update(stream.next()).event, cs::SyncEvent::kNone);
  EXPECT_EQ(est.samples(), used + 1);

  // With gating off the same spike drags the estimate.
  cs::KalmanOptions off;
  off.outlier_threshold = 0;
  cs::KalmanEstimator ungated(off);
  Stream again;
  again.link = stream.link;
  again.period = kSec;
  for (int k = 0; k < 300; ++k) ungated.update(again.next());
  cs::Exchange spike2 = again.next();
  spike2.client_send += cs::Duration(50 * kMs);
  spike2.client_recv += cs::Duration(50 * kMs);
  const double err_before =
      model_error_ns(*ungated.model(), again.link, cs::ServerTime::from_ns(again.s));
  EXPECT_EQ(ungated.update(spike2).event, cs::SyncEvent::kNone);
  const double err_after =
      model_error_ns(*ungated.model(), again.link, cs::ServerTime::from_ns(again.s));
  EXPECT_GT(err_after - err_before, 1 * kMs);
}

TEST(Kalman, CooldownSkipsCloseMeasurements) {
  Stream stream;
  stream.period = 100 * kMs;
  stream.jitter = 0;
  stream.max_turn = 0;
  cs::KalmanEstimator est;  // cooldown 0.5 s
  for (int k = 0; k < 101; ++k) ASSERT_TRUE(est.update(stream.next()).accepted());
  // 10 s of data, midpoints exactly 100 ms apart: the first exchange initialises, then
  // every fifth one is 0.5 s after the last update.
  EXPECT_EQ(est.samples(), 21u);

  cs::KalmanOptions eager;
  eager.update_cooldown_secs = 0;
  cs::KalmanEstimator all(eager);
  Stream same;
  same.period = 100 * kMs;
  same.jitter = 0;
  same.max_turn = 0;
  for (int k = 0; k < 101; ++k) ASSERT_TRUE(all.update(same.next()).accepted());
  EXPECT_EQ(all.samples() + all.outliers(), 101u);
}
